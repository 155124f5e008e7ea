"""Glass, mirrors, rough conductors and mixtures against exact furnace values,
and the dimension layout each scene gets."""
import math

import numpy as np
import pytest

import tracer
from test_bsdf_chi2 import ggx_albedo
from tracer.scene.model import Camera, Component, Light, Material, Scene
from tracer.scene.scenes import look_at, quads_to_mesh
from tracer_scenes import furnace_scene, sky_scene, small_light_scene


def sky_object(components, sky=2.0, size=16):
    s = sky_scene(0.5, sky, size=size)
    s.materials = [Material("obj", components)]
    return s


def test_clear_glass_cube_under_sky_is_invisible():
    # Lossless dielectric: every path leaves with throughput 1, so every pixel is the sky.
    s = sky_object([Component("dielectric", (1, 1, 1), ior=1.5)])
    r = tracer.render(s, sampler="random", spp=16, integrator="path")
    assert r.truncated_paths == 0
    np.testing.assert_allclose(r.image, 2.0, rtol=1e-6)
    assert "bounce1.bsdf.u" in r.dimension_names


@pytest.mark.parametrize("integrator", ["path", "nee"])
def test_white_mirror_cube_under_sky_is_invisible(integrator):
    s = sky_object([Component("conductor", (1, 1, 1), roughness=0.0, fresnel="schlick")])
    r = tracer.render(s, sampler="random", spp=4, integrator=integrator)
    np.testing.assert_allclose(r.image, 2.0, rtol=1e-6)


def test_tinted_glass_multiplies_by_its_colour():
    # With max_depth=1 a path on the cube either reflects and escapes (tint * sky)
    # or refracts and is cut inside: every object pixel is tint * sky * (fraction
    # reflected), so the channel ratios equal the tint's exactly.
    tint = np.array([0.5, 0.7, 0.9])
    s = sky_object([Component("dielectric", tuple(tint), ior=1.33)])
    r = tracer.render(s, sampler="random", spp=64, integrator="path", max_depth=1, rr_start_depth=0)
    img = r.image.astype(np.float64)
    on = (img[..., 0] > 0) & (img[..., 2] < 2.0 * 0.9 - 1e-3)
    # Keep pixels whose 8 neighbours are on the object too (no silhouette pixels).
    inner = on.copy()
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            inner &= np.roll(np.roll(on, dy, 0), dx, 1)
    inner[[0, -1], :] = False
    inner[:, [0, -1]] = False
    on = inner
    assert on.sum() > 20
    np.testing.assert_allclose(img[on] / img[on][:, 2:3], np.broadcast_to(tint / tint[2], img[on].shape), rtol=1e-5)
    # Fresnel reflectance at these angles is well below 1.
    assert img[on][:, 2].max() < 2.0 * 0.9 * 0.6


def conductor_plane(component, theta_deg, sky=2.0, size=8):
    """A large conductor plane z = 0 under a uniform sky, seen by a camera at angle theta from
    the normal through a tiny film: with one bounce every pixel is sky x the directional
    albedo at theta (the reflected ray always escapes)."""
    th = math.radians(theta_deg)
    plane = quads_to_mesh("plane", [[[-1e3, -1e3, 0], [1e3, -1e3, 0], [1e3, 1e3, 0], [-1e3, 1e3, 0]]], 0)
    eye = [math.sin(th), 0.0, math.cos(th)]
    cam = Camera(to_world=look_at(eye, [0, 0, 0], [0, 0, 1] if theta_deg > 1 else [0, 1, 0]), width=size,
                 height=size, film_rect=(-1e-9, 1e-9, -1e-9, 1e-9))
    return Scene(camera=cam, materials=[Material("metal", [component])], meshes=[plane], background=(sky,) * 3)


@pytest.mark.parametrize("roughness,theta,fresnel", [(0.3, 0.0, "none"), (0.3, 60.0, "none"), (0.8, 75.0, "none"),
                                                     (0.5, 45.0, "schlick")])
def test_rough_conductor_albedo_matches_quadrature_of_the_microfacet_brdf(roughness, theta, fresnel):
    # Independent value: the directional albedo of the closed-form GGX BRDF (height-correlated
    # Smith G2, alpha = roughness^2) by numerical quadrature (scipy).  A black, a mis-scaled or
    # an energy-gaining conductor fails; single scattering loses energy, more when rougher.
    color = np.array([0.9, 0.6, 0.3])
    s = conductor_plane(Component("conductor", tuple(color), roughness=roughness, fresnel=fresnel), theta)
    r = tracer.render(s, sampler="random", spp=64, integrator="path", max_depth=1, rr_start_depth=0, seed=9)
    alpha = roughness ** 2
    if fresnel == "none":
        expected = 2.0 * color * ggx_albedo(math.cos(math.radians(theta)), alpha)
    else:
        expected = 2.0 * np.array([ggx_albedo(math.cos(math.radians(theta)), alpha, f0=c, schlick=True)
                                   for c in color])
    v = r.image.reshape(-1, 3).astype(np.float64)
    se = v.std(axis=0, ddof=1) / math.sqrt(len(v))
    assert np.all(np.abs(v.mean(axis=0) - expected) < 4 * se + 1e-6), (v.mean(axis=0), expected, se)
    assert np.all(expected < 2.0 * color)


@pytest.mark.parametrize("theta,fresnel", [(0.0, "none"), (60.0, "none"), (60.0, "schlick"), (85.0, "schlick")])
def test_smooth_conductor_reflects_its_fresnel_value(theta, fresnel):
    # A mirror under a uniform sky (white furnace): every pixel is sky x F(cos theta) exactly,
    # F = f0 (none) or Schlick's f0 + (1 - f0)(1 - cos)^5.
    f0 = np.array([0.5, 0.7, 0.2])
    s = conductor_plane(Component("conductor", tuple(f0), roughness=0.0, fresnel=fresnel), theta)
    r = tracer.render(s, sampler="random", spp=4, integrator="path", max_depth=1, rr_start_depth=0)
    c = math.cos(math.radians(theta))
    fr = f0 if fresnel == "none" else f0 + (1 - f0) * (1 - c) ** 5
    np.testing.assert_allclose(r.image.reshape(-1, 3), np.broadcast_to(2.0 * fr, (64, 3)), rtol=1e-6)


@pytest.mark.parametrize("integrator", ["path", "nee"])
def test_mixture_of_diffuse_and_mirror(integrator):
    a, sky = 0.4, 2.0
    s = sky_object([Component("diffuse", (a, a, a), weight=0.5),
                    Component("conductor", (1, 1, 1), roughness=0.0, weight=0.5)], sky=sky, size=16)
    r = tracer.render(s, sampler="random", spp=64, integrator=integrator, max_depth=1, rr_start_depth=0)
    assert "bounce1.component" in r.dimension_names
    v = r.image[..., 0].astype(np.float64)
    on = v < sky * (1 - 1e-3)
    # Fully covered pixels: expected 0.5 * a * sky + 0.5 * sky.
    inner = v[4:12, 4:12][on[4:12, 4:12]]
    assert inner.size > 20
    se = inner.std(ddof=1) / math.sqrt(inner.size)
    assert abs(inner.mean() - (0.5 * a * sky + 0.5 * sky)) < 4 * se + 1e-6


def test_layout_holds_only_what_the_scene_needs():
    plain = tracer.render(furnace_scene(0.5, 1.0, size=4), sampler="random", spp=1, integrator="path",
                          max_depth=2, rr_start_depth=0)
    assert plain.layout.names(2) == ["pixel.x", "pixel.y", "bounce1.bsdf.u", "bounce1.bsdf.v",
                                     "bounce2.bsdf.u", "bounce2.bsdf.v"]
    s = small_light_scene(size=4)
    s.camera.aperture_radius = 0.01
    s.camera.focus_distance = 0.5
    s.camera.shutter = (0.0, 0.5)
    r = tracer.render(s, sampler="random", spp=1, integrator="nee", rr_start_depth=2, max_depth=3)
    # The square light is one rectangle light: no choice between its two triangles.
    # Spans of odd length (the camera's five, bounce 2's five) end with a pad (issue 26).
    assert r.layout.names(2) == ["pixel.x", "pixel.y", "lens.u", "lens.v", "time", "camera.pad",
                                 "bounce1.light.u", "bounce1.light.v", "bounce1.bsdf.u", "bounce1.bsdf.v",
                                 "bounce2.light.u", "bounce2.light.v", "bounce2.bsdf.u", "bounce2.bsdf.v",
                                 "bounce2.rr", "bounce2.pad"]
    assert r.layout.describe(9) == "bounce 1 · BSDF v"
    assert r.layout.describe(15) == "bounce 2 · pad (unused)"
    assert r.layout.bounce_base(3) == 16
    # A second light adds the choice, after the bounce's 2-D pairs.
    s.lights = [Light("point", position=(0, 0, 1), intensity=(1, 1, 1))]
    r = tracer.render(s, sampler="random", spp=1, integrator="nee", rr_start_depth=2, max_depth=3)
    assert r.layout.names(2)[6:] == ["bounce1.light.u", "bounce1.light.v", "bounce1.bsdf.u", "bounce1.bsdf.v",
                                     "bounce1.light.choice", "bounce1.pad",
                                     "bounce2.light.u", "bounce2.light.v", "bounce2.bsdf.u", "bounce2.bsdf.v",
                                     "bounce2.light.choice", "bounce2.rr"]
    # One point light only: no light choice and no light position dimensions.
    s = small_light_scene(size=4)
    s.meshes = s.meshes[:1]
    s.lights = [Light("point", position=(0, 0, 1), intensity=(1, 1, 1))]
    r = tracer.render(s, sampler="random", spp=1, integrator="nee", max_depth=1, rr_start_depth=0)
    assert r.layout.names(1) == ["pixel.x", "pixel.y", "bounce1.bsdf.u", "bounce1.bsdf.v"]


def test_point_light_irradiance_and_inverse_square():
    # Diffuse floor (albedo 0.5) under a point light of intensity I at height h:
    # L = albedo / pi * I / h^2 straight below it.
    s = small_light_scene(size=4)
    s.meshes = s.meshes[:1]
    out = []
    for h in (1.0, 2.0):
        s.lights = [Light("point", position=(0, 0, h), intensity=(3, 3, 3))]
        r = tracer.render(s, sampler="random", spp=4, integrator="nee", max_depth=1, rr_start_depth=0)
        out.append(float(r.image[..., 0].mean()))
    np.testing.assert_allclose(out[0], 0.5 / math.pi * 3.0, rtol=1e-5)
    np.testing.assert_allclose(out[0] / out[1], 4.0, rtol=1e-5)


def test_spot_light_cone_and_sun():
    s = small_light_scene(size=4)
    s.meshes = s.meshes[:1]
    s.lights = [Light("spot", position=(0, 0, 1), direction=(0, 0, -1), intensity=(3, 3, 3), cone_angle=0.3)]
    r = tracer.render(s, sampler="random", spp=2, integrator="nee", max_depth=1, rr_start_depth=0)
    np.testing.assert_allclose(r.image[..., 0].mean(), 0.5 / math.pi * 3.0, rtol=1e-5)
    s.lights = [Light("spot", position=(0, 0, 1), direction=(1, 0, 0), intensity=(3, 3, 3), cone_angle=0.3)]
    r = tracer.render(s, sampler="random", spp=2, integrator="nee", max_depth=1, rr_start_depth=0)
    assert r.image.max() == 0.0
    # A delta sun at 60 degrees from the normal: E = irradiance * cos.
    s.lights = [Light("directional", direction=(math.sin(math.pi / 3), 0, -math.cos(math.pi / 3)),
                      irradiance=(2, 2, 2), angle=0.0)]
    r = tracer.render(s, sampler="random", spp=2, integrator="nee", max_depth=1, rr_start_depth=0)
    np.testing.assert_allclose(r.image[..., 0].mean(), 0.5 / math.pi * 2.0 * 0.5, rtol=1e-5)


@pytest.mark.parametrize("integrator", ["path", "nee"])
def test_wide_sun_irradiance(integrator):
    # A sun of angular diameter 10 degrees straight overhead: E = irradiance (the
    # disk is small; cos varies by < 0.2% over it, accounted for exactly below).
    s = small_light_scene(size=8)
    s.meshes = s.meshes[:1]
    half = math.radians(5)
    s.lights = [Light("directional", direction=(0, 0, -1), irradiance=(2, 2, 2), angle=2 * half)]
    spp = 16 if integrator == "nee" else 20000
    r = tracer.render(s, sampler="random", spp=spp, integrator=integrator, max_depth=1, rr_start_depth=0, seed=4)
    # Irradiance from a uniform disk of radiance L = E / (pi sin^2 h) centred on the normal: L pi sin^2 h = E.
    expected = 0.5 / math.pi * 2.0
    v = r.image[..., 0].astype(np.float64)
    se = v.std(ddof=1) / math.sqrt(v.size)
    assert abs(v.mean() - expected) < 4 * se + 1e-6 * expected, (v.mean(), se, expected)
