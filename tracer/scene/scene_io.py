"""Reading, validating and writing scene files (``docs/scene-format.md``).

A scene is a JSON description plus an ``.npz`` holding the triangle arrays,
loaded with ``allow_pickle=False``.  Validation happens here, once, at the
boundary: nothing reaches the Numba kernels unchecked, and every problem is
reported as one :class:`SceneError` naming the file and the field.
"""
from __future__ import annotations

import difflib
import json
import math
import os
import zipfile
import zlib
from pathlib import Path

import numpy as np

from .model import (COMPONENT_TYPES, EXTENSIONS, INTERPOLATIONS, LIGHT_TYPES, SCENE_FORMAT, SCENE_VERSION,
                    TEXTURE_TYPES, Camera, Component, Light, Material, Mesh, Scene, Texture, default_roughness)


# Largest radiance-like input (emission, background, light intensity and irradiance, and the
# radiance of a point light's disk): the image is float32 (largest value 3.4e38), and a pixel is
# the radiance times weights of order 1, so 1e30 leaves eight orders of magnitude of headroom.
MAX_RADIANCE = 1e30
# Largest |coordinate| or length (vertices, positions, camera matrix entries, film rectangle,
# lens): the kernels square distances and multiply coordinates in float64 (largest 1.8e308),
# so squares of sums of such values (up to ~1e61) stay far from overflow.
MAX_COORDINATE = 1e30
# A triangle is degenerate when its doubled area |e1 x e2| is below this fraction of the
# square of its longest edge (the height / longest-edge ratio), judged on its own size so that
# a small triangle far from the origin is kept.
DEGENERATE_FLATNESS = 1e-14


class SceneError(ValueError):
    """A scene file (or an in-memory Scene) is invalid.  The message names the file and field."""


QUOTE_LIMIT = 200     # characters of an offending value quoted in a message


def quoted(value, limit=QUOTE_LIMIT):
    """``repr(value)``, cut to about ``limit`` characters (a 50 MB string is not echoed back)."""
    text = repr(value)
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text)} characters)"


def printable(path):
    """A file name as text that any stream or file header can hold (undecodable bytes as U+FFFD)."""
    return os.fsencode(str(path)).decode("utf-8", "replace")


# Fields of each object of a scene file (docs/scene-format.md); anything else is refused.
TOP_FIELDS = {"format", "version", "arrays", "camera", "materials", "lights", "background", "render", "meta",
              "meshes", "textures"}
MESH_ARRAYS = ("vertices", "triangles", "material_ids", "normals", "smooth", "uvs", "vertices_close", "normals_close")
MESH_FIELDS = {"name", *MESH_ARRAYS}
COMPONENT_FIELDS = {"type", "color", "weight", "roughness", "ior", "fresnel", "reflection_color", "color_texture",
                    "roughness_texture"}
TEXTURE_FIELDS = {"image": {"type", "name", "texels", "interpolation", "extension"},
                  "checker": {"type", "name", "color1", "color2", "scale"}}
# Largest image texture side (texels): Blender's own limit is 65536 as well.
MAX_TEXTURE_SIDE = 65536
CAMERA_FIELDS = {"to_world", "resolution", "film_rect", "aperture_radius", "focus_distance", "shutter",
                 "to_world_close"}
RENDER_FIELDS = {"sampler", "randomize", "mapping", "spp", "seed", "integrator", "max_depth", "rr_start_depth",
                 "rr_threshold", "mis", "outline_samples", "threads", "sampler_module", "sampler_options"}
# What each light type needs; the others of LIGHT_FIELDS are optional.
LIGHT_REQUIRED = {"point": ("position", "intensity"), "spot": ("position", "intensity", "direction"),
                  "directional": ("direction", "irradiance")}


class _Checker:
    """Validation helpers that prefix every message with the source and field path."""

    def __init__(self, source):
        self.source = source

    def fail(self, field, message):
        raise SceneError(f"{printable(self.source)}: {field}: {message}")

    def get(self, obj, key, field, default=None, required=True):
        if not isinstance(obj, dict):
            self.fail(field, f"expected an object, got {type(obj).__name__}")
        if key not in obj:
            if required:
                self.fail(f"{field}.{key}" if field else key, "missing")
            return default
        return obj[key]

    def number(self, value, field, lo=None, hi=None, lo_open=False, integer=False):
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
            self.fail(field, f"expected a number, got {quoted(value)}")
        try:
            v = float(value)
        except OverflowError:                 # an integer beyond float64's range (a 401-digit literal)
            self.fail(field, f"{quoted(value, 40)} is too large: beyond the range of a float (1.8e308)")
        if integer and not v.is_integer():
            self.fail(field, f"expected an integer, got {quoted(value)}")
        if not math.isfinite(v):
            self.fail(field, f"must be finite, got {quoted(value)}")
        if lo is not None and (v < lo or (lo_open and v == lo)):
            self.fail(field, f"must be {'>' if lo_open else '>='} {lo}, got {quoted(value)}")
        if hi is not None and v > hi:
            self.fail(field, f"must be <= {hi}, got {quoted(value)}")
        return int(v) if integer else v

    def vector(self, value, field, n=3, lo=None, hi=None):
        if not isinstance(value, (list, tuple, np.ndarray)) or len(value) != n:
            self.fail(field, f"expected a list of {n} numbers, got {quoted(value)}")
        return tuple(self.number(v, f"{field}[{i}]", lo=lo, hi=hi) for i, v in enumerate(value))

    def array(self, value, field, shape, kind):
        """Check an array's shape ((-1 = any) and dtype kind ('f' or 'i')."""
        if not isinstance(value, np.ndarray):
            self.fail(field, f"expected an array, got {type(value).__name__}")
        if value.dtype.kind == "c":
            self.fail(field, f"expected real numbers, got complex dtype {value.dtype}")
        if value.ndim != len(shape) or any(s not in (-1, d) for s, d in zip(shape, value.shape)):
            want = "(" + ", ".join("N" if s == -1 else str(s) for s in shape) + ")"
            self.fail(field, f"expected shape {want}, got {value.shape}")
        if kind == "f":
            if value.dtype.kind not in "fiu":
                self.fail(field, f"expected a numeric array, got dtype {value.dtype}")
            value = value.astype(np.float64)
            if not np.all(np.isfinite(value)):
                bad = np.argwhere(~np.isfinite(value))[0]
                self.fail(field, f"contains a non-finite value at index {tuple(int(b) for b in bad)}")
        elif kind == "i":
            if value.dtype.kind not in "iu":
                self.fail(field, f"expected an integer array, got dtype {value.dtype}")
            value = value.astype(np.int64)
        return value


# --------------------------------------------------------------------------- validation

def validate_scene(scene: Scene) -> Scene:
    """Check an in-memory :class:`Scene` and normalise it (float64/int64 arrays,
    tuples).  Degenerate triangles are dropped and counted in ``scene.warnings``.

    Raises
    ------
    SceneError
        With the source, the field and the offending value.
    """
    c = _Checker(scene.source)
    _validate_camera(c, scene.camera)
    if not scene.materials:
        c.fail("materials", "at least one material is required")
    if not isinstance(scene.textures, (list, tuple)):
        c.fail("textures", "expected a list")
    ac = _Checker(scene.arrays_source or scene.source)
    for i, tex in enumerate(scene.textures):
        _validate_texture(c, ac, tex, f"textures[{i}]")
    names = set()
    for i, m in enumerate(scene.materials):
        _validate_material(c, m, f"materials[{i}]", len(scene.textures))
        names.add(m.name)
    textured = [uses_textures(m) for m in scene.materials]
    for i, mesh in enumerate(scene.meshes):
        _validate_mesh(ac, mesh, f"meshes[{i}]", scene.materials, textured, scene.warnings)
        _validate_mesh_motion(c, mesh, f"meshes[{i}]", scene)
    for i, light in enumerate(scene.lights):
        _validate_light(c, light, f"lights[{i}]")
    scene.background = _radiance(c, scene.background, "background")
    if not isinstance(scene.render, dict):
        c.fail("render", "expected an object")
    scene.render = _validate_render_block(c, scene.render)
    return scene


def _validate_render_block(c, block):
    """The scene's default render settings: known fields of the right types and ranges,
    named ``render.FIELD`` in messages (the values are used by every command that renders)."""
    from .render_settings import FIELDS, RenderSettings, check_int, checked
    _no_unknown(c, block, "render", RENDER_FIELDS)
    for key in ("sampler", "randomize", "mapping", "integrator", "mis", "sampler_module"):
        if block.get(key) is not None and not isinstance(block[key], str):
            c.fail(f"render.{key}", f"expected a string, got {quoted(block[key])}")
    if block.get("sampler_options") is not None and not isinstance(block["sampler_options"], dict):
        c.fail("render.sampler_options", f"expected an object, got {quoted(block['sampler_options'])}")
    name = printable(c.source)
    try:
        for key, hi in (("spp", 1 << 24), ("seed", (1 << 63) - 1)):
            if block.get(key) is not None:
                check_int(f"{name}: render.{key}", block[key], 1 if key == "spp" else 0, hi)
        given = {k: block[k] for k in FIELDS if block.get(k) is not None}
        if given:
            base = RenderSettings(**{k: v for k, v in given.items() if k != "threads"})
            if "threads" in given:
                check_int(f"{name}: render.threads", given["threads"], 1)
            checked(base, {k: f"{name}: render.{k}" for k in FIELDS})
    except (ValueError, OverflowError) as exc:
        raise SceneError(str(exc)) from None
    return block


def _radiance(c, value, field):
    """Three radiance-like numbers in [0, MAX_RADIANCE]."""
    v = c.vector(value, field, lo=0.0)
    for i, x in enumerate(v):
        if x > MAX_RADIANCE:
            c.fail(f"{field}[{i}]", f"{value[i]!r} is too large: at most {MAX_RADIANCE:g} (the image is float32, "
                                    f"largest 3.4e38, and light is multiplied by weights on its way)")
    return v


def _coordinates(c, value, field, n=3):
    """n finite numbers of magnitude at most MAX_COORDINATE."""
    v = c.vector(value, field, n=n)
    for i, x in enumerate(v):
        if abs(x) > MAX_COORDINATE:
            c.fail(f"{field}[{i}]", f"{value[i]!r} is too large: coordinates must be within +-{MAX_COORDINATE:g} "
                                    f"(products of coordinates would overflow)")
    return v


def _check_magnitude(c, arr, field):
    """Every entry of ``arr`` (finite, checked by the caller) within +-MAX_COORDINATE."""
    if arr.size and np.abs(arr).max() > MAX_COORDINATE:
        bad = np.unravel_index(int(np.argmax(np.abs(arr))), arr.shape)
        c.fail(field, f"value {arr[bad]!r} at index {tuple(int(b) for b in bad)} is too large: coordinates must be "
                      f"within +-{MAX_COORDINATE:g} (products of coordinates would overflow)")


def _validate_camera(c, cam):
    if not isinstance(cam, Camera):
        c.fail("camera", "missing or not a camera")
    cam.to_world = _camera_matrix(c, cam.to_world, "camera.to_world")
    cam.width = c.number(cam.width, "camera.resolution[0]", lo=1, hi=65536, integer=True)
    cam.height = c.number(cam.height, "camera.resolution[1]", lo=1, hi=65536, integer=True)
    fr = _coordinates(c, cam.film_rect, "camera.film_rect", n=4)
    if not (fr[1] > fr[0] and fr[3] > fr[2]):
        c.fail("camera.film_rect", f"needs x_min < x_max and y_min < y_max, got {list(fr)}")
    cam.film_rect = fr
    cam.aperture_radius = c.number(cam.aperture_radius, "camera.aperture_radius", lo=0.0, hi=MAX_COORDINATE)
    cam.focus_distance = c.number(cam.focus_distance, "camera.focus_distance", lo=0.0, lo_open=True,
                                  hi=MAX_COORDINATE)
    if cam.focus_distance < 1.0 / MAX_COORDINATE:
        c.fail("camera.focus_distance", f"{cam.focus_distance!r} is too small: at least {1.0 / MAX_COORDINATE:g} "
                                        f"(ray directions would underflow)")
    if cam.shutter is not None:
        s = c.vector(cam.shutter, "camera.shutter", n=2)
        if s[1] < s[0]:
            c.fail("camera.shutter", f"close must not precede open, got {list(s)}")
        cam.shutter = s
    if cam.to_world_close is not None:
        if cam.shutter is None:
            c.fail("camera.to_world_close", "a camera that moves needs camera.shutter [open, close]")
        cam.to_world_close = _camera_matrix(c, cam.to_world_close, "camera.to_world_close")


def _camera_matrix(c, value, field):
    """A camera-to-world matrix: (4, 4), finite, within range, non-singular."""
    m = c.array(np.asarray(value, dtype=float) if not isinstance(value, np.ndarray)
                else value, field, (4, 4), "f")
    _check_magnitude(c, m, field)
    r = m[:3, :3]
    big = float(np.abs(r).max())
    unit = np.linalg.norm(r / big, axis=0) if big > 0.0 else np.zeros(3)     # no under/overflow
    lengths = unit * big
    # Singular (or nearly so) relative to the scale of its columns.
    if not np.all(unit > 0.0) or abs(np.linalg.det(r / big / unit)) < 1e-12:
        c.fail(field, "degenerate (singular) rotation/scale part")
    if lengths.min() < 1.0 / MAX_COORDINATE:
        c.fail(field, f"scale {lengths.min():.3g} of the rotation/scale part is too small: at least "
                      f"{1.0 / MAX_COORDINATE:g} (ray directions would underflow)")
    return m


def uses_textures(material) -> bool:
    """Whether one of the material's components is bound to a texture."""
    return any(k.color_texture is not None or k.roughness_texture is not None for k in material.components)


def _validate_texture(c, ac, tex, field):
    """A :class:`Texture`: its type and fields; an image's texels (ac: the arrays'
    checker) become a C-contiguous float32 (H, W, 3) array."""
    if not isinstance(tex, Texture):
        c.fail(field, "not a texture")
    if tex.type not in TEXTURE_TYPES:
        c.fail(f"{field}.type", f"unknown texture type {quoted(tex.type)}; valid: {', '.join(TEXTURE_TYPES)}")
    if not isinstance(tex.name, str):
        c.fail(f"{field}.name", f"expected a string, got {quoted(tex.name)}")
    if tex.type == "checker":
        tex.color1 = c.vector(tex.color1, f"{field}.color1", lo=0.0, hi=1.0)
        tex.color2 = c.vector(tex.color2, f"{field}.color2", lo=0.0, hi=1.0)
        tex.scale = c.number(tex.scale, f"{field}.scale", lo=-1e6, hi=1e6)
        return
    if tex.interpolation not in INTERPOLATIONS:
        c.fail(f"{field}.interpolation", f"unknown interpolation {quoted(tex.interpolation)}; valid: "
                                         f"{', '.join(INTERPOLATIONS)}")
    if tex.extension not in EXTENSIONS:
        c.fail(f"{field}.extension", f"unknown extension {quoted(tex.extension)}; valid: {', '.join(EXTENSIONS)}")
    if tex.texels is None:
        c.fail(f"{field}.texels", "missing: an image texture needs its texels (H, W, 3)")
    t = ac.array(np.asarray(tex.texels), f"{field}.texels", (-1, -1, 3), "f")
    if not (1 <= t.shape[0] <= MAX_TEXTURE_SIDE and 1 <= t.shape[1] <= MAX_TEXTURE_SIDE):
        ac.fail(f"{field}.texels", f"image of {t.shape[1]} x {t.shape[0]} texels: each side must be 1 to "
                                   f"{MAX_TEXTURE_SIDE}")
    if np.abs(t).max() > MAX_RADIANCE:
        ac.fail(f"{field}.texels", f"a value beyond +-{MAX_RADIANCE:g}")
    tex.texels = np.ascontiguousarray(t, dtype=np.float32)


def _texture_index(c, value, field, n_textures):
    """A component's texture binding: None or an index into the scene's textures."""
    if value is None:
        return None
    if n_textures == 0:
        c.fail(field, f"refers to texture {quoted(value)}, but the scene has no textures")
    return c.number(value, field, lo=0, hi=n_textures - 1, integer=True)


def _validate_uvs(c, mesh, field, textured, materials):
    """The mesh's per-corner UVs (T, 3, 2): finite; required where a triangle's
    material uses a texture."""
    t = len(mesh.triangles)
    if mesh.uvs is None:
        used = [i for i in np.unique(mesh.material_ids) if textured[int(i)]] if t else []
        if used:
            c.fail(f"{field}.uvs", f"missing: material {materials[int(used[0])].name!r} uses a texture, so "
                                   f"the mesh needs texture coordinates (T, 3, 2)")
        return None
    uv = c.array(np.asarray(mesh.uvs), f"{field}.uvs", (-1, 3, 2), "f")
    if len(uv) != t:
        c.fail(f"{field}.uvs", f"expected {t} triangles' corners (T, 3, 2), got shape {uv.shape}")
    if uv.size and np.abs(uv).max() > MAX_COORDINATE:
        c.fail(f"{field}.uvs", f"a value beyond +-{MAX_COORDINATE:g}")
    return uv


def _validate_material(c, m, field, n_textures=0):
    if not isinstance(m, Material):
        c.fail(field, "not a material")
    if not isinstance(m.name, str):
        c.fail(f"{field}.name", f"expected a string, got {m.name!r}")
    m.emission = _radiance(c, m.emission, f"{field}.emission")
    if not isinstance(m.emission_two_sided, bool):
        c.fail(f"{field}.emission_two_sided", f"expected true/false, got {m.emission_two_sided!r}")
    for flag in ("light_object", "camera_visible"):
        if not isinstance(getattr(m, flag), bool):
            c.fail(f"{field}.{flag}", f"expected true/false, got {getattr(m, flag)!r}")
    if not isinstance(m.components, (list, tuple)):
        c.fail(f"{field}.components", "expected a list")
    if m.light_object and len(m.components):
        c.fail(f"{field}.components", "a light object does not scatter light: expected no components, "
                                      f"got {len(m.components)}")
    if not m.camera_visible and not m.light_object:
        c.fail(f"{field}.camera_visible", "only light objects (light_object: true) can be hidden from the camera")
    total = 0.0
    for j, comp in enumerate(m.components):
        f = f"{field}.components[{j}]"
        if not isinstance(comp, Component):
            c.fail(f, "not a component")
        if comp.type not in COMPONENT_TYPES:
            c.fail(f"{f}.type", f"unknown component type {comp.type!r}; valid: {', '.join(COMPONENT_TYPES)}")
        comp.color = c.vector(comp.color, f"{f}.color", lo=0.0, hi=1.0)
        comp.weight = c.number(comp.weight, f"{f}.weight", lo=0.0, hi=1.0)
        comp.roughness = c.number(comp.roughness, f"{f}.roughness", lo=0.0, hi=1.0)
        comp.ior = c.number(comp.ior, f"{f}.ior", lo=1e-3, hi=100.0)
        if comp.reflection_color is not None:
            if comp.type != "dielectric":
                c.fail(f"{f}.reflection_color", f"only a dielectric has a reflection_color, not a {comp.type}")
            comp.reflection_color = c.vector(comp.reflection_color, f"{f}.reflection_color", lo=0.0, hi=1.0)
        if comp.fresnel not in ("none", "schlick"):
            c.fail(f"{f}.fresnel", f"unknown fresnel {comp.fresnel!r}; valid: none, schlick")
        comp.color_texture = _texture_index(c, comp.color_texture, f"{f}.color_texture", n_textures)
        comp.roughness_texture = _texture_index(c, comp.roughness_texture, f"{f}.roughness_texture", n_textures)
        if comp.roughness_texture is not None and comp.type == "diffuse":
            c.fail(f"{f}.roughness_texture", "a diffuse component has no roughness")
        total += comp.weight
    if total > 1.0 + 1e-6:
        c.fail(f"{field}.components", f"weights sum to {total:g} > 1 (energy would be created)")


def _validate_mesh(c, mesh, field, materials, textured, warnings):
    n_materials = len(materials)
    if not isinstance(mesh, Mesh):
        c.fail(field, "not a mesh")
    v = c.array(np.asarray(mesh.vertices), f"{field}.vertices", (-1, 3), "f")
    _check_magnitude(c, v, f"{field}.vertices")
    t = c.array(np.asarray(mesh.triangles), f"{field}.triangles", (-1, 3), "i")
    mid = np.asarray(mesh.material_ids)
    if mid.ndim == 0:
        mid = np.full(len(t), c.number(mid.item() if mid.dtype.kind in "biuf" else mid, f"{field}.material_ids",
                                       lo=0, integer=True))
    mid = c.array(mid, f"{field}.material_ids", (len(t),), "i")
    if len(t) and (t.min() < 0 or t.max() >= len(v)):
        bad = int(np.argmax((t < 0).any(1) | (t >= len(v)).any(1)))
        c.fail(f"{field}.triangles", f"triangle {bad} has vertex index {t[bad].tolist()} out of range "
                                     f"[0, {len(v)})")
    if len(mid) and (mid.min() < 0 or mid.max() >= n_materials):
        bad = int(np.argmax((mid < 0) | (mid >= n_materials)))
        c.fail(f"{field}.material_ids", f"triangle {bad} uses material {int(mid[bad])}, "
                                        f"but there are {n_materials} materials")
    n = None
    if mesh.normals is not None:
        n = c.array(np.asarray(mesh.normals), f"{field}.normals", (len(v), 3), "f")
        # normalised by the largest component first: no overflow (1e200) or underflow (1e-200)
        big = np.abs(n).max(axis=1) if len(n) else np.zeros(0)
        if np.any(big == 0.0):
            c.fail(f"{field}.normals", f"normal {int(np.argmax(big == 0.0))} has zero length")
        n = n / big[:, None]
        n = n / np.linalg.norm(n, axis=1)[:, None]
    v1 = n1 = None
    if getattr(mesh, "vertices_close", None) is not None:
        v1 = c.array(np.asarray(mesh.vertices_close), f"{field}.vertices_close", (len(v), 3), "f")
        _check_magnitude(c, v1, f"{field}.vertices_close")
    if getattr(mesh, "normals_close", None) is not None:
        if v1 is None:
            c.fail(f"{field}.normals_close", "normals at shutter close need vertices_close (a moving mesh)")
        if n is None:
            c.fail(f"{field}.normals_close", "a mesh without normals has no normals at shutter close")
        n1 = c.array(np.asarray(mesh.normals_close), f"{field}.normals_close", (len(v), 3), "f")
        big = np.abs(n1).max(axis=1) if len(n1) else np.zeros(0)
        if np.any(big == 0.0):
            c.fail(f"{field}.normals_close", f"normal {int(np.argmax(big == 0.0))} has zero length")
        n1 = n1 / big[:, None]
        n1 = n1 / np.linalg.norm(n1, axis=1)[:, None]
    smooth = None
    if mesh.smooth is not None:
        smooth = np.asarray(mesh.smooth)
        if smooth.shape != (len(t),) or smooth.dtype.kind not in "bui":
            c.fail(f"{field}.smooth", f"expected {len(t)} booleans, got shape {smooth.shape}")
        smooth = smooth.astype(bool)
    mesh.triangles, mesh.material_ids = t, mid
    uvs = _validate_uvs(c, mesh, field, textured, materials)
    # Drop zero-area / degenerate triangles (they cannot be hit and would give infinite light pdfs).
    if len(t):
        keep = ~degenerate_triangles(v[t[:, 0]], v[t[:, 1]], v[t[:, 2]])
        if v1 is not None:          # a moving triangle must be one at shutter close too
            keep &= ~degenerate_triangles(v1[t[:, 0]], v1[t[:, 1]], v1[t[:, 2]])
        dropped = int((~keep).sum())
        if dropped:
            warnings.append(f"{c.source}: {field} ({mesh.name}): dropped {dropped} degenerate "
                            f"(zero-area) triangle{'s' if dropped > 1 else ''}")
            t, mid = t[keep], mid[keep]
            if smooth is not None:
                smooth = smooth[keep]
            if uvs is not None:
                uvs = uvs[keep]
    mesh.vertices, mesh.triangles, mesh.material_ids = v, t, mid
    mesh.normals, mesh.smooth, mesh.uvs = n, smooth, uvs
    mesh.vertices_close, mesh.normals_close = v1, n1


def _validate_mesh_motion(c, mesh, field, scene):
    """A moving mesh needs the camera's shutter, and does not emit: lights do not move."""
    if mesh.vertices_close is None:
        return
    if scene.camera.shutter is None:
        c.fail(f"{field}.vertices_close", f"mesh {mesh.name!r} moves, which needs camera.shutter [open, close]")
    for m in np.unique(mesh.material_ids):
        mat = scene.materials[int(m)]
        if mat.light_object or any(e > 0.0 for e in mat.emission):
            c.fail(f"{field}.vertices_close", f"mesh {mesh.name!r} moves but its material {mat.name!r} emits: "
                                              f"lights do not move (give it no vertices_close)")


def degenerate_triangles(p0, p1, p2):
    """Which triangles (corner arrays (T, 3)) are degenerate: zero or non-finite
    area, or a height below DEGENERATE_FLATNESS times the longest edge -- a test
    on the triangle's own shape, independent of where it lies (a 2 mm triangle
    2 km from the origin is as good as one at the origin)."""
    e1, e2, e3 = p1 - p0, p2 - p0, p2 - p1
    area2 = np.linalg.norm(np.cross(e1, e2), axis=1)
    longest2 = np.max([np.einsum("ij,ij->i", e, e) for e in (e1, e2, e3)], axis=0)
    ok = np.isfinite(area2) & (area2 > 0.0) & (area2 > DEGENERATE_FLATNESS * longest2)
    return ~ok


def _validate_light(c, light, field):
    if not isinstance(light, Light):
        c.fail(field, "not a light")
    if light.type not in LIGHT_TYPES:
        c.fail(f"{field}.type", f"unknown light type {light.type!r}; valid: {', '.join(LIGHT_TYPES)}")
    light.position = _coordinates(c, light.position, f"{field}.position")
    light.intensity = _radiance(c, light.intensity, f"{field}.intensity")
    light.irradiance = _radiance(c, light.irradiance, f"{field}.irradiance")
    d = np.array(c.vector(light.direction, f"{field}.direction"))
    big = float(np.abs(d).max())
    if big > 0.0:
        d = d / big                      # no overflow or underflow in the norm
    norm = float(np.linalg.norm(d))
    if light.type != "point" and norm < 1e-12:
        c.fail(f"{field}.direction", "must not be the zero vector")
    light.direction = tuple(d / norm) if norm > 0 else (0.0, 0.0, -1.0)
    light.cone_angle = c.number(light.cone_angle, f"{field}.cone_angle", lo=0.0, hi=math.pi)
    light.blend = c.number(light.blend, f"{field}.blend", lo=0.0, hi=1.0)
    light.angle = c.number(light.angle, f"{field}.angle", lo=0.0, hi=math.pi)
    light.radius = c.number(light.radius, f"{field}.radius", lo=0.0, hi=MAX_COORDINATE)
    if light.radius > 0.0 and light.type == "directional":
        c.fail(f"{field}.radius", "only point and spot lights have a radius (a directional light has an angle)")
    if light.radius > 0.0:
        disk = max(light.intensity) / (math.pi * light.radius * light.radius)
        if not disk <= MAX_RADIANCE:
            c.fail(f"{field}.radius", f"{light.radius!r} is too small for intensity {max(light.intensity):g}: the "
                                      f"disk's radiance intensity / (pi radius^2) = {disk:.3g} exceeds {MAX_RADIANCE:g}"
                                      f" (use radius 0 for a point light)")
    if not isinstance(light.camera_visible, bool):
        c.fail(f"{field}.camera_visible", f"expected true/false, got {light.camera_visible!r}")


# --------------------------------------------------------------------------- reading

def load_scene(path) -> Scene:
    """Load and validate a scene file.

    Parameters
    ----------
    path : str or Path
        The ``.json`` description; its ``arrays`` field names the ``.npz``
        (relative to the JSON file).

    Returns
    -------
    Scene

    Raises
    ------
    SceneError
        If the file cannot be read or any field is invalid; the message names
        the file and the field.
    """
    path = Path(path)
    source = str(path)
    c = _Checker(source)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise SceneError(f"{source}: cannot read scene file: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise SceneError(f"{source}: not a UTF-8 text file (byte 0x{exc.object[exc.start]:02x} at offset "
                         f"{exc.start}); scene files are UTF-8 JSON") from None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise SceneError(f"{printable(source)}: not valid JSON: {exc.msg} at line {exc.lineno} column "
                         f"{exc.colno}") from None
    except RecursionError:
        raise SceneError(f"{printable(source)}: JSON nested too deeply (more than "
                         f"{_recursion_depth()} levels)") from None
    if not isinstance(doc, dict):
        c.fail("(top level)", "expected a JSON object")
    _no_unknown(c, doc, "(top level)", TOP_FIELDS)
    fmt = c.get(doc, "format", "")
    if fmt != SCENE_FORMAT:
        c.fail("format", f"expected {SCENE_FORMAT!r}, got {fmt!r}")
    version = c.get(doc, "version", "")
    if version != SCENE_VERSION:
        c.fail("version", f"unsupported version {version!r} (this tracer reads version {SCENE_VERSION})")

    cam = c.get(doc, "camera", "")
    _no_unknown(c, cam, "camera", CAMERA_FIELDS)
    res = c.get(cam, "resolution", "camera")
    if not isinstance(res, list) or len(res) != 2:
        c.fail("camera.resolution", f"expected [width, height], got {res!r}")
    camera = Camera(
        to_world=_json_array(c, c.get(cam, "to_world", "camera"), "camera.to_world"),
        width=res[0], height=res[1],
        film_rect=c.get(cam, "film_rect", "camera"),
        aperture_radius=c.get(cam, "aperture_radius", "camera", 0.0, required=False),
        focus_distance=c.get(cam, "focus_distance", "camera", 1.0, required=False),
        shutter=c.get(cam, "shutter", "camera", None, required=False),
        to_world_close=(None if cam.get("to_world_close") is None
                        else _json_array(c, cam["to_world_close"], "camera.to_world_close")),
    )

    materials = []
    mats = c.get(doc, "materials", "")
    if not isinstance(mats, list):
        c.fail("materials", "expected a list")
    for i, m in enumerate(mats):
        f = f"materials[{i}]"
        comps = c.get(m, "components", f, [], required=False)
        if not isinstance(comps, list):
            c.fail(f"{f}.components", "expected a list")
        components = []
        for j, cd in enumerate(comps):
            cf = f"{f}.components[{j}]"
            _no_unknown(c, cd, cf, COMPONENT_FIELDS)
            ctype = c.get(cd, "type", cf)
            components.append(Component(
                type=ctype, color=c.get(cd, "color", cf, (0.8, 0.8, 0.8), required=False),
                weight=c.get(cd, "weight", cf, 1.0, required=False),
                roughness=c.get(cd, "roughness", cf, default_roughness(ctype), required=False),
                ior=c.get(cd, "ior", cf, 1.5, required=False),
                fresnel=c.get(cd, "fresnel", cf, "none", required=False),
                reflection_color=c.get(cd, "reflection_color", cf, None, required=False),
                color_texture=c.get(cd, "color_texture", cf, None, required=False),
                roughness_texture=c.get(cd, "roughness_texture", cf, None, required=False)))
        _no_unknown(c, m, f, {"name", "components", "emission", "emission_two_sided", "light_object",
                              "camera_visible"})
        materials.append(Material(name=c.get(m, "name", f, f"material{i}", required=False),
                                  components=components,
                                  emission=c.get(m, "emission", f, (0.0, 0.0, 0.0), required=False),
                                  emission_two_sided=c.get(m, "emission_two_sided", f, True, required=False),
                                  light_object=c.get(m, "light_object", f, False, required=False),
                                  camera_visible=c.get(m, "camera_visible", f, True, required=False)))

    lights = []
    light_docs = c.get(doc, "lights", "", [], required=False)
    if light_docs is None:
        light_docs = []
    if not isinstance(light_docs, list):
        c.fail("lights", f"expected a list, got {quoted(light_docs)}")
    for i, ld in enumerate(light_docs):
        f = f"lights[{i}]"
        _no_unknown(c, ld, f, {"type", "name", "position", "direction", "intensity", "irradiance",
                                "cone_angle", "blend", "angle", "radius", "camera_visible"})
        kind = c.get(ld, "type", f)
        if not isinstance(kind, str):
            c.fail(f"{f}.type", f"expected one of {', '.join(LIGHT_TYPES)}, got {quoted(kind)}")
        for key in LIGHT_REQUIRED.get(kind, ()):
            c.get(ld, key, f)                        # a light without its intensity is not "0 by default"
        if "name" in ld and not isinstance(ld["name"], str):
            c.fail(f"{f}.name", f"expected a string, got {quoted(ld['name'])}")
        kw = {k: ld[k] for k in ld if k != "type"}
        lights.append(Light(type=kind, **kw))

    meshes, textures, arrays_source = _load_arrays(c, path, doc)
    scene = Scene(arrays_source=arrays_source, camera=camera, materials=materials, meshes=meshes, lights=lights,
                  textures=textures,
                  background=c.get(doc, "background", "", (0.0, 0.0, 0.0), required=False),
                  render=c.get(doc, "render", "", {}, required=False) or {},
                  meta=c.get(doc, "meta", "", {}, required=False) or {}, source=source)
    return validate_scene(scene)


def _recursion_depth():
    import sys
    return sys.getrecursionlimit()


def _no_unknown(c, obj, field, allowed):
    """Refuse fields ``obj`` does not know (a typo such as ``aperture_raduis`` is not silently
    ignored), naming the nearest valid one."""
    if not isinstance(obj, dict):
        c.fail(field, f"expected an object, got {quoted(obj)}")
    extra = sorted(str(k) for k in set(obj) - allowed)
    if extra:
        near = difflib.get_close_matches(extra[0], sorted(allowed), n=1)
        hint = f"did you mean {near[0]!r}? " if near else ""
        where = extra[0] if field == "(top level)" else f"{field}.{extra[0]}"
        c.fail(where, f"unknown field; {hint}valid: {', '.join(sorted(allowed))}")


def _json_array(c, value, field):
    """A (nested) list of JSON numbers as a float64 array: strings, booleans and nulls are
    refused (numpy would read "1" as 1.0 and true as 1.0)."""
    def numbers(v, depth=0):
        if isinstance(v, list):
            return depth < 8 and all(numbers(x, depth + 1) for x in v)
        return isinstance(v, (int, float)) and not isinstance(v, bool)
    if not numbers(value):
        c.fail(field, f"expected a matrix of numbers, got {quoted(value)}")
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        c.fail(field, f"expected a matrix of numbers, got {quoted(value)}")
    except OverflowError:
        c.fail(field, "holds an integer too large for a float (beyond 1.8e308)")
    return arr


def _check_member_sizes(npz_path):
    """Refuse an archive member whose .npy header claims more data than the member holds (a
    header claiming shape (4e12, 3) would make numpy try to allocate it), before loading."""
    if _not_a_zip(npz_path):
        return                                    # np.load reports it, with the reason
    with zipfile.ZipFile(npz_path) as zf:
        for info in zf.infolist():
            if not info.filename.endswith(".npy"):
                continue
            with zf.open(info) as fh:
                try:
                    version = np.lib.format.read_magic(fh)
                    read = {(1, 0): np.lib.format.read_array_header_1_0,
                            (2, 0): np.lib.format.read_array_header_2_0}.get(version)
                    if read is None:
                        raise ValueError(f"unsupported .npy format version {version}")
                    shape, _fortran, dtype = read(fh)
                except (ValueError, OSError, EOFError, OverflowError) as exc:
                    raise SceneError(f"{printable(npz_path)}: {info.filename}: not a valid .npy header ({exc})") \
                        from None
                header = fh.tell()
            if dtype.hasobject:
                raise SceneError(f"{printable(npz_path)}: {info.filename}: holds Python objects; arrays must be "
                                 "numeric")
            count = 1
            for d in shape:
                count *= int(d)
            need = count * dtype.itemsize
            if need != info.file_size - header:
                raise SceneError(f"{printable(npz_path)}: {info.filename}: its header claims shape {shape} of "
                                 f"{dtype} ({need} bytes), but the member holds {info.file_size - header} bytes")


def _not_a_zip(path):
    try:
        return not zipfile.is_zipfile(path)
    except OSError:
        return True


def _texture_docs(c, doc):
    """The ``textures`` list of a scene file, each entry's fields checked against its type."""
    docs = c.get(doc, "textures", "", [], required=False)
    if docs is None:
        docs = []
    if not isinstance(docs, list):
        c.fail("textures", f"expected a list, got {quoted(docs)}")
    for i, td in enumerate(docs):
        kind = c.get(td, "type", f"textures[{i}]")
        if kind not in TEXTURE_FIELDS:
            c.fail(f"textures[{i}].type", f"unknown texture type {quoted(kind)}; valid: {', '.join(TEXTURE_TYPES)}")
        _no_unknown(c, td, f"textures[{i}]", TEXTURE_FIELDS[kind])
    return docs


def _load_arrays(c, path, doc):
    """The meshes and the textures of a scene file, with their arrays from its .npz."""
    arrays_name = c.get(doc, "arrays", "", None, required=False)
    mesh_docs = c.get(doc, "meshes", "", [], required=False)
    if mesh_docs is None:
        mesh_docs = []
    if not isinstance(mesh_docs, list):
        c.fail("meshes", f"expected a list, got {quoted(mesh_docs)}")
    tex_docs = _texture_docs(c, doc)
    images = [i for i, td in enumerate(tex_docs) if td["type"] == "image"]
    if not mesh_docs and not images:
        return [], [Texture(**td) for td in tex_docs], ""
    if not isinstance(arrays_name, str):
        c.fail("arrays", "missing: the .npz file holding the mesh and texture arrays")
    npz_path = path.parent / arrays_name
    for i, md in enumerate(mesh_docs):
        for key in MESH_ARRAYS:
            name = md.get(key) if isinstance(md, dict) else None
            if name is not None and not isinstance(name, str):
                c.fail(f"meshes[{i}].{key}", f"expected the name of an array in {arrays_name}, got {quoted(name)}")
    for i in images:
        name = c.get(tex_docs[i], "texels", f"textures[{i}]")
        if not isinstance(name, str):
            c.fail(f"textures[{i}].texels", f"expected the name of an array in {arrays_name}, got {quoted(name)}")
    try:
        _check_member_sizes(npz_path)
        with np.load(npz_path, allow_pickle=False) as npz:
            data = {k: npz[k] for k in npz.files}
    except FileNotFoundError:
        raise SceneError(f"{c.source}: arrays: file {str(npz_path)!r} not found") from None
    except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, zlib.error) as exc:
        # numpy reports a file that is not a zip archive as "pickled data".
        why = "not a .npz (zip) archive: truncated or another format" if _not_a_zip(npz_path) \
            else f"corrupt archive ({exc})"
        raise SceneError(f"{npz_path}: cannot read arrays: {why}") from None
    ac = _Checker(str(npz_path))
    meshes = []
    for i, md in enumerate(mesh_docs):
        f = f"meshes[{i}]"
        _no_unknown(c, md, f, MESH_FIELDS)

        def arr(key, required=True):
            name = c.get(md, key, f, None, required=required)
            if name is None:
                return None
            if name not in data:
                ac.fail(name, f"array missing (needed by {f}.{key})")
            return data[name]

        meshes.append(Mesh(name=md.get("name", f"mesh{i}"), vertices=arr("vertices"), triangles=arr("triangles"),
                           material_ids=arr("material_ids"), normals=arr("normals", False),
                           smooth=arr("smooth", False), vertices_close=arr("vertices_close", False),
                           normals_close=arr("normals_close", False),
                           uvs=arr("uvs", False)))
    textures = []
    for i, td in enumerate(tex_docs):
        kw = dict(td)
        if td["type"] == "image":
            if td["texels"] not in data:
                ac.fail(td["texels"], f"array missing (needed by textures[{i}].texels)")
            kw["texels"] = data[td["texels"]]
        textures.append(Texture(**kw))
    return meshes, textures, str(npz_path)


# --------------------------------------------------------------------------- writing

def save_scene(scene: Scene, path) -> Path:
    """Write ``scene`` as ``path`` (JSON) plus ``path`` with suffix ``.npz``.

    The scene is validated first, so a file written here always loads.
    Returns the JSON path.
    """
    validate_scene(scene)
    path = Path(path)
    if path.suffix != ".json":
        path = path.with_suffix(".json")
    npz_path = path.with_suffix(".npz")
    cam = scene.camera
    doc = {
        "format": SCENE_FORMAT, "version": SCENE_VERSION, "arrays": npz_path.name,
        "camera": {"to_world": np.asarray(cam.to_world).tolist(), "resolution": [cam.width, cam.height],
                   "film_rect": list(cam.film_rect), "aperture_radius": cam.aperture_radius,
                   "focus_distance": cam.focus_distance,
                   "shutter": list(cam.shutter) if cam.shutter is not None else None},
        "materials": [{"name": m.name, "emission": list(m.emission), "emission_two_sided": m.emission_two_sided,
                       "light_object": m.light_object, "camera_visible": m.camera_visible,
                       "components": [_component_doc(k) for k in m.components]} for m in scene.materials],
        "lights": [_light_doc(light) for light in scene.lights],
        "background": list(scene.background), "render": scene.render, "meta": scene.meta, "meshes": [],
    }
    if cam.to_world_close is not None:
        doc["camera"]["to_world_close"] = np.asarray(cam.to_world_close).tolist()
    arrays = {}
    if scene.textures:
        doc["textures"] = []
    for i, tex in enumerate(scene.textures):
        if tex.type == "checker":
            doc["textures"].append({"type": "checker", "name": tex.name, "color1": list(tex.color1),
                                    "color2": list(tex.color2), "scale": tex.scale})
        else:
            arrays[f"texture{i}_texels"] = tex.texels
            doc["textures"].append({"type": "image", "name": tex.name, "texels": f"texture{i}_texels",
                                    "interpolation": tex.interpolation, "extension": tex.extension})
    for i, mesh in enumerate(scene.meshes):
        md = {"name": mesh.name}
        for key in MESH_ARRAYS:
            value = getattr(mesh, key)
            if value is not None:
                arrays[f"mesh{i}_{key}"] = np.asarray(value)
                md[key] = f"mesh{i}_{key}"
        doc["meshes"].append(md)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = npz_path.with_name(npz_path.name + ".tmp.npz")
    np.savez_compressed(tmp, **arrays)
    os.replace(tmp, npz_path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(doc, indent=1), encoding="utf-8")
    os.replace(tmp, path)
    return path


def _component_doc(k):
    doc = {"type": k.type, "color": list(k.color), "weight": k.weight, "roughness": k.roughness, "ior": k.ior,
           "fresnel": k.fresnel}
    if k.reflection_color is not None:
        doc["reflection_color"] = list(k.reflection_color)
    for key in ("color_texture", "roughness_texture"):
        if getattr(k, key) is not None:
            doc[key] = getattr(k, key)
    return doc


def _light_doc(light):
    d = {"type": light.type, "name": light.name}
    if light.type in ("point", "spot"):
        d["position"], d["intensity"] = list(light.position), list(light.intensity)
        if light.radius > 0.0:
            d["radius"], d["camera_visible"] = light.radius, light.camera_visible
    if light.type in ("spot", "directional"):
        d["direction"] = list(light.direction)
    if light.type == "spot":
        d["cone_angle"], d["blend"] = light.cone_angle, light.blend
    if light.type == "directional":
        d["irradiance"], d["angle"] = list(light.irradiance), light.angle
    return d
