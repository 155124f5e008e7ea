"""sample_scenes/*.blend and their exported scene files are what scripts/make_sample_scenes.py builds."""
from __future__ import annotations

import pathlib

import bpy
import numpy as np
import pytest

import make_sample_scenes as samples
from sampling_lab import tracer
from sampling_lab.addon.export import export_depsgraph
from sampling_lab.tracer.scene.scene_io import validate_scene

ROOT = pathlib.Path(__file__).resolve().parents[2]


def _area(m):
    v = np.asarray(m.vertices)[np.asarray(m.triangles)]
    return 0.5 * np.linalg.norm(np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), axis=1).sum()


def _sorted_rows(v):
    v = np.asarray(v, dtype=np.float64)
    return v[np.lexsort(v.T[::-1])]


def _same_scene(a, b):
    assert (a.camera.width, a.camera.height) == (b.camera.width, b.camera.height)
    np.testing.assert_allclose(a.camera.to_world, b.camera.to_world, atol=1e-9)
    np.testing.assert_allclose(a.camera.film_rect, b.camera.film_rect, atol=1e-12)
    assert (a.camera.aperture_radius, a.camera.focus_distance) == pytest.approx(
        (b.camera.aperture_radius, b.camera.focus_distance))
    assert [(m.name, m.emission, m.emission_two_sided, m.light_object, m.camera_visible,
             [(c.type, c.color, c.weight, c.roughness, c.ior, c.fresnel)
              for c in m.components]) for m in a.materials] == \
        [(m.name, pytest.approx(m.emission), m.emission_two_sided, m.light_object, m.camera_visible,
          [(c.type, pytest.approx(c.color), pytest.approx(c.weight), pytest.approx(c.roughness),
            pytest.approx(c.ior), c.fresnel) for c in m.components]) for m in b.materials]
    assert len(a.meshes) == len(b.meshes)
    for ma, mb in zip(a.meshes, b.meshes):
        assert ma.name == mb.name
        # The files are saved by Blender 4.2.0 and rebuilt here by the running bpy, whose UV-sphere
        # primitive numbers its vertices differently: compare the vertex sets, not the order.
        np.testing.assert_allclose(_sorted_rows(ma.vertices), _sorted_rows(mb.vertices), rtol=1e-12, atol=1e-12)
        # Blender may tessellate a reloaded quad along the other diagonal: compare the surface, not indices
        assert len(ma.triangles) == len(mb.triangles)
        assert _area(ma) == pytest.approx(_area(mb), rel=1e-6)
        assert np.array_equal(np.sort(ma.material_ids), np.sort(mb.material_ids))
    assert [(lt.type, lt.name) for lt in a.lights] == [(lt.type, lt.name) for lt in b.lights]
    assert a.background == pytest.approx(b.background)


@pytest.mark.parametrize("name", list(samples.SCENES))
def test_committed_sample_scenes_are_reproducible(addon, name):
    bpy.ops.wm.open_mainfile(filepath=str(ROOT / "sample_scenes" / f"{name}.blend"))
    from_blend = export_depsgraph(bpy.context.evaluated_depsgraph_get())
    assert from_blend.warnings == []
    samples.reset()
    samples.SCENES[name]()
    rebuilt = export_depsgraph(bpy.context.evaluated_depsgraph_get()).scene
    committed = tracer.load_scene(ROOT / "sample_scenes" / f"{name}.json")
    _same_scene(from_blend.scene, rebuilt)
    _same_scene(validate_scene(rebuilt), committed)
    assert committed.render["integrator"] == "nee"


def test_cornell_blend_is_the_tracer_cornell_box(addon):
    """Same geometry (mm, y up -> m, z up), reflectances, emission and field of view."""
    samples.reset()
    samples.build_cornell(resolution=256)
    ours = export_depsgraph(bpy.context.evaluated_depsgraph_get()).scene
    ref = tracer.cornell_box()
    for a, b in zip(ours.meshes, ref.meshes):
        v = np.asarray(b.vertices) * 1e-3
        np.testing.assert_allclose(a.vertices, np.stack([v[:, 0], -v[:, 2], v[:, 1]], axis=1), atol=1e-9)
    light = next(m for m in ours.materials if m.name == "Light")
    assert light.emission == pytest.approx(ref.materials[3].emission)
    assert ours.camera.film_rect == pytest.approx(ref.camera.film_rect)
