"""Evaluated Blender meshes -> world-space triangle arrays (``loop_triangles`` + ``foreach_get``).

Everything is copied with ``foreach_get`` into preallocated numpy buffers; no
Python loop runs per vertex or triangle.  Shading normals follow Blender's
``Mesh.normals_domain``: ``FACE`` -> flat (no normals), ``POINT`` -> vertex
normals, ``CORNER`` (sharp edges, custom normals) -> one vertex per face corner
carrying ``corner_normals``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np


@dataclass
class LocalMesh:
    """A mesh in object space, shared by all instances of one evaluated object."""

    vertices: np.ndarray             # (V, 3) float32
    triangles: np.ndarray            # (T, 3) int32
    slot_ids: np.ndarray             # (T,) int32 material slot per triangle
    normals: Optional[np.ndarray]    # (V, 3) float32 or None
    smooth: Optional[np.ndarray]     # (T,) bool or None
    uvs: Optional[np.ndarray] = None  # (T, 3, 2) float32: the render-active UV map per triangle corner, or None


def _get(coll, attr, dtype, n, width=1):
    buf = np.empty(n * width, dtype=dtype)
    if n:
        coll.foreach_get(attr, buf)
    return buf.reshape(n, width) if width > 1 else buf


def uv_layer(me):
    """The UV map Cycles' textures read by default: the render-active one (else the
    active one; None without UV maps)."""
    layers = getattr(me, "uv_layers", None)
    if not layers:
        return None
    for layer in layers:
        if getattr(layer, "active_render", False):
            return layer
    return layers.active


def _corner_uvs(me, tri_loops):
    """(T, 3, 2) float32 UVs of the triangles' corners from the render-active UV map, or None."""
    layer = uv_layer(me)
    if layer is None:
        return None
    nl = len(me.loops)
    uv = _get(layer.data, "uv", np.float32, nl, 2)
    return uv[tri_loops]


def read_mesh(me) -> LocalMesh:
    """Triangulate ``me`` (an evaluated mesh) into numpy arrays in object space."""
    tris = me.loop_triangles
    nt = len(tris)
    nv = len(me.vertices)
    co = _get(me.vertices, "co", np.float32, nv, 3)
    tri_verts = _get(tris, "vertices", np.int32, nt, 3)
    slots = _get(tris, "material_index", np.int32, nt)
    tri_loops = _get(tris, "loops", np.int32, nt, 3)
    uvs = _corner_uvs(me, tri_loops) if nt else None
    domain = getattr(me, "normals_domain", "CORNER")
    if nt == 0 or domain == "FACE":
        return LocalMesh(co, tri_verts, slots, None, None, uvs)
    smooth = _get(tris, "use_smooth", bool, nt)
    if domain == "POINT":
        normals = _get(me.vertex_normals, "vector", np.float32, nv, 3)
        return LocalMesh(co, tri_verts, slots, normals, smooth, uvs)
    # CORNER: split normals; give every used face corner its own vertex.
    nl = len(me.loops)
    loop_vert = _get(me.loops, "vertex_index", np.int32, nl)
    corner_n = _get(me.corner_normals, "vector", np.float32, nl, 3)
    return LocalMesh(co[loop_vert], tri_loops, slots, corner_n, smooth, uvs)


def to_world(local: LocalMesh, matrix) -> tuple:
    """(vertices float64, triangles, normals, smooth, uvs) of ``local`` placed by ``matrix`` (4x4).

    Normals use the inverse transpose; a mirroring matrix (negative determinant)
    reverses the winding so geometric normals keep pointing outwards.
    """
    m = np.asarray(matrix, dtype=np.float64)
    a = m[:3, :3]
    v = local.vertices.astype(np.float64) @ a.T
    v += m[:3, 3]
    tris = local.triangles
    uvs = local.uvs
    det = np.linalg.det(a)
    if det < 0:
        tris = tris[:, [0, 2, 1]]
        if uvs is not None:
            uvs = uvs[:, [0, 2, 1]]
    normals, smooth = None, local.smooth
    if local.normals is not None and abs(det) > 1e-300:
        normals = local.normals.astype(np.float64) @ np.linalg.inv(a)
        length = np.linalg.norm(normals, axis=1)
        bad = ~(length > 1e-20)
        if bad.any():
            # A zero or non-finite normal (degenerate corner): shade those triangles flat.
            normals[bad] = (0.0, 0.0, 1.0)
            length[bad] = 1.0
            smooth = smooth & ~bad[tris].any(axis=1)
        normals /= length[:, None]
        if not smooth.any():
            normals, smooth = None, None
    return v, tris, normals, smooth, uvs
