"""Scene files: round trip, and one clear error per kind of bad input."""
import json

import numpy as np
import pytest

import tracer
from tracer.scene_io import SceneError, load_scene, save_scene


@pytest.fixture
def saved(tmp_path):
    path = save_scene(tracer.cornell_box(8, 8), tmp_path / "box.json")
    return path


def test_round_trip_renders_identically(saved):
    a = tracer.render(tracer.cornell_box(8, 8), sampler="random", spp=4).image
    b = tracer.render(load_scene(saved), sampler="random", spp=4).image
    np.testing.assert_array_equal(a, b)


def test_bundled_cornell_file_matches_builder():
    from tracer_scenes import REPO
    s = load_scene(REPO / "sample_scenes" / "cornell_box.json")
    ref = tracer.cornell_box()
    assert (s.camera.width, s.camera.height) == (256, 256)
    for m1, m2 in zip(s.meshes, ref.meshes):
        np.testing.assert_array_equal(m1.vertices, m2.vertices)
        np.testing.assert_array_equal(m1.triangles, m2.triangles)
    assert [m.emission for m in s.materials] == [tuple(map(float, m.emission)) for m in ref.materials]


def _edit(path, fn):
    doc = json.loads(path.read_text())
    fn(doc)
    path.write_text(json.dumps(doc))


CASES = [
    (lambda d: d.pop("camera"), r"camera: missing"),
    (lambda d: d.__setitem__("version", 99), r"version: unsupported version 99"),
    (lambda d: d.__setitem__("format", "obj"), r"format: expected 'sampling-lab-scene'"),
    (lambda d: d["camera"].__setitem__("resolution", [0, 8]), r"camera.resolution\[0\]: must be >= 1"),
    (lambda d: d["camera"].__setitem__("resolution", "8x8"), r"camera.resolution: expected \[width, height\]"),
    (lambda d: d["camera"].__setitem__("film_rect", [1, -1, -1, 1]), r"camera.film_rect: needs x_min < x_max"),
    (lambda d: d["camera"].__setitem__("to_world", [[0] * 4] * 4), r"camera.to_world: degenerate"),
    (lambda d: d["camera"].__setitem__("to_world", [[1, 0, 0]]), r"camera.to_world: expected shape \(4, 4\)"),
    (lambda d: d["camera"].__setitem__("focus_distance", 0), r"camera.focus_distance: must be > 0"),
    (lambda d: d["materials"][0]["components"][0].__setitem__("color", [1.2, 0, 0]),
     r"materials\[0\].components\[0\].color\[0\]: must be <= 1.0"),
    (lambda d: d["materials"][3].__setitem__("emission", [-1, 0, 0]), r"materials\[3\].emission\[0\]: must be >= 0"),
    (lambda d: d["materials"][3].__setitem__("emission", [float("nan"), 0, 0]),
     r"materials\[3\].emission\[0\]: must be finite"),
    (lambda d: d["materials"][0]["components"][0].__setitem__("type", "velvet"),
     r"components\[0\].type: unknown component type 'velvet'; valid: diffuse, conductor, dielectric"),
    (lambda d: d["materials"][0]["components"][0].__setitem__("weight", "1"),
     r"components\[0\].weight: expected a number, got '1'"),
    (lambda d: d["materials"][0].__setitem__("shininess", 3), r"materials\[0\].shininess: unknown field"),
    (lambda d: d["materials"][0].__setitem__("light_object", True),
     r"materials\[0\].components: a light object does not scatter light: expected no components, got 1"),
    (lambda d: d["materials"][3].__setitem__("light_object", 1), r"materials\[3\].light_object: expected true/false"),
    (lambda d: d["materials"][3].__setitem__("camera_visible", False),
     r"materials\[3\].camera_visible: only light objects \(light_object: true\) can be hidden"),
    (lambda d: d.__setitem__("lights", [{"type": "laser"}]), r"lights\[0\].type: unknown light type 'laser'"),
    (lambda d: d.__setitem__("lights", [{"type": "spot", "direction": [0, 0, 0]}]),
     r"lights\[0\].direction: must not be the zero vector"),
    (lambda d: d.__setitem__("lights", [{"type": "directional", "radius": 1.0}]),
     r"lights\[0\].radius: only point and spot lights have a radius"),
    (lambda d: d.__setitem__("lights", [{"type": "point", "radius": -0.1}]), r"lights\[0\].radius: must be >= 0"),
    (lambda d: d.__setitem__("lights", [{"type": "point", "radius": 0.1, "camera_visible": "yes"}]),
     r"lights\[0\].camera_visible: expected true/false, got 'yes'"),
    (lambda d: d.__setitem__("background", [1, 2]), r"background: expected a list of 3 numbers"),
    (lambda d: d.__setitem__("arrays", "missing.npz"), r"arrays: file .*missing.npz.* not found"),
    (lambda d: d["meshes"][0].__setitem__("vertices", "nope"), r"nope: array missing \(needed by meshes\[0\].vertices\)"),
]


@pytest.mark.parametrize("edit,message", CASES)
def test_bad_json_fields(saved, edit, message):
    _edit(saved, edit)
    with pytest.raises(SceneError, match=message) as info:
        load_scene(saved)
    assert str(saved.parent) in str(info.value)


def _edit_npz(path, key, value):
    npz_path = path.with_suffix(".npz")
    data = dict(np.load(npz_path))
    data[key] = value
    np.savez(npz_path, **data)


def test_bad_arrays(saved):
    v = np.load(saved.with_suffix(".npz"))["mesh0_vertices"].copy()
    v[1, 2] = np.inf
    _edit_npz(saved, "mesh0_vertices", v)
    with pytest.raises(SceneError, match=r"box.npz: meshes\[0\].vertices: contains a non-finite value at index \(1, 2\)"):
        load_scene(saved)


def test_triangle_index_out_of_range(saved):
    _edit_npz(saved, "mesh0_triangles", np.array([[0, 1, 2], [0, 2, 7]]))
    with pytest.raises(SceneError, match=r"meshes\[0\].triangles: triangle 1 has vertex index \[0, 2, 7\] out of range \[0, 4\)"):
        load_scene(saved)


def test_material_index_out_of_range(saved):
    _edit_npz(saved, "mesh0_material_ids", np.array([0, 9]))
    with pytest.raises(SceneError, match=r"meshes\[0\].material_ids: triangle 1 uses material 9, but there are 4"):
        load_scene(saved)


def test_wrong_shape(saved):
    _edit_npz(saved, "mesh0_vertices", np.zeros((4, 2)))
    with pytest.raises(SceneError, match=r"meshes\[0\].vertices: expected shape \(N, 3\), got \(4, 2\)"):
        load_scene(saved)


def test_not_json(tmp_path):
    p = tmp_path / "x.json"
    p.write_text("{oops")
    with pytest.raises(SceneError, match=r"x.json: not valid JSON"):
        load_scene(p)
    with pytest.raises(SceneError, match=r"cannot read scene file"):
        load_scene(tmp_path / "absent.json")


def test_pickled_arrays_are_refused(saved):
    npz_path = saved.with_suffix(".npz")
    data = dict(np.load(npz_path))
    data["mesh0_vertices"] = np.array([object()], dtype=object)
    np.savez(npz_path, **data)
    with pytest.raises(SceneError, match="cannot read arrays"):
        load_scene(saved)


def test_degenerate_triangles_are_dropped_and_counted(saved):
    v = np.load(saved.with_suffix(".npz"))["mesh0_vertices"]
    v = np.vstack([v, v[:1], v[:1] * 2])          # a duplicate vertex and a collinear one
    _edit_npz(saved, "mesh0_vertices", v)
    _edit_npz(saved, "mesh0_triangles", np.array([[0, 1, 2], [0, 2, 3], [0, 4, 0], [0, 4, 5]]))
    _edit_npz(saved, "mesh0_material_ids", np.array([0, 0, 0, 0]))
    s = load_scene(saved)
    assert len(s.meshes[0].triangles) == 2
    assert any("dropped 2 degenerate (zero-area) triangles" in w for w in s.warnings)
    r = tracer.render(s, sampler="random", spp=2)
    assert any("dropped 2 degenerate" in w for w in r.warnings)
    assert np.all(np.isfinite(r.image))
