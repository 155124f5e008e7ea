"""The same .blend gives the same picture in Cycles and in Sampling Lab.

For the three scenes of issue 4 -- the diffuse Cornell box with a mesh light;
sun + point + area lights with a coloured world; glossy and metal -- and
variants that stress one convention each (glass, rough glass, a large receiver,
a light close to a wall, an area light in the frame, motion blur), both engines render four seeds
at the same bounce limit (Cycles CPU, box filter
1 px, no clamping, no denoising, Standard view).  Requirements:

* mean radiance per channel within 2 % (and the noise of that comparison well
  below 2 %, so the test can fail);
* the images agree within noise: 8x8-pixel block means, z-scored by the
  variance measured from the seed differences, have a mean z^2 within 4
  standard deviations of its chi-square expectation (1 +- 4 sqrt(2/dof)).

Each scene is rendered once per session and both requirements are tested on
that comparison.
"""
from __future__ import annotations

import math

import bpy
import pytest

import make_sample_scenes as samples
from cycles_compare import compare, render_cycles, render_lab

SEEDS = (11, 5003, 91, 77777)

CASES = {
    # name: (builder, resolution, spp lab, spp cycles, bounces)
    "cornell": (lambda: samples.build_cornell(resolution=48), 256, 256, 4),
    "outdoor": (lambda: samples.build_outdoor(resolution=(64, 48), ground=4.0), 128, 128, 3),
    "glossy": (lambda: samples.build_glossy(resolution=(64, 48), glass=False, dof=True, floor=3.0), 128, 128, 3),
    # As the sample scene: glass sphere too (caustics through smooth glass, refraction).
    "glossy-glass": (lambda: samples.build_glossy(resolution=(64, 48), glass=True, dof=True, floor=3.0), 128, 128, 3),
    # The sample scene's own 30 m ground: a large receiving triangle.
    "outdoor-large-ground": (lambda: samples.build_outdoor(resolution=(64, 48), ground=30.0), 128, 128, 3),
    # Mesh light 2 cm below the ceiling: its back side (Cycles mesh emission is two-sided) lights the ceiling.
    "cornell-light-lowered": (lambda: _lowered(samples.build_cornell(resolution=48)), 256, 256, 4),
    # The area light in the frame, facing the camera and visible to it: Cycles' lights are transparent,
    # so the ground and the post behind it show through its emission.
    "outdoor-visible-light": (lambda: _panel_in_view(samples.build_outdoor(resolution=(64, 48), ground=4.0)),
                              128, 128, 3),
    # Blender's default point light with a radius (Soft Falloff on): a disk facing the shaded point,
    # here near the block and seen by the camera.
    "outdoor-soft-lamp": (lambda: _soft_lamp(samples.build_outdoor(resolution=(64, 48), ground=4.0)), 256, 256, 3),
    # An emitting ball inside a glass ball (issue 32, item 14): the radiance convention of refraction.
    # Cycles scales a refracted path by the Fresnel transmittance only (no 1/eta^2), so the floor gets
    # about n^2 T = 2.16 times the light it gets without the glass; pbrt's convention would give 0.96.
    "light-in-glass": (lambda: _light_in_glass(), 256, 256, 4),
    # Rough glass (issue 29, item 3): GGX microfacet reflection and refraction, a Glass BSDF sphere
    # (roughness 0.3) and a Principled transmission cube (roughness 0.6), NEE through the surfaces.
    "rough-glass": (lambda: samples.build_rough_glass(resolution=(64, 48)), 128, 128, 6),
    # Motion blur (issue 29, item 5): the sphere and the block move at constant velocity during
    # the shutter (half a frame, centred on frame 5) and the camera pans: both engines blur them
    # over the same interval (Cycles' 3 motion steps and our linear blend agree for such motion).
    "outdoor-motion": (lambda: samples.build_motion(resolution=(64, 48)), 128, 128, 3),
    # Textures (issue 29, item 1): a Checker Texture floor, Non-Color (linear) and sRGB (closest) images on
    # Diffuse and Principled colours, a Non-Color image (cubic) on a Glossy roughness.
    "textured": (lambda: samples.build_textured(resolution=(64, 48)), 128, 128, 3),
}


def _light_in_glass(ior=1.5):
    import scene_builders as sb
    floor = sb.new_material("Floor", "diffuse", (0.8, 0.8, 0.8))
    sb.add_quad("Floor", [(-3, -3, 0), (3, -3, 0), (3, 3, 0), (-3, 3, 0)], floor)
    for name, radius, mat in (("Emitter", 0.2, sb.new_material("Emit", "emission", (1, 1, 1), Strength=5.0)),
                              ("GlassBall", 0.4, sb.new_material("Glass", "glass", (1, 1, 1), IOR=ior))):
        bpy.ops.mesh.primitive_uv_sphere_add(radius=radius, location=(0, 0, 0.6), segments=64, ring_count=32)
        ob = bpy.context.active_object
        ob.name = name
        ob.data.materials.append(mat)
        bpy.ops.object.shade_smooth()
    sb.add_camera(location=(0.3, -0.2, 3.5), rotation=(0, 0, 0), lens=35.0)
    sb.set_resolution(64, 64)
    sb.set_world((0.0, 0.0, 0.0), 0.0)
    return bpy.context.scene


def _soft_lamp(scene):
    lamp = bpy.data.objects["Lamp"]
    lamp.data.shadow_soft_size = 0.4
    lamp.location = (-1.0, -1.2, 1.0)
    lamp.visible_camera = True
    bpy.context.view_layer.update()
    return scene


def _panel_in_view(scene):
    panel = bpy.data.objects["Panel"]
    panel.visible_camera = True
    panel.location = (1.2, -1.5, 1.3)
    panel.rotation_euler = (math.radians(-70), 0.0, math.radians(15))
    panel.data.energy = 3.0
    bpy.context.view_layer.update()
    return scene


def _lowered(scene, drop=0.02):
    bpy.data.objects["light"].location.z -= drop
    bpy.context.view_layer.update()
    return scene


_RESULTS = {}


def _comparison(empty_scene, tmp_path, name):
    if name not in _RESULTS:
        build, spp_lab, spp_cycles, bounces = CASES[name]
        samples.reset()
        scene = build()
        lab = [render_lab(scene, tmp_path / f"lab{s}.exr", spp_lab, s, bounces) for s in SEEDS]
        cyc = [render_cycles(scene, tmp_path / f"cycles{s}.exr", spp_cycles, s, bounces) for s in SEEDS]
        _RESULTS[name] = compare(lab, cyc)
        print(_RESULTS[name].summary(name))
    return _RESULTS[name]


@pytest.mark.parametrize("name", list(CASES))
def test_mean_radiance_matches_cycles(empty_scene, tmp_path, name):
    c = _comparison(empty_scene, tmp_path, name)
    assert all(c.se_mean < 0.005 * c.mean_cycles), f"comparison too noisy to test 2 %: {c.summary(name)}"
    assert all(abs(c.rel_diff) <= 0.02), c.summary(name)
    assert c.exact_blocks_ok, c.summary(name)


@pytest.mark.parametrize("name", list(CASES))
def test_images_match_cycles_within_noise(empty_scene, tmp_path, name):
    c = _comparison(empty_scene, tmp_path, name)
    assert c.chi2_per_dof <= 1 + 4 * math.sqrt(2 / c.dof), c.summary(name)
