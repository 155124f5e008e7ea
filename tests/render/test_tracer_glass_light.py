"""A light inside glass (issue 32, item 14): the radiance convention of refraction.

Sampling Lab follows Cycles: refraction through a smooth dielectric scales the
path weight by the Fresnel transmittance only, not by the 1/eta^2 of radiance
compression (pbrt-v4 and Mitsuba 3 divide by eta^2 in radiance mode).  The two
conventions agree whenever camera and lights are in the same medium (every
eta^2 a path picks up entering glass it gives back leaving it); they differ for a
light embedded in glass, where Cycles' (and so our) emission strength acts as a
*basic radiance* L / n^2 (the quantity that is invariant along a refracted ray):
the light emits n^2 times the power it would emit in air.  docs/scene-format.md,
"Refraction and radiance", states the convention; tests/blender/test_cycles.py
renders the same scene with Cycles ("light-in-glass").

Closed form.  An emitting ball of radius r and radiance L at the centre C of a
glass ball of radius R and index n.  A straight ray outside with impact parameter
b (distance of its line from C) meets the glass at sin(theta_out) = b / R,
refracts in the plane through C to sin(theta_in) = b / (n R), so its impact
parameter inside is exactly b / n: it reaches the emitter iff b < n r, carrying
L T(theta_out) with T = 1 - F the exact unpolarised Fresnel transmittance.  At
a floor point P at distance D from C, with a the unit vector from P to C,
directions at angle alpha from a have b = D sin(alpha) and the cos(phi) part of
the floor's cosine integrates to zero over the azimuth, so

    E(P) = 2 pi L a_z  integral_0^{asin(n r / D)} T(asin(D sin(alpha) / R)) cos(alpha) sin(alpha) d alpha,

against E0(P) = pi L a_z (r / D)^2 without the glass (a Lambertian ball lights a
point that sees all of it as a point source of intensity pi r^2 L).  The pixel a
camera sees at P on a diffuse floor of albedo rho is rho / pi * E(P).  With at
most one floor vertex and one refraction in (max_depth 3) no other path
contributes: a ray whose inside impact parameter is >= r keeps it through every
internal reflection and never meets the emitter.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

import tracer
from tracer.scene.model import Camera, Component, Light, Material, Scene
from tracer.scene.scenes import look_at, quads_to_mesh
from tracer_scenes import uv_sphere

N_GLASS, R_GLASS, R_EMIT, L_EMIT, ALBEDO = 1.5, 0.4, 0.12, 10.0, 0.5
C = np.array([0.0, 0.0, 0.7])
P = np.array([0.9, 0.0, 0.0])


def _fresnel_transmittance(cos_i, eta):
    """1 - F for unpolarised light arriving from air onto index eta (Born & Wolf 1.5.3)."""
    sin_t = math.sqrt(max(0.0, 1.0 - cos_i * cos_i)) / eta
    cos_t = math.sqrt(1.0 - sin_t * sin_t)
    r_s = (cos_i - eta * cos_t) / (cos_i + eta * cos_t)
    r_p = (eta * cos_i - cos_t) / (eta * cos_i + cos_t)
    return 1.0 - 0.5 * (r_s * r_s + r_p * r_p)


def floor_irradiance(glass: bool) -> float:
    d = np.linalg.norm(C - P)
    a_z = (C - P)[2] / d
    if not glass:
        return math.pi * L_EMIT * a_z * (R_EMIT / d) ** 2

    def integrand(alpha):
        sin_out = d * math.sin(alpha) / R_GLASS
        return _fresnel_transmittance(math.sqrt(1.0 - sin_out * sin_out), N_GLASS) * math.cos(alpha) * math.sin(alpha)
    value, err = quad(integrand, 0.0, math.asin(N_GLASS * R_EMIT / d), epsabs=0.0, epsrel=1e-10)
    return 2.0 * math.pi * L_EMIT * a_z * value


def glass_light_scene(glass=True, point_light=False, size=16):
    floor = quads_to_mesh("floor", [[[-20, -20, 0], [20, -20, 0], [20, 20, 0], [-20, 20, 0]]], 0)
    mats = [Material("floor", [Component("diffuse", (ALBEDO,) * 3)]),
            Material("emitter", [], emission=(L_EMIT,) * 3),
            Material("glass", [Component("dielectric", (1.0, 1.0, 1.0), ior=N_GLASS)])]
    meshes, lights = [floor], []
    if point_light:
        lights.append(Light("point", name="lamp", position=tuple(C), intensity=(10.0,) * 3))
    else:
        meshes.append(uv_sphere(R_EMIT, C, 64, 128, material=1, smooth=True, name="emitter"))
    if glass:
        meshes.append(uv_sphere(R_GLASS, C, 96, 192, material=2, smooth=True, name="glass"))
    t = 1e-4                                   # a 2e-4 wide patch of floor around P, seen from 5 cm above it
    cam = Camera(to_world=look_at(P + [0, 0, 0.05], P, [0, 1, 0]), width=size, height=size,
                 film_rect=(-t, t, -t, t))
    return Scene(camera=cam, materials=mats, meshes=meshes, lights=lights, source="<light in glass>")


def _floor_value(scene, spp, integrator):
    r = tracer.render(scene, sampler="random", spp=spp, seed=3, integrator=integrator, max_depth=3,
                      rr_start_depth=8, threads=2)
    v = r.image[..., 0].astype(np.float64).ravel()
    assert r.nonfinite == 0
    return v.mean(), v.std(ddof=1) / math.sqrt(v.size)


def test_the_closed_form_is_the_point_source_limit():
    # Without glass the floor sees the emitter as a point source; with glass the ratio is
    # n^2 times the mean transmittance, about 0.96 at near-normal incidence.
    ratio = floor_irradiance(True) / floor_irradiance(False)
    assert N_GLASS ** 2 * 0.95 < ratio < N_GLASS ** 2 * _fresnel_transmittance(1.0, N_GLASS)


@pytest.mark.parametrize("integrator", ["nee", "path"])
@pytest.mark.parametrize("glass", [False, True])
def test_a_light_inside_glass_lights_the_floor_as_cycles_convention_predicts(glass, integrator):
    # Pixel-to-pixel the camera's patch is flat to 1e-7; the spread is the noise of the path samples.
    mean, se = _floor_value(glass_light_scene(glass), 4096, integrator)
    expected = ALBEDO / math.pi * floor_irradiance(glass)
    # 4 standard errors plus the tessellation of the two balls (64 x 128 and 96 x 192 quads:
    # the emitter's silhouette and the glass's refraction each within about 0.3 %).
    assert abs(mean - expected) <= 4 * se + 0.006 * expected, (mean, se, expected)
    assert se < 0.02 * expected                # the test can tell 1 from the 1/n^2 = 0.44 of pbrt's convention


def test_a_point_light_inside_glass_is_a_caustic_and_says_so():
    # A delta light wrapped in smooth glass reaches the floor only on light -> specular -> diffuse
    # paths, which neither unidirectional integrator can sample: the floor is black, and the
    # render says why instead of leaving it black without a word.
    r = tracer.render(glass_light_scene(True, point_light=True, size=4), sampler="random", spp=64, seed=1,
                      integrator="nee", max_depth=8, threads=1)
    assert float(np.abs(r.image).max()) == 0.0
    warning = [w for w in r.warnings if "lamp" in w]
    assert len(warning) == 1 and "caustic" in warning[0], r.warnings
