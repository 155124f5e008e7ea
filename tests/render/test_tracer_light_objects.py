"""Lights that block nothing: light objects (Blender's area and sphere lights)
and point/spot lights with a radius (Cycles' Soft Falloff disks).

Like Cycles' lights they add their emission to the camera and bounce rays that
cross them and are invisible to shadow rays; camera rays see them only when
``camera_visible``.  Each test has a twin with an ordinary (opaque) emitter in
the same place that gives a different answer, so the tests can fail.
"""
import math

import numpy as np
import pytest

import tracer
from tracer.scene.model import Camera, Material
from tracer.scene.scenes import look_at, quads_to_mesh
from tracer_scenes import rectangle_irradiance, sky_scene, small_light_scene

from test_tracer_estimators import mean_and_se


def _with_light_panel(scene, height, facing_up, radiance=5.0, light_object=True, camera_visible=True):
    """Add a 4 x 4 emitting square at ``height`` (y) above the origin."""
    a = 2.0
    quad = [[-a, height, -a], [a, height, -a], [a, height, a], [-a, height, a]]   # normal -y (down)
    if facing_up:
        quad = quad[::-1]
    scene.materials.append(Material("panel", [], emission=(radiance,) * 3, emission_two_sided=False,
                                    light_object=light_object, camera_visible=camera_visible))
    scene.meshes.append(quads_to_mesh("panel", [quad], len(scene.materials) - 1))
    return scene


@pytest.mark.parametrize("integrator", ["path", "nee"])
def test_light_object_casts_no_shadow(integrator):
    # A plane under a uniform sky, a light panel above it emitting upwards: the plane
    # still sees the whole sky, so every pixel is exactly albedo * sky.
    a, sky = 0.6, 2.0
    kw = dict(sampler="random", spp=16, integrator=integrator, max_depth=1, rr_start_depth=0)
    transparent = tracer.render(_with_light_panel(sky_scene(a, sky, kind="plane"), 2.0, True), **kw)
    np.testing.assert_allclose(transparent.image, a * sky, rtol=1e-6)
    # The same panel as an ordinary emitter hides part of the sky.
    opaque = tracer.render(_with_light_panel(sky_scene(a, sky, kind="plane"), 2.0, True, light_object=False), **kw)
    assert opaque.image.mean() < 0.9 * a * sky


@pytest.mark.parametrize("integrator", ["path", "nee"])
def test_light_object_lights_like_an_emitter(integrator):
    # The small square light of test_tracer_estimators as a light object: same irradiance.
    half, h, le, albedo = 0.05, 1.0, 100.0, 0.5
    s = small_light_scene(half, h, le, albedo, size=8)
    s.materials[1].light_object = True
    expected = albedo / math.pi * le * 4 * rectangle_irradiance(half, half, h)
    spp = 4096 if integrator == "path" else 64
    r = tracer.render(s, sampler="random", spp=spp, seed=5, integrator=integrator, max_depth=1, rr_start_depth=0)
    m, se = mean_and_se(r.image)
    assert abs(m - expected) < 4 * se + 1e-5 * expected, (m, se, expected)


def _looking_up_at_panel(facing_up, camera_visible, light_object=True):
    """Camera at the origin looking up (+y) through a light panel at y = 1 into a sky of 0.5."""
    cam = Camera(to_world=look_at([0, 0, 0], [0, 1, 0], [0, 0, 1]), width=4, height=4,
                 film_rect=(-0.5, 0.5, -0.5, 0.5))
    from tracer.scene.model import Scene
    s = Scene(camera=cam, materials=[], meshes=[], background=(0.5, 0.5, 0.5), source="<panel>")
    return _with_light_panel(s, 1.0, facing_up, radiance=5.0, light_object=light_object,
                             camera_visible=camera_visible)


@pytest.mark.parametrize("facing_up,camera_visible,expected", [
    (False, True, 5.5),     # front seen: emission plus the sky behind it
    (False, False, 0.5),    # hidden from the camera: only the sky
    (True, True, 0.5),      # back seen: one-sided, nothing emitted, the sky shows through
])
def test_camera_rays_pass_through_light_objects(facing_up, camera_visible, expected):
    r = tracer.render(_looking_up_at_panel(facing_up, camera_visible), sampler="random", spp=4)
    np.testing.assert_allclose(r.image, expected, rtol=1e-6)


def test_opaque_emitter_hides_what_is_behind_it():
    r = tracer.render(_looking_up_at_panel(False, True, light_object=False), sampler="random", spp=4)
    np.testing.assert_allclose(r.image, 5.0, rtol=1e-6)


def test_light_object_round_trips_through_the_scene_file(tmp_path):
    s = _looking_up_at_panel(False, False)
    path = tracer.save_scene(s, tmp_path / "panel.json")
    back = tracer.load_scene(path)
    m = back.materials[0]
    assert (m.light_object, m.camera_visible, m.emission_two_sided) == (True, False, False)
    np.testing.assert_array_equal(tracer.render(back, sampler="random", spp=2).image, 0.5)


def test_every_light_object_along_a_ray_adds_its_emission():
    # Two panels facing the camera, one behind the other, in front of the sky: 5 + 5 + 0.5.
    s = _looking_up_at_panel(False, True)
    _with_light_panel(s, 2.0, False, radiance=5.0)
    r = tracer.render(s, sampler="random", spp=4)
    np.testing.assert_allclose(r.image, 10.5, rtol=1e-6)


@pytest.mark.parametrize("scale", [1e-4, 1.0, 1e4])
def test_light_object_flush_with_a_ceiling_still_shines(scale):
    # A panel in the plane of a solid ceiling (a common way to place an area light): a tie
    # in distance counts the light as in front of the surface, for every camera sample
    # (and bounce ray: the same query).  Without the tie rule 1 sample in 8 missed it here.
    from tracer.scene.model import Component, Mesh
    s = _looking_up_at_panel(False, True)
    s.background = (0.0, 0.0, 0.0)
    s.materials.append(Material("ceiling", [Component("diffuse", (0.5, 0.5, 0.5))]))
    panel = s.meshes[0]
    panel.vertices = panel.vertices * scale        # the camera sits at the origin: same picture
    s.meshes.append(Mesh("ceiling", panel.vertices.copy(), panel.triangles[:, ::-1].copy(),
                         np.full(len(panel.triangles), len(s.materials) - 1)))
    r = tracer.render(s, sampler="random", spp=16, integrator="path", max_depth=0)
    np.testing.assert_allclose(r.image, 5.0, rtol=1e-6)


# ----------------------------------------------------------------- point and spot lights with a radius

def _floor_under_disk_light(radius, height, intensity, albedo, kind="point"):
    from tracer.scene.model import Light
    s = small_light_scene(0.05, 5.0, 0.0, albedo, size=8)        # the floor and the camera only
    s.meshes = s.meshes[:1]
    s.lights = [Light(type=kind, position=(0.0, 0.0, height), intensity=(intensity,) * 3, radius=radius,
                      direction=(0.0, 0.0, -1.0), cone_angle=0.6, blend=0.0)]
    return s


@pytest.mark.parametrize("integrator", ["nee", "path"])
@pytest.mark.parametrize("kind", ["point", "spot"])
def test_light_with_radius_gives_the_facing_disk_irradiance(integrator, kind):
    # Cycles' Soft Falloff light: a disk of radius r facing the shaded point, radiance
    # I / (pi r^2).  On its axis at distance h it gives E = I / (h^2 + r^2) (not I / h^2).
    r, h, inten, albedo = 0.4, 1.0, 20.0, 0.5
    expected = albedo / math.pi * inten / (h * h + r * r)
    spp = 2048 if integrator == "path" else 64
    scene = _floor_under_disk_light(r, h, inten, albedo, kind)
    res = tracer.render(scene, sampler="random", spp=spp, seed=4, integrator=integrator, max_depth=1,
                        rr_start_depth=0)
    m, se = mean_and_se(res.image)
    assert abs(m - expected) < 4 * se + 1e-5 * expected, (m, se, expected)
    assert abs(m - albedo / math.pi * inten / (h * h)) > 10 * se          # not a point light's I / h^2
    assert res.warnings == [] or all("cannot hit" not in w for w in res.warnings)


@pytest.mark.parametrize("camera_visible,expected", [(True, 20.0 / (math.pi * 0.4 ** 2) + 0.5), (False, 0.5)])
def test_camera_sees_a_light_with_radius_only_when_visible(camera_visible, expected):
    from tracer.scene.model import Light, Scene
    cam = Camera(to_world=look_at([0, 0, 0], [0, 1, 0], [0, 0, 1]), width=4, height=4,
                 film_rect=(-0.05, 0.05, -0.05, 0.05))
    s = Scene(camera=cam, background=(0.5, 0.5, 0.5), source="<disk>", materials=[Material("unused")],
              lights=[Light(type="point", position=(0.0, 2.0, 0.0), intensity=(20.0,) * 3, radius=0.4,
                            camera_visible=camera_visible)])
    r = tracer.render(s, sampler="random", spp=4, integrator="nee")
    np.testing.assert_allclose(r.image, expected, rtol=1e-6)


def test_light_radius_round_trips_through_the_scene_file(tmp_path):
    s = _floor_under_disk_light(0.4, 1.0, 20.0, 0.5, "spot")
    s.lights[0].camera_visible = True
    back = tracer.load_scene(tracer.save_scene(s, tmp_path / "disk.json"))
    assert (back.lights[0].radius, back.lights[0].camera_visible) == (0.4, True)
    kw = dict(sampler="random", spp=4, integrator="nee", max_depth=1, rr_start_depth=0)
    np.testing.assert_array_equal(tracer.render(back, **kw).image, tracer.render(s, **kw).image)
