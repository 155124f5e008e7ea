"""Blender half of pixel forensics: panel, operator, cursor pick, and the data it shows."""
import math
from types import SimpleNamespace

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")

import scene_builders as sb  # noqa: E402


def _scene(empty_scene):
    sb.add_camera(location=(0, -4, 1), rotation=(math.pi / 2, 0, 0))
    sb.add_quad("floor", [(-3, -3, 0), (3, -3, 0), (3, 3, 0), (-3, 3, 0)], sb.new_material("grey"))
    sb.set_world((1.0, 1.0, 1.0), 1.0)
    sb.set_resolution(12, 8)
    rs = empty_scene.sampling_lab
    rs.sampler, rs.randomize, rs.spp, rs.seed = "sobol", "owen", 8, 3
    return empty_scene


def test_register_panel_and_operator(addon):
    assert hasattr(bpy.types.Scene, "sampling_lab_forensics")
    assert bpy.types.SAMPLING_LAB_PT_forensics.bl_category == "Sampling Lab"
    assert hasattr(bpy.ops.sampling_lab, "pixel_forensics")


def test_forensics_shows_the_pixels_values_indices_and_estimates(addon, empty_scene):
    from sampling_lab.addon.experiments import forensics
    scene = _scene(empty_scene)
    f = scene.sampling_lab_forensics
    f.pixel_x, f.pixel_y, f.replicates, f.dims, f.size = 5, 2, 3, "pixel.x,pixel.y", 128
    assert bpy.ops.sampling_lab.pixel_forensics() == {"FINISHED"}
    lines = forensics.FORENSICS_STATUS[scene.name]
    assert lines[0].startswith("pixel 5,2") and "seed 3" in lines[1] and "8 spp" in lines[1]
    assert tuple(bpy.data.images[forensics.IMAGE_NAME].size) == (128, 128)
    rep = forensics.run_forensics(bpy.context, f)
    # The consumed in-pixel offsets are the sampler's points for that pixel (the library's own path).
    pts = addon.tracer.points("sobol", 8, 2, seed=3, randomize="owen", pixel=(5, 2), width=12, height=8)
    assert np.array_equal(rep["recorded"][:, :2], pts)
    assert rep["indices"] == list(range(8))
    assert all(np.isfinite(v) for v in rep["sigma"].values())


def test_cursor_pick_and_bad_dimensions_are_reported(addon, empty_scene):
    from sampling_lab.addon.experiments import forensics
    space = SimpleNamespace(cursor_location=(0.5, 0.99))
    assert forensics.cursor_pixel(space, 12, 8) == (6, 0)
    scene = _scene(empty_scene)
    scene.sampling_lab_forensics.dims = "nosuch,pixel.y"
    with pytest.raises(RuntimeError):
        bpy.ops.sampling_lab.pixel_forensics()
    assert forensics.FORENSICS_STATUS[scene.name][0].startswith("error:")
