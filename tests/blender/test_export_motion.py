"""Motion blur export (issue 29, item 5): the shutter interval of each shutter
position, the object and camera matrices at its open and close against bpy's
own matrices at those frame times (``frame_set`` with subframes) and the
closed form of linear keyframes, and what the export report says."""
from __future__ import annotations

import math

import bpy
import numpy as np
import pytest

import scene_builders as sb
from sampling_lab.addon.export import export_depsgraph
from sampling_lab.tracer.scene.scene_io import validate_scene

FRAME, SHUTTER = 5, 0.5
# Constant velocity from frame 0 to 10.
BOX_AT = {0: np.array([-1.0, 2.0, 0.0]), 10: np.array([3.0, 2.0, 1.0])}
CAM_AT = {0: np.array([0.0, -6.0, 1.0]), 10: np.array([1.0, -6.0, 1.5])}


def _along(keys, t):
    return keys[0] + (keys[10] - keys[0]) * t / 10.0


@pytest.fixture
def moving_scene(empty_scene):
    cam = sb.add_camera(location=tuple(CAM_AT[0]))
    sb.set_resolution(32, 24)
    box = sb.add_box("Box", (-0.5, -0.5, -0.5), (0.5, 0.5, 0.5))
    sb.add_box("Still", (-3, 3, -0.5), (-2, 4, 0.5))
    sb.animate_linear(box, "location", {f: tuple(v) for f, v in BOX_AT.items()})
    sb.animate_linear(cam, "location", {f: tuple(v) for f, v in CAM_AT.items()})
    scene = empty_scene
    scene.frame_set(FRAME)
    scene.render.use_motion_blur = True
    scene.render.motion_blur_shutter = SHUTTER
    return scene


def _matrices_at(scene, name, t):
    """bpy's world matrix of ``name`` at frame time t (frame_set with the subframe)."""
    frame = int(math.floor(t))
    scene.frame_set(frame, subframe=t - frame)
    m = np.array(bpy.data.objects[name].matrix_world, dtype=np.float64)
    scene.frame_set(FRAME)
    return m


@pytest.mark.parametrize("position, interval", [("START", (5.0, 5.5)), ("CENTER", (4.75, 5.25)),
                                                ("END", (4.5, 5.0))])
def test_object_and_camera_at_the_shutters_open_and_close(moving_scene, position, interval):
    scene = moving_scene
    scene.render.motion_blur_position = position
    result = export_depsgraph(bpy.context.evaluated_depsgraph_get(), scene=scene)
    s = validate_scene(result.scene)
    assert s.camera.shutter == pytest.approx(interval, abs=1e-6)
    assert scene.frame_current == FRAME and scene.frame_subframe == 0.0      # set back
    t0, t1 = interval
    box = next(m for m in s.meshes if m.name == "Box")
    local = np.array([v.co for v in bpy.data.objects["Box"].data.vertices])
    for t, got in ((t0, box.vertices), (t1, box.vertices_close)):
        m = _matrices_at(scene, "Box", t)
        np.testing.assert_allclose(got, local @ m[:3, :3].T + m[:3, 3], atol=1e-5)
        # Linear keys: the closed form of the position at frame time t.
        np.testing.assert_allclose(got.mean(axis=0), _along(BOX_AT, t), atol=1e-5)
    for t, got in ((t0, s.camera.to_world), (t1, s.camera.to_world_close)):
        np.testing.assert_allclose(got, _matrices_at(scene, "Camera", t), atol=1e-6)
        np.testing.assert_allclose(got[:3, 3], _along(CAM_AT, t), atol=1e-5)
    still = next(m for m in s.meshes if m.name == "Still")
    assert still.vertices_close is None
    lines = "\n".join(result.report)
    assert "object 'Box': 12 triangles" in lines and "moves during the shutter" in lines.split("object 'Box'")[1]
    assert "moves during the shutter" not in lines.split("object 'Still'")[1].split("\n")[0]
    assert f"camera 'Camera': shutter [{t0:g}, {t1:g}] frames ({position.lower()} on frame), moves" in lines


def test_motion_blur_off_exports_the_current_frame_without_a_shutter(moving_scene):
    moving_scene.render.use_motion_blur = False
    s = validate_scene(export_depsgraph(bpy.context.evaluated_depsgraph_get(), scene=moving_scene).scene)
    assert s.camera.shutter is None and s.camera.to_world_close is None
    box = next(m for m in s.meshes if m.name == "Box")
    assert box.vertices_close is None
    np.testing.assert_allclose(box.vertices.mean(axis=0), _along(BOX_AT, FRAME), atol=1e-5)


def test_object_motion_blur_switched_off_and_moving_emitters_stay_at_the_current_frame(moving_scene):
    bpy.data.objects["Box"].cycles.use_motion_blur = False
    lamp = sb.add_box("Lamp", (-0.2, -0.2, 3.0), (0.2, 0.2, 3.2), sb.new_material("Glow", "emission", (1, 1, 1)))
    sb.animate_linear(lamp, "location", {0: (0.0, 0.0, 0.0), 10: (1.0, 0.0, 0.0)})
    moving_scene.frame_set(FRAME)
    result = export_depsgraph(bpy.context.evaluated_depsgraph_get(), scene=moving_scene)
    s = validate_scene(result.scene)
    assert all(m.vertices_close is None for m in s.meshes)
    assert any("object 'Lamp': moves during the shutter but emits light" in w for w in result.warnings)
