"""Bounding volume hierarchy: binned SAH build, flattened nodes, stack traversal.

pbrt-v4 §7.3 (BVHAggregate with SAH buckets) and Wald, "On fast Construction of
SAH-based Bounding Volume Hierarchies" (2007).  Node ``k`` stores its bounds in
``node_bounds[k] = (min xyz, max xyz)`` and ``node_info[k] = (first, count,
axis)``: a leaf has ``count > 0`` triangles starting at ``first`` (triangles are
reordered to leaf order); an interior node has ``count == 0`` and children
``first`` and ``first + 1``.
"""
import math

import numpy as np
from numba import njit

from .triangle import intersect_triangle, prepare_ray

N_BINS = 12
MAX_LEAF = 2
# Far slab distances are scaled by 1 + 2 gamma(3) (pbrt-v4 §6.1.2, Bounds3::IntersectP), so
# that rounding in the distances never rejects a ray that meets a box's corner or face.
SLAB_INFLATE = 1.0000000000004


@njit(cache=True, nogil=True)
def build_bvh(tri_v):
    """Build a BVH over triangles ``tri_v`` (T, 9).

    Returns (order, node_bounds, node_info, depth): the leaf order of the
    triangles, the flattened nodes and the tree depth (traversal stacks need
    ``depth`` entries)."""
    n = tri_v.shape[0]
    bmin = np.empty((n, 3))
    bmax = np.empty((n, 3))
    cen = np.empty((n, 3))
    for i in range(n):
        for a in range(3):
            lo = min(tri_v[i, a], min(tri_v[i, 3 + a], tri_v[i, 6 + a]))
            hi = max(tri_v[i, a], max(tri_v[i, 3 + a], tri_v[i, 6 + a]))
            bmin[i, a] = lo
            bmax[i, a] = hi
            cen[i, a] = 0.5 * (lo + hi)
    order = np.arange(n)
    cap = max(1, 2 * n)
    node_bounds = np.empty((cap, 6))
    node_info = np.zeros((cap, 3), dtype=np.int64)
    n_nodes = 1
    stack = np.empty((cap, 4), dtype=np.int64)   # (node, start, end, depth)
    stack[0, 0], stack[0, 1], stack[0, 2], stack[0, 3] = 0, 0, n, 1
    sp = 1
    max_depth = 1
    bin_count = np.zeros(N_BINS, dtype=np.int64)
    bin_lo = np.empty((N_BINS, 3))
    bin_hi = np.empty((N_BINS, 3))
    while sp > 0:
        sp -= 1
        node, start, end, depth = stack[sp, 0], stack[sp, 1], stack[sp, 2], stack[sp, 3]
        max_depth = max(max_depth, depth)
        lo = np.full(3, np.inf)
        hi = np.full(3, -np.inf)
        clo = np.full(3, np.inf)
        chi = np.full(3, -np.inf)
        for k in range(start, end):
            i = order[k]
            for a in range(3):
                lo[a] = min(lo[a], bmin[i, a])
                hi[a] = max(hi[a], bmax[i, a])
                clo[a] = min(clo[a], cen[i, a])
                chi[a] = max(chi[a], cen[i, a])
        for a in range(3):
            node_bounds[node, a] = lo[a]
            node_bounds[node, 3 + a] = hi[a]
        count = end - start
        best_axis = -1
        best_split = 0
        best_cost = np.inf
        if count > MAX_LEAF:
            for a in range(3):
                extent = chi[a] - clo[a]
                if not extent > 0.0:
                    continue
                bin_count[:] = 0
                bin_lo[:, :] = np.inf
                bin_hi[:, :] = -np.inf
                scale = N_BINS / extent
                for k in range(start, end):
                    i = order[k]
                    b = min(N_BINS - 1, int((cen[i, a] - clo[a]) * scale))
                    bin_count[b] += 1
                    for q in range(3):
                        bin_lo[b, q] = min(bin_lo[b, q], bmin[i, q])
                        bin_hi[b, q] = max(bin_hi[b, q], bmax[i, q])
                for s in range(1, N_BINS):
                    # cost of splitting before bin s
                    cl = 0
                    cr = 0
                    llo = np.full(3, np.inf)
                    lhi = np.full(3, -np.inf)
                    rlo = np.full(3, np.inf)
                    rhi = np.full(3, -np.inf)
                    for b in range(N_BINS):
                        if bin_count[b] == 0:
                            continue
                        if b < s:
                            cl += bin_count[b]
                            for q in range(3):
                                llo[q] = min(llo[q], bin_lo[b, q])
                                lhi[q] = max(lhi[q], bin_hi[b, q])
                        else:
                            cr += bin_count[b]
                            for q in range(3):
                                rlo[q] = min(rlo[q], bin_lo[b, q])
                                rhi[q] = max(rhi[q], bin_hi[b, q])
                    if cl == 0 or cr == 0:
                        continue
                    cost = cl * _half_area(llo, lhi) + cr * _half_area(rlo, rhi)
                    if cost < best_cost:
                        best_cost = cost
                        best_axis = a
                        best_split = s
        leaf_cost = count * _half_area(lo, hi)
        if best_axis < 0 or (count <= 2 * MAX_LEAF and best_cost >= leaf_cost):
            node_info[node, 0] = start
            node_info[node, 1] = count
            continue
        # Partition order[start:end] by bin.
        a = best_axis
        scale = N_BINS / (chi[a] - clo[a])
        mid = start
        for k in range(start, end):
            i = order[k]
            b = min(N_BINS - 1, int((cen[i, a] - clo[a]) * scale))
            if b < best_split:
                order[k], order[mid] = order[mid], order[k]
                mid += 1
        left = n_nodes
        n_nodes += 2
        node_info[node, 0] = left
        node_info[node, 1] = 0
        node_info[node, 2] = a
        stack[sp, 0], stack[sp, 1], stack[sp, 2], stack[sp, 3] = left, start, mid, depth + 1
        sp += 1
        stack[sp, 0], stack[sp, 1], stack[sp, 2], stack[sp, 3] = left + 1, mid, end, depth + 1
        sp += 1
    return order, node_bounds[:n_nodes].copy(), node_info[:n_nodes].copy(), max_depth


@njit(cache=True, nogil=True, inline="always")
def _half_area(lo, hi):
    dx = hi[0] - lo[0]
    dy = hi[1] - lo[1]
    dz = hi[2] - lo[2]
    return dx * dy + dy * dz + dz * dx


@njit(cache=True, nogil=True, inline="always")
def safe_inverse(x):
    """1 / x, with an exact zero (either sign) mapped to the infinity of its sign.

    With an infinite reciprocal, a slab distance (bound - o) * inv is -inf/+inf
    for an origin strictly inside/outside the slab and NaN (0 * inf) for one
    exactly on a face; the slab updates below ignore NaN, so a ray lying in a
    face of a box is inside that slab: the test is inclusive on both faces, like
    the triangle test, which accepts rays through edges (pbrt-v4 §6.1.2,
    Bounds3::IntersectP; Williams et al. 2005)."""
    if x == 0.0:
        return math.copysign(math.inf, x)
    return 1.0 / x


@njit(cache=True, nogil=True, inline="always")
def _slab_near(t0, near):
    """max(t0, near), ignoring a NaN ``near`` (a ray in the slab's face)."""
    return near if near > t0 else t0


@njit(cache=True, nogil=True, inline="always")
def _slab_far(t1, far):
    """min(t1, far), ignoring a NaN ``far``."""
    return far if far < t1 else t1


@njit(cache=True, nogil=True, inline="always")
def ray_meets_node(o, d, t_max, node_bounds, node):
    """Whether the ray o + t d, 0 <= t < t_max, meets the bounds of ``node``
    (faces included): the cheap test that lets a caller skip a tree the ray
    misses altogether."""
    t0 = 0.0
    t1 = t_max
    for a in range(3):
        inv = safe_inverse(d[a])
        near = (node_bounds[node, a] - o[a]) * inv
        far = (node_bounds[node, 3 + a] - o[a]) * inv
        if inv < 0.0:
            near, far = far, near
        t0 = _slab_near(t0, near)
        t1 = _slab_far(t1, far)
    return t0 <= t1 * SLAB_INFLATE


# Without reference counting (it allocates nothing): no atomic increment and decrement
# of its arrays per ray.
@njit(cache=True, nogil=True, _nrt=False)
def intersect_bvh(o, d, t_min, t_max, skip, any_hit, root, tri_v, node_bounds, node_info, stack):
    """Closest (or, with ``any_hit``, any) intersection of the ray o + t d,
    t_min < t < t_max (t_min >= 0), ignoring triangle ``skip`` (the one the ray
    leaves), in the tree whose root node is ``root`` (-1: an empty tree).

    Several trees can share ``node_bounds``/``node_info`` (the scene's solid
    geometry and its light objects, :mod:`tracer.scene_arrays`).  ``stack`` is
    a caller-owned int64 work array with at least the tree's depth entries (no
    allocation here).  Returns (triangle, t, b0, b1, b2); triangle = -1 on a miss.
    """
    if root < 0:
        return -1, t_max, 0.0, 0.0, 0.0
    kx, ky, kz, sx, sy, sz, okx, oky, okz = prepare_ray(o, d)
    # Reciprocal direction; an exact zero becomes an infinity (see safe_inverse).
    inv0 = safe_inverse(d[0])
    inv1 = safe_inverse(d[1])
    inv2 = safe_inverse(d[2])
    ox, oy, oz = o[0], o[1], o[2]
    # Columns of the near and far bound per axis.
    n0 = 3 if inv0 < 0.0 else 0
    n1 = 4 if inv1 < 0.0 else 1
    n2 = 5 if inv2 < 0.0 else 2
    f0 = 3 - n0
    f1 = 5 - n1
    f2 = 7 - n2
    best = -1
    bt = t_max
    bb0 = 0.0
    bb1 = 0.0
    bb2 = 0.0
    sp = 0
    node = root
    while True:
        # Slab test (Williams et al. 2005), inclusive on both faces (NaN from a ray in a
        # face is ignored), far distance inflated for robustness.
        t0 = _slab_near(_slab_near(_slab_near(t_min, (node_bounds[node, n0] - ox) * inv0),
                                   (node_bounds[node, n1] - oy) * inv1), (node_bounds[node, n2] - oz) * inv2)
        t1 = _slab_far(_slab_far(_slab_far(bt, (node_bounds[node, f0] - ox) * inv0),
                                 (node_bounds[node, f1] - oy) * inv1), (node_bounds[node, f2] - oz) * inv2)
        if t0 <= t1 * SLAB_INFLATE:
            count = node_info[node, 1]
            first = node_info[node, 0]
            if count > 0:
                for i in range(first, first + count):
                    if i == skip:
                        continue
                    t, b0, b1, b2 = intersect_triangle(tri_v, i, kx, ky, kz, sx, sy, sz, okx, oky, okz, bt)
                    if t > t_min:
                        best = i
                        bt = t
                        bb0 = b0
                        bb1 = b1
                        bb2 = b2
                        if any_hit:
                            return best, bt, bb0, bb1, bb2
            else:
                # Visit the child on the ray's near side first.
                axis = node_info[node, 2]
                near_first = d[axis] >= 0.0
                stack[sp] = first + 1 if near_first else first
                sp += 1
                node = first if near_first else first + 1
                continue
        if sp == 0:
            break
        sp -= 1
        node = stack[sp]
    return best, bt, bb0, bb1, bb2
