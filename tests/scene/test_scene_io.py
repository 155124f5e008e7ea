"""Scene files: round trip, and one clear error per kind of bad input."""
import json

import numpy as np
import pytest

import tracer
from tracer.scene.scene_io import SceneError, load_scene, save_scene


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
    (lambda d: d["materials"][0]["components"][0].__setitem__("reflection_color", [1, 1, 1]),
     r"components\[0\].reflection_color: only a dielectric has a reflection_color, not a diffuse"),
    (lambda d: d["materials"][0].__setitem__("shininess", 3), r"materials\[0\].shininess: unknown field"),
    (lambda d: d["materials"][0].__setitem__("light_object", True),
     r"materials\[0\].components: a light object does not scatter light: expected no components, got 1"),
    (lambda d: d["materials"][3].__setitem__("light_object", 1), r"materials\[3\].light_object: expected true/false"),
    (lambda d: d["materials"][3].__setitem__("camera_visible", False),
     r"materials\[3\].camera_visible: only light objects \(light_object: true\) can be hidden"),
    (lambda d: d.__setitem__("lights", [{"type": "laser"}]), r"lights\[0\].type: unknown light type 'laser'"),
    (lambda d: d.__setitem__("lights", [{"type": "spot", "direction": [0, 0, 0], "position": [0, 0, 1],
                                          "intensity": [1, 1, 1]}]),
     r"lights\[0\].direction: must not be the zero vector"),
    (lambda d: d.__setitem__("lights", [{"type": "directional", "radius": 1.0, "direction": [0, 0, -1],
                                          "irradiance": [1, 1, 1]}]),
     r"lights\[0\].radius: only point and spot lights have a radius"),
    (lambda d: d.__setitem__("lights", [{"type": "point", "radius": -0.1, "position": [0, 0, 1],
                                          "intensity": [1, 1, 1]}]), r"lights\[0\].radius: must be >= 0"),
    (lambda d: d.__setitem__("lights", [{"type": "point", "radius": 0.1, "camera_visible": "yes",
                                          "position": [0, 0, 1], "intensity": [1, 1, 1]}]),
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


# ---------------------------------------------------------------- every field beyond its range or type (issue 32)

def _numeric_leaves(doc, path=()):
    """Paths of every number in a scene document (the free-form ``meta`` left out)."""
    if isinstance(doc, dict):
        for k, v in doc.items():
            if path == () and k == "meta":
                continue
            yield from _numeric_leaves(v, path + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield from _numeric_leaves(v, path + (i,))
    elif isinstance(doc, (int, float)) and not isinstance(doc, bool):
        yield path


def _set(doc, path, value):
    for k in path[:-1]:
        doc = doc[k]
    doc[path[-1]] = value


def _one_line_error(path):
    with pytest.raises(SceneError) as info:
        load_scene(path)
    text = str(info.value)
    # names the scene file, or the .npz beside it holding the arrays
    assert "\n" not in text and str(path.parent / path.stem) in text and len(text) < 700, text
    return text


def test_an_integer_beyond_float_range_in_any_numeric_field_is_one_error(tmp_path):
    """A 401-digit JSON integer in each numeric field of the bundled Cornell box's scene file:
    one SceneError naming the file (before: OverflowError tracebacks in 31 fields)."""
    from tracer_scenes import REPO
    import shutil
    src = REPO / "sample_scenes" / "cornell.json"
    base = json.loads(src.read_text())
    shutil.copy(REPO / "sample_scenes" / "cornell.npz", tmp_path / "cornell.npz")
    leaves = list(_numeric_leaves(base))
    assert len(leaves) > 25
    for leaf in leaves:
        doc = json.loads(src.read_text())
        _set(doc, leaf, 10 ** 400)
        path = tmp_path / "cornell.json"
        path.write_text(json.dumps(doc))
        _one_line_error(path)


@pytest.mark.parametrize("edit,message", [
    (lambda d: d.__setitem__("lights", 5), r"lights: expected a list, got 5"),
    (lambda d: d.__setitem__("meshes", False), r"meshes: expected a list, got False"),
    (lambda d: d["meshes"][0].__setitem__("vertices", ["a"]),
     r"meshes\[0\]\.vertices: expected the name of an array in box\.npz, got \['a'\]"),
    (lambda d: d["meshes"][0].__setitem__("vertices", {"x": 1}), r"meshes\[0\]\.vertices: expected the name"),
    (lambda d: d["camera"]["to_world"][0].__setitem__(0, "1"), r"camera\.to_world: expected a matrix of numbers"),
    (lambda d: d["camera"]["to_world"][0].__setitem__(0, True), r"camera\.to_world: expected a matrix of numbers"),
    (lambda d: d["camera"].__setitem__("aperture_raduis", 0.1),
     r"camera\.aperture_raduis: unknown field; did you mean 'aperture_radius'\?"),
    (lambda d: d["render"].__setitem__("smpler", "sobol"), r"render\.smpler: unknown field; did you mean 'sampler'\?"),
    (lambda d: d.__setitem__("backgrund", [0, 0, 0]), r"backgrund: unknown field; did you mean 'background'\?"),
    (lambda d: d.__setitem__("lights", [{"type": "point", "position": [0, 0, 1]}]), r"lights\[0\]\.intensity: missing"),
    (lambda d: d.__setitem__("lights", [{"type": "directional", "irradiance": [1, 1, 1]}]),
     r"lights\[0\]\.direction: missing"),
    (lambda d: d.__setitem__("lights", [{"type": "spot", "direction": [0, 0, -1], "intensity": [1, 1, 1]}]),
     r"lights\[0\]\.position: missing"),
    (lambda d: d["render"].__setitem__("seed", 0.5), r"box\.json: render\.seed must be an integer, got 0\.5"),
    (lambda d: d["render"].__setitem__("spp", 0), r"box\.json: render\.spp must be in \[1, 16777216\], got 0"),
    (lambda d: d["render"].__setitem__("rr_start_depth", 10 ** 30),
     r"box\.json: render\.rr_start_depth must be in \[0, 65536\]"),
    (lambda d: d["render"].__setitem__("integrator", 3), r"render\.integrator: expected a string, got 3"),
    (lambda d: d["render"].__setitem__("max_depth", -2), r"box\.json: render\.max_depth must be in \[0, 65536\]"),
    (lambda d: d["materials"][0].__setitem__("name", 7),
     r"materials\[0\]\.name: expected a string, got 7"),
])
def test_wrong_types_and_unknown_keys_are_refused(saved, edit, message):
    _edit(saved, edit)
    text = _one_line_error(saved)
    import re
    assert re.search(message, text), text


def test_a_huge_value_is_quoted_short(saved):
    _edit(saved, lambda d: d["camera"].__setitem__("aperture_radius", "x" * 5_000_000))
    text = _one_line_error(saved)
    assert "aperture_radius: expected a number" in text and "(5000002 characters)" in text


def test_nesting_too_deep_is_one_error(saved):
    deep = "[" * 200000 + "]" * 200000
    text = saved.read_text().replace('"background": [', f'"background": [{deep}, ', 1)
    saved.write_text(text)
    assert "nested too deeply" in _one_line_error(saved)


def _rewrite_member(npz, member, data):
    import zipfile
    tmp = npz.with_suffix(".tmp")
    with zipfile.ZipFile(npz) as src, zipfile.ZipFile(tmp, "w") as dst:
        for info in src.infolist():
            dst.writestr(info.filename, data if info.filename == member else src.read(info.filename))
    tmp.replace(npz)


def test_an_npy_header_claiming_more_than_the_file_holds_is_refused_before_allocating(saved):
    import io
    npz = saved.with_suffix(".npz")
    name = json.loads(saved.read_text())["meshes"][0]["vertices"] + ".npy"
    buf = io.BytesIO()
    np.save(buf, np.zeros((1, 3)))
    head, rest = buf.getvalue().split(b"\n", 1)
    # the same header length (numpy pads the header with spaces to a multiple of 64 bytes)
    claimed = head.replace(b"(1, 3), }", b"(4000000000000, 3), }")
    claimed = claimed.rstrip(b" ")[:len(head)].ljust(len(head))
    _rewrite_member(npz, name, claimed + b"\n" + rest)
    text = _one_line_error(saved)
    assert "claims shape (4000000000000, 3)" in text and "holds 24 bytes" in text


def test_a_zero_dimensional_infinite_material_id_is_one_error(saved):
    import io
    npz = saved.with_suffix(".npz")
    buf = io.BytesIO()
    np.save(buf, np.array(np.inf))
    _rewrite_member(npz, json.loads(saved.read_text())["meshes"][0]["material_ids"] + ".npy", buf.getvalue())
    assert "meshes[0].material_ids: expected an integer, got inf" in _one_line_error(saved)


def test_normals_of_any_length_are_normalised_without_warnings(tmp_path):
    import warnings
    from tracer.scene.model import Mesh
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float)
    scene = tracer.cornell_box(4, 4)
    for scale in (1e200, 1e-200):
        mesh = Mesh("m", v, np.array([[0, 1, 2]]), np.array([0]), normals=np.full((3, 3), scale))
        scene.meshes = [mesh]
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            tracer.scene.scene_io.validate_scene(scene)
        np.testing.assert_allclose(np.linalg.norm(mesh.normals, axis=1), 1.0, rtol=1e-15)
        np.testing.assert_allclose(mesh.normals, 1 / np.sqrt(3), rtol=1e-15)


def test_a_file_name_that_is_not_utf8_renders_and_writes(tmp_path):
    import os
    from cli_runner import run_cli
    folder = os.fsencode(str(tmp_path))
    name = os.fsdecode(folder + b"/box\xff.json")
    save_scene(tracer.cornell_box(4, 4), name)
    out = str(tmp_path / "o.exr")
    rc, _, err = run_cli(["render", name, "-o", out, "--spp", "1", "-q"])
    assert rc == 0, err
    assert tracer.read_exr(out)[1]["scene"].endswith("box\ufffd.json")


def test_a_dielectric_reflection_color_survives_a_round_trip(tmp_path):
    from tracer.scene.model import Component
    scene = tracer.cornell_box(8, 8)
    scene.materials[0].components = [Component("dielectric", (0.9, 1.0, 0.8), reflection_color=(1.0, 0.5, 0.25))]
    back = load_scene(save_scene(scene, tmp_path / "glass.json"))
    (c,) = back.materials[0].components
    assert c.color == pytest.approx((0.9, 1.0, 0.8)) and c.reflection_color == pytest.approx((1.0, 0.5, 0.25))
    scene.materials[0].components = [Component("dielectric", (0.9, 1.0, 0.8))]
    assert load_scene(save_scene(scene, tmp_path / "plain.json")).materials[0].components[0].reflection_color is None
