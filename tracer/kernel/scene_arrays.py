"""Flatten a validated :class:`~tracer.scene.model.Scene` into the arrays the Numba
kernels read: triangles in BVH order, the BVH, material and lobe tables, the
light table with its selection probabilities, and the camera."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .bsdf import (C_ALPHA, C_B, C_IOR, C_KIND, C_R, C_RB, C_REFL_FOLLOWS, C_RR, C_SCHLICK, C_TEX_COLOR,
                   C_TEX_ROUGH, C_TYPE, C_WEIGHT, DIELECTRIC, DIFFUSE, GGX, KIND_CONDUCTOR, KIND_DIELECTRIC,
                   KIND_DIFFUSE, MIRROR, N_COMP_COLS, ROUGH_DIELECTRIC)
from .textures import (EXTENSIONS, INTERPOLATIONS, N_TEX_COLS, T_COLOR1, T_COLOR2, T_EXT, T_HEIGHT, T_INTERP,
                       T_OFFSET, T_SCALE, T_TYPE, T_WIDTH, TEX_CHECKER, TEX_IMAGE)
from ..geometry.bvh import WIDE_INFO, build_bvh, offset_tree
from .emitter_edges import emitter_edge_pixels, outline_edges
from ..geometry.slab4 import ROW
from .kernel_args import MotionArgs
from .layout import DimensionLayout
from .motion_arrays import camera_motion_array
from ..scene.model import renders_smooth
from ..scene.scene_io import MAX_RADIANCE
from .warps import cone_one_minus_cos
from .lights import (L_AREA, L_CAMERA_VISIBLE, L_COS_MAX, L_DIR, L_EDGE_Y, L_LEN, L_LOCAL_SEL, L_PMF, L_POS, L_RADIUS,
                     L_RECT_Z, L_RGB, L_SA_MIN, L_SEL_LUM, L_SMOOTH, L_SOLID_ANGLE, L_SUN_OMC, L_TRI, L_TRI2,
                     L_TWO_SIDED, L_TYPE, LIGHT_POINT, LIGHT_RECT, LIGHT_SPOT, LIGHT_SUN, LIGHT_TRIANGLE,
                     N_LIGHT_COLS)

# Columns of the material table (M, 9); M_TEXTURED: 1 where a lobe reads a texture
# (the kernel then looks its colour / roughness up at the hit, tracer.kernel.textures).
M_EMIT, M_TWO_SIDED, M_FIRST, M_COUNT, M_LIGHT_OBJECT, M_CAMERA_VISIBLE, M_TEXTURED = 0, 3, 4, 5, 6, 7, 8
N_MAT_COLS = 9

# Columns of the triangle integer table tri_i (T, 3).
TI_MATERIAL, TI_SMOOTH, TI_LIGHT = 0, 1, 2      # material index, 1: interpolate tri_n, light index (-1)

# Slots of the camera array (N_CAM,): the camera-to-world matrix's top three rows
# (CAM_Mrc = row r, column c; column 3 is the translation), the film rectangle on
# the plane z = -1 of camera space, the thin lens and the shutter interval.
CAM_M00, CAM_M01, CAM_M02, CAM_M03 = 0, 1, 2, 3
CAM_M10, CAM_M11, CAM_M12, CAM_M13 = 4, 5, 6, 7
CAM_M20, CAM_M21, CAM_M22, CAM_M23 = 8, 9, 10, 11
CAM_FILM_X0, CAM_FILM_X1, CAM_FILM_Y0, CAM_FILM_Y1 = 12, 13, 14, 15
CAM_APERTURE = 16          # thin-lens radius (0: pinhole)
CAM_FOCUS = 17             # focus distance along -Z
CAM_SHUTTER_OPEN, CAM_SHUTTER_CLOSE = 18, 19
N_CAM = 20

# Relative offset of spawned ray origins (times the triangle's largest |coordinate|):
# about 900 times the float64 error bound of a hit point interpolated from the
# vertices (gamma(7) |p| ~ 8e-16 |p|, pbrt-v4 §6.8.6), and scale-invariant because it
# follows the coordinates.  Small, so that fine structure far from the origin is not
# stepped over: plates 1e-7 apart at 1e5 are 1e-8 > offset (1e-9 |p|, the former value,
# skipped any gap below 1e-4 there).
RAY_OFFSET = 1e-13

# Light sampling strategies (tracer.kernel.lights), written into the light table so the
# kernel stays one: ``solid_angle`` -- triangle lights sampled by solid angle
# (spherical triangles) where lights.use_solid_angle allows, else by area;
# ``local_selection`` -- with 2 to LOCAL_SELECTION_MAX_LIGHTS lights of two emitters or more (_emitters), NEE chooses
# a light in proportion to lights.light_importance at the shading point, else in
# proportion to power; ``rectangles`` -- two emissive triangles of one material that
# form a rectangle (a quad light, a Blender area light) are one rectangle light
# (spherical rectangles, tracer.geometry.spherical_rectangle; _rectangle_pairs), so NEE needs no
# choice between the halves and samples the whole with two numbers.  All are unbiased
# either way; the switches exist to measure each change alone
# (scripts/light_sampling_bench.py).
LIGHT_SAMPLING = {"solid_angle": True, "local_selection": True, "rectangles": True}
# Relative tolerance of the rectangle test (_rectangle_pairs): float32 vertex
# positions (Blender's) of an exact rectangle meet it with room to spare.
RECTANGLE_TOLERANCE = 1e-6
# The per-point estimate costs two passes over the lights at every NEE vertex.
LOCAL_SELECTION_MAX_LIGHTS = 16
# Triangle and rectangle lights are sampled by solid angle only where the squared
# distances from the shading point to the light's points differ by at least this
# factor (lights._solid_angle_candidate); 0: wherever the exact solid angle is in
# the range of lights.use_solid_angle.
SOLID_ANGLE_SPREAD_MIN = 16.0

def _emitters(rows, tri_mat):
    """Number of distinct emitters among the light rows: the triangles of one
    emissive material count once (the two halves of a quad light, a mesh
    light), every point, spot and sun light on its own.  Choosing between the
    triangles of one emitter by a per-point estimate did not pay for its cost
    (Cornell box: -1 % RMSE at equal spp for +30 % time), between separate
    emitters it does (outdoor: 15x lower RMSE), so the per-point selection is
    used only when a scene has two emitters or more."""
    seen = set()
    for row in rows:
        if row[L_TYPE] == LIGHT_TRIANGLE or row[L_TYPE] == LIGHT_RECT:
            seen.add(("material", int(tri_mat[int(row[L_TRI])])))
        else:
            seen.add(("light", id(row)))
    return len(seen)


def _rectangle_pairs(tri_v, tri_ng, tri_mat, emissive):
    """The emissive triangles that pair into rectangles: {t: (other, corner, ex,
    ey)} for the first triangle of each pair (the rectangle corner + a ex + b ey,
    a, b in [0, 1], covers exactly the two triangles) and {other: None} for the
    second.  Two triangles pair when they share an edge (the same two vertex
    positions), have the same material and the same normal, and the other two
    vertices c, d make a parallelogram (c + d = the shared a + b) with a right
    angle at c, within RECTANGLE_TOLERANCE; each triangle pairs at most once."""
    tol = RECTANGLE_TOLERANCE
    by_edge = {}
    for t in emissive:
        corners = [tuple(tri_v[t, 3 * i:3 * i + 3]) for i in range(3)]
        for i in range(3):
            edge = tuple(sorted((corners[i], corners[(i + 1) % 3])))
            by_edge.setdefault(edge, []).append((t, corners[(i + 2) % 3]))
    pairs = {}
    for (a, b), sharing in by_edge.items():
        if len(sharing) != 2:
            continue
        (t, c), (u, d) = sharing
        if t in pairs or u in pairs or tri_mat[t] != tri_mat[u] or float(tri_ng[t] @ tri_ng[u]) < 1.0 - tol:
            continue
        a, b, c, d = (np.array(v) for v in (a, b, c, d))
        ex, ey = a - c, b - c
        lx, ly = float(np.linalg.norm(ex)), float(np.linalg.norm(ey))
        size = float(np.linalg.norm(a - b))
        if not (lx > 0.0 and ly > 0.0) or np.linalg.norm(a + b - c - d) > tol * size \
                or abs(float(ex @ ey)) > tol * lx * ly:
            continue
        ey = ey - (ex @ ey) / (lx * lx) * ex          # exactly orthogonal (the sampling's frame)
        pairs[t] = (u, c, ex, ey)
        pairs[u] = None
    return pairs


_LOBE_CODE = {"diffuse": DIFFUSE, "conductor": GGX, "dielectric": DIELECTRIC}
_LOBE_KIND = {"diffuse": KIND_DIFFUSE, "conductor": KIND_CONDUCTOR, "dielectric": KIND_DIELECTRIC}


@dataclass
class SceneArrays:
    tri_v: np.ndarray        # (T, 9) vertices, BVH order
    tri_n: np.ndarray        # (T, 9) shading normals per corner (unused where not smooth)
    tri_ng: np.ndarray       # (T, 3) unit geometric normals
    tri_i: np.ndarray        # (T, 3) int64: TI_MATERIAL, TI_SMOOTH, TI_LIGHT (-1: not a light)
    tri_eps: np.ndarray      # (T,) origin offset
    tri_area: np.ndarray     # (T,)
    node_bounds: np.ndarray  # both trees: solid geometry, then light objects
    node_info: np.ndarray
    bvh_stack_size: int      # int64 entries of a traversal stack (the larger of the two trees')
    root: int                # root node of the solid geometry's tree (-1: none)
    light_root: int          # root node of the light objects' tree (-1: none)
    mat: np.ndarray          # (M, N_MAT_COLS) M_* columns
    comp: np.ndarray         # (C, N_COMP_COLS) C_* columns
    tri_uv: np.ndarray       # (T, 6) texture coordinates per corner (u0 v0 u1 v1 u2 v2); (1, 6) without textures
    tex: np.ndarray          # (K, N_TEX_COLS) T_* columns (tracer.kernel.textures); (1, N_TEX_COLS) without
    texels: np.ndarray       # (N, 3) float32 texels of all image textures, rows from T_OFFSET
    max_lobes: int           # most lobes of a textured material (the per-thread lobe table's rows; 0: none)
    lights: np.ndarray       # (L, N_LIGHT_COLS)
    light_cdf: np.ndarray    # (L + 1,)
    hittable: np.ndarray     # (S,) int64: lights rays can hit (suns with an angle, point/spot with a radius)
    background: np.ndarray   # (3,)
    cam: np.ndarray          # (N_CAM,) CAM_* slots
    emitter_px: np.ndarray   # (H, W) uint8: 1 where a camera-visible emitter's outline may be seen (emitter_edges)
    width: int
    height: int
    has_mixtures: bool
    has_rough_dielectric: bool  # a rough dielectric lobe (it takes the component number for its reflect/refract choice)
    has_lens: bool
    has_shutter: bool
    has_area_lights: bool
    scene_radius: float
    motion: object = None    # None: nothing moves; a MotionArgs (tracer.kernel.kernel_args) for motion blur

    @property
    def n_delta_lights(self) -> int:
        """Lights no ray can hit: point/spot lights without a radius and delta suns."""
        if not len(self.lights):
            return 0
        emitters = (self.lights[:, L_TYPE] == LIGHT_TRIANGLE) | (self.lights[:, L_TYPE] == LIGHT_RECT)
        return int(np.sum(~emitters)) - len(self.hittable)

    def layout(self, integrator: str, rr_start: int) -> DimensionLayout:
        nee = integrator == "nee"
        n_lights = len(self.lights)
        return DimensionLayout(lens=self.has_lens, time=self.has_shutter,
                               light_choice=nee and n_lights > 1,
                               light_uv=nee and self.has_area_lights,
                               component=self.has_mixtures or self.has_rough_dielectric,
                               rr_start=rr_start)


def _build_trees(tri_v, is_light):
    """Two BVHs in one node table: the solid triangles (first in the returned
    order) and the light objects' triangles (last), which only camera and bounce
    rays test, for their emission, and which nothing else sees.  ``tri_v`` (T, 9),
    or (T, 18) with the corners at shutter close: each triangle is bounded over
    the shutter (:func:`tracer.geometry.bvh.build_bvh`).

    Returns (order, node_bounds, node_info, stack size, root, light_root)."""
    order, bounds, info, stack_size, roots = [], [], [], 1, []
    n_nodes = n_tris = 0
    for subset in (np.nonzero(~is_light)[0], np.nonzero(is_light)[0]):
        if len(subset) == 0:
            roots.append(-1)
            continue
        o, nb, ni, d = build_bvh(np.ascontiguousarray(tri_v[subset]))
        ni = offset_tree(ni, n_nodes, n_tris)
        roots.append(n_nodes)
        order.append(subset[o])
        bounds.append(nb)
        info.append(ni)
        stack_size = max(stack_size, int(d))
        n_nodes += len(nb)
        n_tris += len(subset)
    if not order:
        return np.zeros(0, np.int64), np.zeros((0, ROW)), np.zeros((0, WIDE_INFO), np.int64), 1, -1, -1
    return (np.concatenate(order), np.concatenate(bounds), np.concatenate(info), stack_size, roots[0], roots[1])


def sun_cone(angle, irradiance):
    """The cone of a sun of angular diameter ``angle`` and ``irradiance`` E (RGB):
    (1 - cos of the half angle h, radiance of its disk).

    A disk of uniform radiance L subtending the half angle h gives the irradiance
    E = L pi sin^2 h on a surface facing it, so L = E / (pi sin^2 h), with
    sin^2 h = omc (2 - omc) and omc = 1 - cos h = 2 sin^2(h / 2) free of
    cancellation.  Where the disk cannot be represented -- omc underflows to 0,
    or L would exceed MAX_RADIANCE (h of order sqrt(E / MAX_RADIANCE)) -- the sun
    is a delta light of the same irradiance E (omc = 0, the returned "radiance"
    is E): the irradiance is continuous in the angle down to 0 (a surface that
    sees the whole disk receives E cos(theta) from the disk -- the integral of w
    over the cap is pi sin^2 h times its axis -- as from the delta light)."""
    e = np.asarray(irradiance, dtype=np.float64)
    omc = cone_one_minus_cos(0.5 * angle)
    if omc > 0.0:
        radiance = e / (math.pi * omc * (2.0 - omc))
        if np.all(np.isfinite(radiance)) and radiance.max() <= MAX_RADIANCE:
            return omc, radiance
    return 0.0, e


def _emitter_pixels(camera, to_world, tri_v, tri_ng, tri_mat, emissive, mat, lights, hittable, radius):
    """The pixels where the outline of a camera-visible emitter may be seen
    (tracer.kernel.emitter_edges): the outline edges of the camera-visible emissive
    triangles, the bounding boxes of the camera-visible hittable lights (a
    sun's disk as a sphere far along its direction)."""
    m = np.asarray(to_world, dtype=np.float64)
    eye = m[:3, 3]
    visible = [t for t in emissive if mat[tri_mat[t], M_CAMERA_VISIBLE] != 0.0]
    edges = outline_edges(tri_v, tri_ng, tri_mat, visible, None if camera.aperture_radius > 0.0 else eye)
    boxes = []
    far = 1e6 * (radius + float(np.linalg.norm(eye)) + 1.0)
    for l in hittable:
        row = lights[l]
        if row[L_CAMERA_VISIBLE] == 0.0:
            continue
        if row[L_TYPE] == LIGHT_SUN:
            omc = row[L_SUN_OMC]
            centre, r = eye + far * row[L_DIR:L_DIR + 3], far * math.sqrt(omc * (2.0 - omc))
        else:
            centre, r = row[L_POS:L_POS + 3], row[L_RADIUS]
        boxes.append(np.concatenate([centre - r, centre + r]))
    return emitter_edge_pixels(edges, np.array(boxes).reshape(-1, 6), m, camera.film_rect, camera.width,
                               camera.height, camera.aperture_radius, camera.focus_distance)


def flatten_scene(scene) -> SceneArrays:
    """Build the kernel arrays for a validated scene."""
    # ---- triangles
    vs, ns, mids, smooth_flags, uvs = [], [], [], [], []
    vs1, ns1, moving = [], [], []          # motion blur: corners and normals at shutter close
    textured = [any(k.weight > 0 and (k.color_texture is not None or k.roughness_texture is not None)
                    for k in m.components) for m in scene.materials]
    for mesh in scene.meshes:
        if len(mesh.triangles) == 0:
            continue
        v = np.asarray(mesh.vertices, dtype=np.float64)
        t = np.asarray(mesh.triangles, dtype=np.int64)
        vs.append(v[t].reshape(-1, 9))
        v1 = v if mesh.vertices_close is None else np.asarray(mesh.vertices_close, dtype=np.float64)
        vs1.append(v1[t].reshape(-1, 9))
        moving.append(np.full(len(t), mesh.vertices_close is not None))
        uvs.append(np.zeros((len(t), 6)) if mesh.uvs is None else np.asarray(mesh.uvs, np.float64).reshape(-1, 6))
        if mesh.normals is not None:
            ns.append(np.asarray(mesh.normals, dtype=np.float64)[t].reshape(-1, 9))
            n1 = mesh.normals if mesh.normals_close is None else mesh.normals_close
            ns1.append(np.asarray(n1, dtype=np.float64)[t].reshape(-1, 9))
            sm = np.ones(len(t), dtype=bool) if mesh.smooth is None else np.asarray(mesh.smooth, dtype=bool)
        else:
            ns.append(np.zeros((len(t), 9)))
            ns1.append(ns[-1])
            sm = np.zeros(len(t), dtype=bool)
        smooth_flags.append(sm)
        mids.append(np.asarray(mesh.material_ids, dtype=np.int64))
    if vs:
        tri_v = np.ascontiguousarray(np.concatenate(vs))
        tri_n = np.concatenate(ns)
        tri_mat = np.concatenate(mids)
        tri_smooth = np.concatenate(smooth_flags)
    else:
        tri_v = np.zeros((0, 9))
        tri_n = np.zeros((0, 9))
        tri_mat = np.zeros(0, dtype=np.int64)
        tri_smooth = np.zeros(0, dtype=bool)
    meshes_move = any(m.vertices_close is not None for m in scene.meshes)
    tri_v1 = np.concatenate(vs1) if meshes_move else None
    light_object = np.array([m.light_object for m in scene.materials], dtype=bool)
    is_light = light_object[tri_mat] if len(tri_mat) else np.zeros(0, dtype=bool)
    order, node_bounds, node_info, stack_size, root, light_root = _build_trees(
        tri_v if tri_v1 is None else np.hstack([tri_v, tri_v1]), is_light)
    if tri_v1 is not None:
        tri_v1 = np.ascontiguousarray(tri_v1[order])
        tri_n1 = np.ascontiguousarray(np.concatenate(ns1)[order])
        tri_moves = np.concatenate(moving)[order].astype(np.uint8)
    tri_v = np.ascontiguousarray(tri_v[order])
    tri_n = np.ascontiguousarray(tri_n[order])
    tri_mat = tri_mat[order]
    tri_smooth = tri_smooth[order]
    tri_uv = np.ascontiguousarray(np.concatenate(uvs)[order]) if any(textured) and uvs else np.zeros((1, 6))
    p0, p1, p2 = tri_v[:, 0:3], tri_v[:, 3:6], tri_v[:, 6:9]
    cross = np.cross(p1 - p0, p2 - p0)
    area2 = np.linalg.norm(cross, axis=1)
    tri_ng = cross / np.where(area2 > 0, area2, 1.0)[:, None]
    tri_area = 0.5 * area2
    tri_eps = RAY_OFFSET * np.abs(tri_v).max(axis=1) if len(tri_v) else np.zeros(0)
    if tri_v1 is not None and len(tri_v):
        tri_eps = np.maximum(tri_eps, RAY_OFFSET * np.abs(tri_v1).max(axis=1))   # the larger over the shutter

    # ---- materials and lobes
    mat = np.zeros((len(scene.materials), N_MAT_COLS))
    comps = []
    has_mixtures = False
    has_rough_dielectric = False
    for i, m in enumerate(scene.materials):
        mat[i, M_EMIT:M_EMIT + 3] = m.emission
        mat[i, M_TWO_SIDED] = 1.0 if m.emission_two_sided else 0.0
        mat[i, M_LIGHT_OBJECT] = 1.0 if m.light_object else 0.0
        mat[i, M_CAMERA_VISIBLE] = 1.0 if m.camera_visible else 0.0
        mat[i, M_TEXTURED] = 1.0 if textured[i] else 0.0
        mat[i, M_FIRST] = len(comps)
        active = [c for c in m.components if c.weight > 0]
        mat[i, M_COUNT] = len(active)
        has_mixtures |= len(active) > 1
        for c in active:
            row = np.zeros(N_COMP_COLS)
            code = _LOBE_CODE[c.type]
            alpha = c.roughness ** 2
            if code == GGX and renders_smooth(c):
                code = MIRROR
            if code == DIELECTRIC and not renders_smooth(c):
                code = ROUGH_DIELECTRIC
                has_rough_dielectric = True
            row[C_TYPE] = code
            row[C_R:C_B + 1] = c.color
            row[C_RR:C_RB + 1] = c.color if c.reflection_color is None else c.reflection_color
            row[C_WEIGHT] = c.weight
            row[C_ALPHA] = alpha
            row[C_IOR] = c.ior
            row[C_SCHLICK] = 1.0 if c.fresnel == "schlick" else 0.0
            row[C_TEX_COLOR] = -1 if c.color_texture is None else c.color_texture
            row[C_TEX_ROUGH] = -1 if c.roughness_texture is None else c.roughness_texture
            row[C_KIND] = _LOBE_KIND[c.type]
            row[C_REFL_FOLLOWS] = 1.0 if c.reflection_color is None else 0.0
            # A textured roughness may be rough anywhere: a dielectric's lobe then draws the
            # component number for its reflect/refract choice.
            if c.type == "dielectric" and c.roughness_texture is not None and c.ior != 1.0:
                has_rough_dielectric = True
            comps.append(row)
    comp = np.array(comps) if comps else np.zeros((1, N_COMP_COLS))
    max_lobes = max([int(mat[i, M_COUNT]) for i in range(len(mat)) if textured[i]], default=0)
    tex, texels = texture_table(scene.textures)

    # ---- scene extent (for the sun's selection weight)
    if len(tri_v):
        pts = tri_v.reshape(-1, 3)
        lo, hi = pts.min(0), pts.max(0)
        radius = 0.5 * float(np.linalg.norm(hi - lo)) or 1.0
    else:
        radius = 1.0

    # ---- lights
    rows, power = [], []
    tri_light = np.full(len(tri_v), -1, dtype=np.int64)
    emit = mat[tri_mat, M_EMIT:M_EMIT + 3] if len(tri_v) else np.zeros((0, 3))
    lum = emit @ np.array([0.2126, 0.7152, 0.0722])
    emissive = np.nonzero(lum > 0)[0]
    pairs = _rectangle_pairs(tri_v, tri_ng, tri_mat, emissive) if LIGHT_SAMPLING["rectangles"] else {}
    for t in emissive:
        if t in pairs and pairs[t] is None:
            continue                          # the second triangle of a rectangle
        row = np.zeros(N_LIGHT_COLS)
        row[L_TYPE] = LIGHT_TRIANGLE
        row[L_TRI] = t
        row[L_RGB:L_RGB + 3] = emit[t]
        row[L_AREA] = tri_area[t]
        row[L_SOLID_ANGLE] = 1.0 if LIGHT_SAMPLING["solid_angle"] else 0.0
        row[L_SA_MIN] = SOLID_ANGLE_SPREAD_MIN
        row[L_SEL_LUM] = lum[t]
        two = mat[tri_mat[t], M_TWO_SIDED]
        row[L_TWO_SIDED] = two
        tri_light[t] = len(rows)
        if t in pairs:
            other, corner, ex, ey = pairs[t]
            first, second = (t, other) if tri_eps[t] >= tri_eps[other] else (other, t)
            row[L_TYPE] = LIGHT_RECT
            row[L_TRI], row[L_TRI2] = first, second
            lx, ly = float(np.linalg.norm(ex)), float(np.linalg.norm(ey))
            row[L_POS:L_POS + 3] = corner
            row[L_DIR:L_DIR + 3] = ex / lx
            row[L_EDGE_Y:L_EDGE_Y + 3] = ey / ly
            row[L_RECT_Z:L_RECT_Z + 3] = np.cross(ex / lx, ey / ly)
            row[L_LEN], row[L_LEN + 1] = lx, ly
            row[L_AREA] = lx * ly
            tri_light[other] = len(rows)
        rows.append(row)
        power.append(lum[t] * row[L_AREA] * math.pi * (2.0 if two else 1.0))
    has_area = bool(rows)
    hittable = []
    w_lum = np.array([0.2126, 0.7152, 0.0722])
    for light in scene.lights:
        row = np.zeros(N_LIGHT_COLS)
        if light.type in ("point", "spot"):
            row[L_TYPE] = LIGHT_POINT if light.type == "point" else LIGHT_SPOT
            row[L_POS:L_POS + 3] = light.position
            row[L_RGB:L_RGB + 3] = light.intensity
            p = 4.0 * math.pi * float(w_lum @ np.array(light.intensity))
            row[L_SEL_LUM] = p / (4.0 * math.pi)
            if light.radius > 0.0:
                row[L_RADIUS] = light.radius
                row[L_CAMERA_VISIBLE] = 1.0 if light.camera_visible else 0.0
            if light.type == "spot":
                row[L_DIR:L_DIR + 3] = light.direction
                cos_outer = math.cos(light.cone_angle)
                row[L_COS_MAX] = cos_outer
                row[L_SMOOTH] = (1.0 - cos_outer) * light.blend
        else:
            row[L_TYPE] = LIGHT_SUN
            row[L_CAMERA_VISIBLE] = 1.0          # a sun's disk is seen by camera rays too
            row[L_DIR:L_DIR + 3] = [-c for c in light.direction]     # towards the light
            e = np.array(light.irradiance, dtype=np.float64)
            omc, rgb = sun_cone(light.angle, e)
            row[L_SUN_OMC] = omc
            row[L_RGB:L_RGB + 3] = rgb
            p = math.pi * radius * radius * float(w_lum @ e)
            row[L_SEL_LUM] = float(w_lum @ e)
        if p <= 0.0:
            continue
        if row[L_RADIUS] > 0.0 or (row[L_TYPE] == LIGHT_SUN and row[L_SUN_OMC] > 0.0):
            hittable.append(len(rows))        # rays can hit it: suns with an angle, lights with a radius
            has_area = True                   # and NEE samples it with two numbers
        rows.append(row)
        power.append(p)
    lights = np.array(rows) if rows else np.zeros((0, N_LIGHT_COLS))
    if (LIGHT_SAMPLING["local_selection"] and 1 < len(rows) <= LOCAL_SELECTION_MAX_LIGHTS
            and _emitters(rows, tri_mat) > 1):
        lights[:, L_LOCAL_SEL] = 1.0
    # Selection estimates only: overflowing luminances are capped like the powers below.
    lights[:, L_SEL_LUM] = np.minimum(lights[:, L_SEL_LUM], 1e300)
    # Selection weights only: overflowing estimates (huge but finite intensities) are capped.
    power = np.minimum(np.array(power, dtype=np.float64), 1e300)
    if len(power):
        scaled = power / power.max()          # no overflow for huge (but finite) powers
        pmf = scaled / scaled.sum()
        lights[:, L_PMF] = pmf
        cdf = np.concatenate([[0.0], np.cumsum(pmf)])
        cdf[-1] = 1.0
    else:
        cdf = np.zeros(1)

    tri_i = np.zeros((len(tri_v), 3), dtype=np.int64)
    tri_i[:, TI_MATERIAL] = tri_mat
    tri_i[:, TI_SMOOTH] = tri_smooth
    tri_i[:, TI_LIGHT] = tri_light

    # ---- camera
    c = scene.camera
    cam = np.zeros(N_CAM)
    cam[CAM_M00:CAM_M23 + 1] = np.asarray(c.to_world, dtype=np.float64)[:3, :4].reshape(-1)
    cam[CAM_FILM_X0], cam[CAM_FILM_X1], cam[CAM_FILM_Y0], cam[CAM_FILM_Y1] = c.film_rect
    cam[CAM_APERTURE] = c.aperture_radius
    cam[CAM_FOCUS] = c.focus_distance
    if c.shutter is not None:
        cam[CAM_SHUTTER_OPEN], cam[CAM_SHUTTER_CLOSE] = c.shutter
    emitter_px = _emitter_pixels(scene.camera, c.to_world, tri_v, tri_ng, tri_mat, emissive, mat, lights, hittable,
                                 radius)
    if c.to_world_close is not None:
        # Outline pixels only choose where to average (unbiased either way): those at open and at close.
        emitter_px |= _emitter_pixels(scene.camera, c.to_world_close, tri_v, tri_ng, tri_mat, emissive, mat, lights,
                                      hittable, radius)
    motion = None
    if meshes_move or c.to_world_close is not None:
        empty = np.zeros((0, 9))
        motion = MotionArgs(tri_v1=tri_v1 if meshes_move else empty, tri_n1=tri_n1 if meshes_move else empty,
                            tri_moves=tri_moves if meshes_move else np.zeros(len(tri_v), np.uint8),
                            cam_motion=camera_motion_array(c.to_world, c.to_world_close))
    return SceneArrays(tri_v=tri_v, tri_n=tri_n, tri_ng=np.ascontiguousarray(tri_ng), tri_i=tri_i,
                       tri_eps=tri_eps, tri_area=tri_area, node_bounds=node_bounds, node_info=node_info,
                       root=root, light_root=light_root,
                       bvh_stack_size=int(stack_size), mat=mat, comp=comp, tri_uv=tri_uv, tex=tex, texels=texels,
                       max_lobes=max_lobes, lights=lights, light_cdf=cdf,
                       hittable=np.array(hittable, dtype=np.int64),
                       background=np.array(scene.background, dtype=np.float64),
                       cam=cam, emitter_px=emitter_px, width=c.width, height=c.height, has_mixtures=has_mixtures,
                       has_rough_dielectric=has_rough_dielectric,
                       has_lens=c.aperture_radius > 0.0, has_shutter=c.shutter is not None,
                       has_area_lights=has_area, scene_radius=radius, motion=motion)


def texture_table(textures):
    """The texture table (K, N_TEX_COLS) and the texels of all image textures, one
    (N, 3) float32 array (each image's rows follow at its T_OFFSET); one row of
    zeros and one texel where the scene has no textures (the kernel reads neither)."""
    tex = np.zeros((max(1, len(textures)), N_TEX_COLS))
    blocks, offset = [], 0
    for k, t in enumerate(textures):
        if t.type == "checker":
            tex[k, T_TYPE] = TEX_CHECKER
            tex[k, T_COLOR1:T_COLOR1 + 3] = t.color1
            tex[k, T_COLOR2:T_COLOR2 + 3] = t.color2
            tex[k, T_SCALE] = t.scale
            continue
        h, w = t.texels.shape[:2]
        tex[k, T_TYPE] = TEX_IMAGE
        tex[k, T_WIDTH], tex[k, T_HEIGHT], tex[k, T_OFFSET] = w, h, offset
        tex[k, T_INTERP] = INTERPOLATIONS[t.interpolation]
        tex[k, T_EXT] = EXTENSIONS[t.extension]
        blocks.append(np.asarray(t.texels, dtype=np.float32).reshape(-1, 3))
        offset += h * w
    texels = np.ascontiguousarray(np.concatenate(blocks)) if blocks else np.zeros((1, 3), np.float32)
    return tex, texels
