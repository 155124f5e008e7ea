"""Bounding volume hierarchy: binned SAH build, collapsed to a 4-wide tree, stack traversal.

pbrt-v4 §7.3 (BVHAggregate with SAH buckets) and Wald, "On fast Construction of
SAH-based Bounding Volume Hierarchies" (2007) build a binary tree
(:func:`build_binary_bvh`); it is collapsed into a 4-wide tree (each node holds
up to four children, Wald, Benthin, Boulos, "Getting Rid of Packets", 2008;
Dammertz et al., "Shallow Bounding Volume Hierarchies", 2008), whose four child
boxes one vector slab test meets at once (:mod:`tracer.geometry.slab4`).

Wide node ``k`` stores, per lane (child) j = 0..3, its box in
``node_bounds[k, LO + 4 a + j]`` / ``node_bounds[k, HI + 4 a + j]`` (min / max
along axis a) and in ``node_info[k, j]`` / ``node_info[k, 4 + j]`` (first,
count): a leaf lane has count > 0 triangles starting at ``first`` (triangles are
reordered to leaf order), an interior lane count 0 and the child node ``first``,
an empty lane count -1 (and an empty box, which no ray meets).
"""
import math

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

from .slab4 import HI, LANES, LO, ROW, SLAB_INFLATE, slab4
from .motion import triangle_hit
from .triangle import prepare_ray

N_BINS = 12
MAX_LEAF = 2
WIDE_INFO = 2 * LANES        # columns of a wide node's node_info row: first x 4, count x 4


@njit(cache=True, nogil=True)
def build_binary_bvh(tri_v):
    """Build a binary BVH over triangles ``tri_v`` (T, 9), or (T, 18): moving
    triangles, their corners at shutter open and at close, each bounded by the
    box of all six points (it holds the triangle at every time between, whose
    corners are blends of the two).

    Returns (order, node_bounds, node_info): the leaf order of the triangles and
    the flattened nodes -- ``node_bounds[k] = (min xyz, max xyz)``,
    ``node_info[k] = (first, count)``: a leaf has count > 0 triangles from
    ``first``, an interior node count 0 and children ``first``, ``first + 1``."""
    n = tri_v.shape[0]
    bmin = np.empty((n, 3))
    bmax = np.empty((n, 3))
    cen = np.empty((n, 3))
    n_corners = tri_v.shape[1] // 3
    for i in range(n):
        for a in range(3):
            lo = min(tri_v[i, a], min(tri_v[i, 3 + a], tri_v[i, 6 + a]))
            hi = max(tri_v[i, a], max(tri_v[i, 3 + a], tri_v[i, 6 + a]))
            for c in range(3, n_corners):
                lo = min(lo, tri_v[i, 3 * c + a])
                hi = max(hi, tri_v[i, 3 * c + a])
            bmin[i, a] = lo
            bmax[i, a] = hi
            cen[i, a] = 0.5 * (lo + hi)
    order = np.arange(n)
    cap = max(1, 2 * n)
    node_bounds = np.empty((cap, 6))
    node_info = np.zeros((cap, 2), dtype=np.int64)
    n_nodes = 1
    stack = np.empty((cap, 3), dtype=np.int64)   # (node, start, end)
    stack[0, 0], stack[0, 1], stack[0, 2] = 0, 0, n
    sp = 1
    bin_count = np.zeros(N_BINS, dtype=np.int64)
    bin_lo = np.empty((N_BINS, 3))
    bin_hi = np.empty((N_BINS, 3))
    while sp > 0:
        sp -= 1
        node, start, end = stack[sp, 0], stack[sp, 1], stack[sp, 2]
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
        stack[sp, 0], stack[sp, 1], stack[sp, 2] = left, start, mid
        sp += 1
        stack[sp, 0], stack[sp, 1], stack[sp, 2] = left + 1, mid, end
        sp += 1
    return order, node_bounds[:n_nodes].copy(), node_info[:n_nodes].copy()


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
    exactly on a face; the slab updates (:mod:`tracer.geometry.slab4`) ignore NaN, so a ray lying in a
    face of a box is inside that slab: the test is inclusive on both faces, like
    the triangle test, which accepts rays through edges (pbrt-v4 §6.1.2,
    Bounds3::IntersectP; Williams et al. 2005)."""
    if x == 0.0:
        return math.copysign(math.inf, x)
    return 1.0 / x


@njit(cache=True, nogil=True)
def collapse_to_wide(nb, ni):
    """The 4-wide tree of the binary tree (nb, ni) of :func:`build_binary_bvh`.

    Each wide node takes the children of a binary node and, while it has fewer
    than four, replaces the interior one of largest surface area by its two
    children (Wald et al. 2008); leaves stay leaves.  Returns (node_bounds,
    node_info, depth) in the wide layout (see the module)."""
    n = nb.shape[0]
    wb = np.empty((max(1, n), ROW))
    wi = np.zeros((max(1, n), WIDE_INFO), dtype=np.int64)
    work = np.empty((max(1, n), 3), dtype=np.int64)   # (wide node, binary node, depth)
    kids = np.empty(LANES, dtype=np.int64)
    work[0, 0], work[0, 1], work[0, 2] = 0, 0, 1
    sp = 1
    n_wide = 1
    depth = 1
    while sp > 0:
        sp -= 1
        w, b, dep = work[sp, 0], work[sp, 1], work[sp, 2]
        depth = max(depth, dep)
        if ni[b, 1] > 0:                      # a binary leaf as the root: one leaf lane
            kids[0] = b
            m = 1
        else:
            kids[0] = ni[b, 0]
            kids[1] = ni[b, 0] + 1
            m = 2
        while m < LANES:
            best = -1
            best_area = -1.0
            for j in range(m):
                c = kids[j]
                if ni[c, 1] == 0:
                    a = _half_area(nb[c, 0:3], nb[c, 3:6])
                    if a > best_area:
                        best_area = a
                        best = j
            if best < 0:
                break
            c = kids[best]
            kids[best] = ni[c, 0]
            kids[m] = ni[c, 0] + 1
            m += 1
        for j in range(LANES):
            if j >= m:
                for a in range(3):
                    wb[w, LO + 4 * a + j] = np.inf
                    wb[w, HI + 4 * a + j] = -np.inf
                wi[w, j] = 0
                wi[w, LANES + j] = -1
                continue
            c = kids[j]
            for a in range(3):
                wb[w, LO + 4 * a + j] = nb[c, a]
                wb[w, HI + 4 * a + j] = nb[c, 3 + a]
            if ni[c, 1] > 0:
                wi[w, j] = ni[c, 0]
                wi[w, LANES + j] = ni[c, 1]
            else:
                wi[w, j] = n_wide
                wi[w, LANES + j] = 0
                work[sp, 0], work[sp, 1], work[sp, 2] = n_wide, c, dep + 1
                sp += 1
                n_wide += 1
    return wb[:n_wide].copy(), wi[:n_wide].copy(), depth


def build_bvh(tri_v):
    """Build the 4-wide BVH over triangles ``tri_v`` (T, 9), or moving ones
    (T, 18): corners at shutter open, then at close (:func:`build_binary_bvh`).

    Returns (order, node_bounds, node_info, stack_size): the leaf order of the
    triangles, the wide nodes (see the module; root node 0) and the number of
    int64 entries a traversal stack needs (:func:`intersect_bvh`)."""
    order, nb, ni = build_binary_bvh(tri_v)
    wb, wi, depth = collapse_to_wide(nb, ni)
    return order, wb, wi, stack_entries(depth)


def stack_entries(depth):
    """int64 entries of the traversal stack of a wide tree of ``depth`` levels: a
    visit pushes at most LANES (node, entry distance) pairs and pops one."""
    return 2 * ((LANES - 1) * int(depth) + 1)


def offset_tree(node_info, node_offset, triangle_offset):
    """node_info of a wide tree moved to start at node ``node_offset`` and
    triangle ``triangle_offset`` of shared tables (several trees in one table)."""
    out = node_info.copy()
    first, count = out[:, :LANES], out[:, LANES:]
    first[count > 0] += triangle_offset
    first[count == 0] += node_offset
    return out


@njit(cache=True, nogil=True, inline="always")
def _columns(inv0, inv1, inv2):
    """First columns of the near and far bounds per axis (see slab4) for a ray of
    reciprocal direction inv: the near side of a negative component is its max."""
    n0 = HI if inv0 < 0.0 else LO
    n1 = HI + 4 if inv1 < 0.0 else LO + 4
    n2 = HI + 8 if inv2 < 0.0 else LO + 8
    return n0, n1, n2, (LO + HI) - n0, (LO + HI + 8) - n1, (LO + HI + 16) - n2


@njit(cache=True, nogil=True, inline="always")
def ray_meets_tree(o, d, t_max, node_bounds, node):
    """Whether the ray o + t d, 0 <= t < t_max, meets any of the boxes of wide
    node ``node`` (faces included): the cheap test that lets a caller skip a
    tree the ray misses altogether."""
    inv0 = safe_inverse(d[0])
    inv1 = safe_inverse(d[1])
    inv2 = safe_inverse(d[2])
    n0, n1, n2, f0, f1, f2 = _columns(inv0, inv1, inv2)
    e0, e1, e2, e3 = slab4(node_bounds, node, n0, n1, n2, f0, f1, f2, float(o[0]), float(o[1]), float(o[2]),
                           inv0, inv1, inv2, 0.0, float(t_max))
    return min(min(e0, e1), min(e2, e3)) < math.inf


@njit(cache=True, nogil=True, inline="always")
def _leaf_hit(tri_v, motion, s, first, count, skip, ray, t_min, t_max, any_hit):
    """The closest hit (with ``any_hit``, the first found) among the triangles
    first .. first+count-1 but ``skip``, t_min < t < t_max, of the prepared
    ``ray`` (triangle.prepare_ray) at time ``s`` (:mod:`tracer.geometry.motion`):
    (triangle, t, b0, b1, b2), triangle = -1 (and t = t_max) where none is hit."""
    kx, ky, kz, sx, sy, sz, ox, oy, oz = ray
    best = -1
    bt = t_max
    bb0 = 0.0
    bb1 = 0.0
    bb2 = 0.0
    for i in range(first, first + count):
        if i == skip:
            continue
        t, b0, b1, b2 = triangle_hit(tri_v, motion, s, i, kx, ky, kz, sx, sy, sz, ox, oy, oz, bt)
        if t > t_min:
            best = i
            bt = t
            bb0 = b0
            bb1 = b1
            bb2 = b2
            if any_hit:
                break
    return best, bt, bb0, bb1, bb2


@intrinsic
def _bits(typingctx, x):
    """The int64 with the bits of float64 x (a stack entry holds a distance)."""
    if not isinstance(x, types.Float):
        return None
    return types.int64(x), lambda context, builder, sig, args: builder.bitcast(args[0], ir.IntType(64))


@intrinsic
def _float(typingctx, i):
    """The float64 with the bits of int64 i (the inverse of _bits)."""
    if not isinstance(i, types.Integer):
        return None
    return types.float64(i), lambda context, builder, sig, args: builder.bitcast(args[0], ir.DoubleType())


@njit(cache=True, nogil=True, _nrt=False, inline="always")
def intersect_bvh(o, d, t_min, t_max, skip, any_hit, root, tri_v, node_bounds, node_info, stack):
    """:func:`intersect_bvh_at` in a scene that does not move."""
    return intersect_bvh_at(o, d, t_min, t_max, skip, any_hit, root, tri_v, node_bounds, node_info, stack, None,
                            0.0)


# Without reference counting (it allocates nothing): no atomic increment and decrement
# of its arrays per ray.
@njit(cache=True, nogil=True, _nrt=False)
def intersect_bvh_at(o, d, t_min, t_max, skip, any_hit, root, tri_v, node_bounds, node_info, stack, motion, s):
    """Closest (or, with ``any_hit``, any) intersection of the ray o + t d,
    t_min < t < t_max (t_min >= 0), ignoring triangle ``skip`` (the one the ray
    leaves), in the wide tree whose root node is ``root`` (-1: an empty tree).

    Several trees can share ``node_bounds``/``node_info`` (the scene's solid
    geometry and its light objects, :mod:`tracer.kernel.scene_arrays`).  ``stack`` is
    a caller-owned int64 work array with at least the tree's ``stack_entries``
    (no allocation here).  Returns (triangle, t, b0, b1, b2); triangle = -1 on
    a miss.

    A visit meets the node's four boxes at once (:func:`tracer.geometry.slab4.slab4`)
    and pushes the lanes met -- child nodes and leaves -- with their entry
    distances, nearest on top, so that leaves are tested in the order the ray
    reaches them; an entry beyond the closest hit found since it was pushed is
    skipped.  An any-hit query tests a leaf's triangles as soon as its box is
    met.

    ``motion`` None: the triangles ``tri_v`` do not move (``s`` is not read); a
    moving scene's struct (``MovingSceneArgs``, :mod:`tracer.kernel.kernel_args`):
    they are met at the fraction
    ``s`` of the shutter (:mod:`tracer.geometry.motion`; the tree bounds them over
    the whole shutter).  Numba compiles one version for each."""
    if root < 0:
        return -1, t_max, 0.0, 0.0, 0.0
    ray = prepare_ray(o, d)
    # Reciprocal direction; an exact zero becomes an infinity (see safe_inverse).
    inv0 = safe_inverse(d[0])
    inv1 = safe_inverse(d[1])
    inv2 = safe_inverse(d[2])
    ox, oy, oz = float(o[0]), float(o[1]), float(o[2])
    n0, n1, n2, f0, f1, f2 = _columns(inv0, inv1, inv2)
    tmin = float(t_min)
    best = -1
    bt = float(t_max)
    bb0 = 0.0
    bb1 = 0.0
    bb2 = 0.0
    sp = 0
    node = root
    while True:
        if node < 0:
            # A leaf lane pushed by a closest-hit visit: -1 - (LANES node + lane).
            code = -1 - node
            hit, t, b0, b1, b2 = _leaf_hit(tri_v, motion, s, node_info[code // LANES, code % LANES],
                                           node_info[code // LANES, LANES + code % LANES], skip, ray, tmin, bt,
                                           False)
            if hit >= 0:
                best = hit
                bt = t
                bb0 = b0
                bb1 = b1
                bb2 = b2
        else:
            e0, e1, e2, e3 = slab4(node_bounds, node, n0, n1, n2, f0, f1, f2, ox, oy, oz, inv0, inv1, inv2, tmin,
                                   bt)
            group = sp
            for lane in range(LANES):
                e = e0 if lane == 0 else (e1 if lane == 1 else (e2 if lane == 2 else e3))
                if not e < math.inf:
                    continue
                first = node_info[node, lane]
                count = node_info[node, LANES + lane]
                if count > 0 and any_hit:
                    # Any hit will do: a leaf's triangles are tested at once.
                    hit, t, b0, b1, b2 = _leaf_hit(tri_v, motion, s, first, count, skip, ray, tmin, bt, True)
                    if hit >= 0:
                        return hit, t, b0, b1, b2
                    continue
                # Push (child or leaf lane, e), this visit's entries sorted: nearest on top.
                entry = first if count == 0 else -1 - (LANES * node + lane)
                k = sp
                sp += 1
                while k > group and _float(stack[2 * k - 1]) < e:
                    stack[2 * k] = stack[2 * k - 2]
                    stack[2 * k + 1] = stack[2 * k - 1]
                    k -= 1
                stack[2 * k] = entry
                stack[2 * k + 1] = _bits(e)
        # The nearest pushed entry not beyond the closest hit so far.
        found = False
        while sp > 0:
            sp -= 1
            if _float(stack[2 * sp + 1]) <= bt * SLAB_INFLATE:
                node = stack[2 * sp]
                found = True
                break
        if not found:
            break
    return best, bt, bb0, bb1, bb2
