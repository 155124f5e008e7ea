"""Blender lights -> tracer lights, with Cycles' unit conventions.

Checked against Cycles renders of a white diffuse plane (tests/blender):

* point, spot: ``energy`` is radiant power P [W]; intensity I = P / (4 pi) [W/sr].
  With a radius and *Soft Falloff* on (Blender's default), Cycles renders the
  light as a disk of that radius facing the shaded point (``point_light_sample``
  for non-sphere lights): the tracer's point/spot light with ``radius``.  With
  Soft Falloff off, a point light is a true sphere light: an emissive icosphere
  (one-sided, outward) with radiance P / (pi * A_mesh), the radiance that gives
  the same intensity as a point light of the same power.
* sun: ``energy`` is the irradiance E [W/m^2] on a surface facing it; ``angle``
  is the angular diameter.
* area: one-sided Lambertian emitter of power P: radiance L = P / (pi * A), A the
  world-space area (object scale included); with "Normalize" off, L = P / pi.
  It becomes emissive triangles facing the light's -Z axis.

Area and sphere lights become *light objects* (``Material.light_object``) and
soft-falloff lights keep their radius (``Light.radius``): like
Cycles' lights they emit but block nothing -- rays pass through them and shadow
rays ignore them -- and camera rays see them only with Object > Visibility >
Camera on (off by default for lights).

Colour = ``color`` (times the blackbody colour with "Use Temperature") and
power times ``2 ** exposure`` where Blender has an exposure control.
"""
from __future__ import annotations

import math

import numpy as np

from .report import ExportReport

DISK_SEGMENTS = 32
SPHERE_SUBDIVISIONS = 2


def _is_default_light_tree(tree) -> bool:
    """True for the tree Blender 5.1+ gives every light (and adds to old files when loading
    them): one white Emission of strength 1 into the Light Output, which changes nothing."""
    nodes = list(tree.nodes)
    kinds = sorted(n.bl_idname for n in nodes)
    if kinds != ["ShaderNodeEmission", "ShaderNodeOutputLight"]:
        return False
    emission = next(n for n in nodes if n.bl_idname == "ShaderNodeEmission")
    surface = next(n for n in nodes if n.bl_idname == "ShaderNodeOutputLight").inputs[0]
    if not (surface.is_linked and surface.links[0].from_node == emission):
        return False
    color, strength = emission.inputs["Color"], emission.inputs["Strength"]
    return (not color.is_linked and not strength.is_linked
            and all(abs(c - 1.0) < 1e-9 for c in color.default_value[:3])
            and abs(strength.default_value - 1.0) < 1e-9)


def light_tree_in_use(light) -> bool:
    """Whether the light has a node tree that would change its emission in Cycles."""
    import bpy
    tree = getattr(light, "node_tree", None)
    if tree is None or _is_default_light_tree(tree):
        return False
    if bpy.app.version >= (5, 1, 0):        # node trees are always on (use_nodes deprecated)
        return True
    return bool(getattr(light, "use_nodes", False))


def light_color(light) -> np.ndarray:
    """RGB power multiplier: colour x blackbody colour x energy x 2**exposure."""
    color = np.array(tuple(light.color), dtype=np.float64)
    if getattr(light, "use_temperature", False) and hasattr(light, "temperature_color"):
        color = color * np.array(tuple(light.temperature_color), dtype=np.float64)
    scale = float(light.energy) * 2.0 ** float(getattr(light, "exposure", 0.0))
    return np.clip(color * scale, 0.0, None)


def _world(matrix, local):
    m = np.asarray(matrix, dtype=np.float64)
    return local @ m[:3, :3].T + m[:3, 3]


def area_light_polygon(light) -> np.ndarray:
    """Local-space outline (N, 3) of an area light, counter-clockwise seen from below (-Z)."""
    sx = light.size
    sy = light.size if light.shape in ("SQUARE", "DISK") else light.size_y
    if light.shape in ("SQUARE", "RECTANGLE"):
        pts = [(-0.5, -0.5), (-0.5, 0.5), (0.5, 0.5), (0.5, -0.5)]
    else:
        a = -2.0 * math.pi * np.arange(DISK_SEGMENTS) / DISK_SEGMENTS
        pts = list(zip(0.5 * np.cos(a), 0.5 * np.sin(a)))
    return np.array([(x * sx, y * sy, 0.0) for x, y in pts], dtype=np.float64)


def fan(n: int) -> np.ndarray:
    """Triangles (n-2, 3) fanning a convex polygon of n vertices."""
    i = np.arange(1, n - 1)
    return np.stack([np.zeros_like(i), i, i + 1], axis=1)


def icosphere(subdivisions: int = SPHERE_SUBDIVISIONS):
    """Unit icosphere: vertices (V, 3) on the sphere and outward-wound triangles (T, 3)."""
    t = (1.0 + 5.0 ** 0.5) / 2.0
    v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t), (0, -1, -t), (0, 1, -t),
         (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4), (11, 10, 2),
         (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5), (2, 4, 11),
         (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    verts = [np.array(p, dtype=np.float64) / np.linalg.norm(p) for p in v]
    for _ in range(subdivisions):
        cache, out = {}, []

        def mid(a, b):
            key = (min(a, b), max(a, b))
            if key not in cache:
                p = verts[a] + verts[b]
                verts.append(p / np.linalg.norm(p))
                cache[key] = len(verts) - 1
            return cache[key]
        for a, b, c in f:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            out += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        f = out
    return np.array(verts), np.array(f, dtype=np.int64)


def triangles_area(v: np.ndarray, t: np.ndarray) -> float:
    return float(0.5 * np.linalg.norm(np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]]), axis=1).sum())


def _ray_visibility(ob, owner, report) -> bool:
    """Camera visibility of a light object; the other ray types always see it."""
    hidden = [kind for kind in ("diffuse", "glossy", "transmission") if not getattr(ob, f"visible_{kind}", True)]
    if hidden:
        report.add(owner, f"Visibility > {', '.join(k.capitalize() for k in hidden)} off ignored: "
                          "bounce rays see the light")
    return bool(getattr(ob, "visible_camera", False))


def export_light(ob, matrix, report: ExportReport):
    """Convert one light instance.

    Returns
    -------
    (lights, emitters)
        ``lights``: list of tracer :class:`Light`; ``emitters``: list of
        (name, vertices, triangles, radiance, camera_visible) for lights that
        are geometry (light objects).
    """
    from ...tracer.scene.model import Light

    light = ob.data
    owner = f"light '{ob.name}'"
    m = np.asarray(matrix, dtype=np.float64)
    pos = tuple(float(x) for x in m[:3, 3])
    axis = -m[:3, 2]
    norm = np.linalg.norm(axis)
    direction = tuple(float(x) for x in (axis / norm if norm > 0 else np.array([0, 0, -1.0])))
    power = light_color(light)
    if not getattr(light, "use_shadow", True):
        report.add(owner, "'Cast Shadow' off ignored: the light casts shadows")
    if light_tree_in_use(light):
        report.add(owner, "light node tree ignored")
    if not power.any():
        return [], []
    intensity = tuple(float(x) for x in power / (4.0 * math.pi))
    radius = float(getattr(light, "shadow_soft_size", 0.0)) * (float(np.cbrt(abs(np.linalg.det(m[:3, :3])))) or 1.0)
    soft = bool(getattr(light, "use_soft_falloff", True))
    # Lights with an extent (area, point/spot with a radius) can be hit, and seen by the camera.
    has_extent = light.type == "AREA" or (light.type in ("POINT", "SPOT") and radius > 0.0)
    camera_visible = _ray_visibility(ob, owner, report) if has_extent else False
    if light.type == "POINT":
        if radius > 0.0 and not soft:
            v, t = icosphere()
            vw = v * radius + m[:3, 3]
            area = triangles_area(vw, t)
            return [], [(ob.name, vw, t, power / (math.pi * area), camera_visible)]
        return [Light(type="point", name=ob.name, position=pos, intensity=intensity, radius=radius,
                      camera_visible=camera_visible)], []
    if light.type == "SPOT":
        if radius > 0.0 and not soft:
            report.add(owner, "Soft Falloff off ignored: the spot's radius is a disk facing the shaded point "
                              "(as with Soft Falloff on)")
        return [Light(type="spot", name=ob.name, position=pos, direction=direction, intensity=intensity,
                      cone_angle=float(light.spot_size) * 0.5, blend=float(np.clip(light.spot_blend, 0, 1)),
                      radius=radius,
                      camera_visible=camera_visible)], []
    if light.type == "SUN":
        return [Light(type="directional", name=ob.name, direction=direction,
                      irradiance=tuple(float(x) for x in power), angle=float(light.angle))], []
    if light.type == "AREA":
        if getattr(light, "spread", math.pi) < math.pi - 1e-6:
            report.add(owner, f"spread {math.degrees(light.spread):.0f} deg ignored: full 180 deg spread")
        local = area_light_polygon(light)
        vw = _world(m, local)
        t = fan(len(local))
        area = triangles_area(vw, t)
        if area <= 0.0:
            report.add(owner, "zero area: skipped")
            return [], []
        if getattr(light, "normalize", True):
            radiance = power / (math.pi * area)
        else:
            radiance = power / math.pi
        if np.linalg.det(m[:3, :3]) < 0:
            t = t[:, [0, 2, 1]]
        return [], [(ob.name, vw, t, radiance, camera_visible)]
    report.add(owner, f"light type {light.type} is not supported: skipped")
    return [], []
