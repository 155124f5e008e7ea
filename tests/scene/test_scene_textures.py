"""Textures and UVs in scene files: a round trip keeps every value, and each kind of
bad input is one SceneError naming the field."""
import json
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from tracer_scenes import textured_quad_scene  # noqa: E402

from tracer.scene.model import Texture  # noqa: E402
from tracer.scene.scene_io import SceneError, load_scene, save_scene, validate_scene  # noqa: E402


def _scene():
    texels = np.random.default_rng(2).uniform(0, 1, (3, 5, 3)).astype(np.float32)
    s = textured_quad_scene(Texture("image", name="img", texels=texels, interpolation="cubic", extension="mirror"),
                            component="conductor")
    s.textures.append(Texture("checker", name="chk", color1=(1.0, 0.5, 0.0), color2=(0.0, 0.25, 1.0), scale=3.0))
    s.materials[0].components[0].roughness_texture = 1
    return s


def test_round_trip_keeps_textures_bindings_and_uvs(tmp_path):
    s = _scene()
    uvs = np.array(s.meshes[0].uvs)
    texels = np.array(s.textures[0].texels)
    back = load_scene(save_scene(s, tmp_path / "t.json"))
    a, b = back.textures
    assert (a.type, a.name, a.interpolation, a.extension) == ("image", "img", "cubic", "mirror")
    np.testing.assert_array_equal(a.texels, texels)
    assert a.texels.dtype == np.float32 and a.texels.shape == (3, 5, 3)
    assert (b.type, b.color1, b.color2, b.scale) == ("checker", (1.0, 0.5, 0.0), (0.0, 0.25, 1.0), 3.0)
    comp = back.materials[0].components[0]
    assert (comp.color_texture, comp.roughness_texture) == (0, 1)
    np.testing.assert_array_equal(back.meshes[0].uvs, uvs)


def _saved(tmp_path):
    return save_scene(_scene(), tmp_path / "t.json")


def _edit(path, fn):
    doc = json.loads(path.read_text())
    fn(doc)
    path.write_text(json.dumps(doc))


CASES = [
    (lambda d: d["textures"][0].__setitem__("interpolation", "smart"),
     r"textures\[0\].interpolation: unknown interpolation 'smart'; valid: closest, linear, cubic"),
    (lambda d: d["textures"][0].__setitem__("extension", "wrap"),
     r"textures\[0\].extension: unknown extension 'wrap'; valid: repeat, extend, clip, mirror"),
    (lambda d: d["textures"][1].__setitem__("type", "noise"), r"textures\[1\].type: unknown texture type 'noise'"),
    (lambda d: d["textures"][1].__setitem__("scale", "big"), r"textures\[1\].scale: expected a number"),
    (lambda d: d["textures"][1].__setitem__("color1", [2, 0, 0]), r"textures\[1\].color1\[0\]: must be <= 1.0"),
    (lambda d: d["textures"][1].__setitem__("texels", "x"), r"textures\[1\].texels: unknown field"),
    (lambda d: d["textures"][0].pop("texels"), r"textures\[0\].texels: missing"),
    (lambda d: d["textures"][0].__setitem__("texels", "nope"), r"nope: array missing \(needed by textures\[0\].texels\)"),
    (lambda d: d["materials"][0]["components"][0].__setitem__("color_texture", 2),
     r"materials\[0\].components\[0\].color_texture: must be <= 1"),
    (lambda d: d["materials"][0]["components"][0].__setitem__("roughness_texture", 0.5),
     r"materials\[0\].components\[0\].roughness_texture: expected an integer"),
    (lambda d: d["meshes"][0].pop("uvs"), r"meshes\[0\].uvs: missing: material 'quad' uses a texture"),
    (lambda d: d["meshes"][0].__setitem__("uvs", "mesh0_vertices"), r"meshes\[0\].uvs: expected shape \(N, 3, 2\)"),
]


@pytest.mark.parametrize("edit,message", CASES)
def test_bad_texture_fields_are_one_error_naming_the_field(tmp_path, edit, message):
    path = _saved(tmp_path)
    _edit(path, edit)
    with pytest.raises(SceneError, match=message):
        load_scene(path)


def test_bad_texels_and_a_diffuse_roughness_texture(tmp_path):
    s = _scene()
    s.textures[0].texels = np.full((2, 2, 3), np.nan)
    with pytest.raises(SceneError, match=r"textures\[0\].texels: contains a non-finite value at index \(0, 0, 0\)"):
        validate_scene(s)
    s = _scene()
    s.textures[0].texels = np.zeros((2, 2, 4))
    with pytest.raises(SceneError, match=r"textures\[0\].texels: expected shape \(N, N, 3\)"):
        validate_scene(s)
    s = _scene()
    s.materials[0].components[0].type = "diffuse"
    with pytest.raises(SceneError, match=r"components\[0\].roughness_texture: a diffuse component has no roughness"):
        validate_scene(s)
    s = _scene()
    s.textures = []
    s.materials[0].components[0].roughness_texture = None
    with pytest.raises(SceneError, match=r"components\[0\].color_texture: refers to texture 0, but the scene has "
                                         r"no textures"):
        validate_scene(s)


def test_uvs_follow_dropped_degenerate_triangles():
    s = _scene()
    mesh = s.meshes[0]
    mesh.vertices = np.vstack([mesh.vertices, [[5, 5, 5]]])
    mesh.triangles = np.vstack([mesh.triangles, [[4, 4, 4]]])            # zero area: dropped
    mesh.material_ids = np.append(mesh.material_ids, 0)
    mesh.uvs = np.concatenate([mesh.uvs, np.full((1, 3, 2), 9.0)])
    kept = np.array(mesh.uvs[:2])
    validate_scene(s)
    np.testing.assert_array_equal(s.meshes[0].uvs, kept)
