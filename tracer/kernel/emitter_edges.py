"""The pixels where a camera-visible emitter's outline crosses the image.

A pixel's value is the integral of the radiance over its area.  Where the
outline of an emitter crosses a pixel, the light a path finds before its first
bounce -- the emission its camera ray sees, and the light next-event estimation
samples at its first vertex (on the Cornell box, the ceiling beside the lamp's
far edge, lit by the lamp's back face) -- is a step across the pixel, and a
point set of N samples integrates a step with an error of order 1 / N at best
(one stratum of a (0, 2)-net holds the edge; Owen 1997).  On the Cornell box at
256^2 the lamp's outline (108 pixels, 0.16 %) held 8.6 % of the image's squared
error at 256 spp.  The integrator therefore averages that light over M positions
per path sample in those pixels (:func:`tracer.kernel.integrator.outline_direct_light`):
the path's own position and M - 1 copies of it shifted by the points of an
M-point rank-1 lattice modulo 1 (:func:`lattice_generator`; a Cranley-Patterson
rotation of the lattice by the sample's position, so each is uniform in the
pixel and the estimate is unbiased), at the cost of M - 1 camera rays and their
shadow rays, no further bounce.

:func:`emitter_edge_pixels` marks the pixels, conservatively: a pixel is marked
when its square, widened by the thin lens's circle of confusion, overlaps the
projection of an outline edge of a camera-visible emitter -- an edge of an
emissive triangle that no other triangle of the same material shares with the
same plane, or (for a pinhole) a silhouette edge, where the two triangles face
the camera on different sides -- or, for a hittable light (a point or spot
light with a radius, a sun with an angle), the projection of the part of its
bounding box that camera rays can reach (nothing for a box behind the camera
or beside the view).  Where an emitter that a camera ray may see reaches the
lens (or the pinhole), every pixel is marked.  The mask decides only where the
extra camera rays go: the estimate is unbiased with any mask; occluders in
front of an emitter and emitters seen in mirrors are not outlines here.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..geometry.spherical import _cross, _dot

# With a lens, an emitter that a ray may see nearer to the lens plane than Z_NEAR times the lens
# radius marks every pixel (its circle of confusion spans 1e9 film widths); the camera looks along -z.
Z_NEAR = 1e-9


@njit(cache=True, nogil=True)
def _mark_segment(mask, ax, ay, bx, by, rx, ry):
    """Mark the pixels (unit squares [x, x+1] x [y, y+1]) that the segment
    (ax, ay)-(bx, by), in pixel coordinates, meets once every pixel is widened
    by rx, ry on each side: a separating-axis test on the x and y axes (the
    segment's bounding box) and on the segment's normal, solved per row for the
    run of pixels it passes."""
    h, w = mask.shape
    lo_x = np.floor(min(ax, bx) - rx)
    hi_x = np.floor(max(ax, bx) + rx)
    lo_y = np.floor(min(ay, by) - ry)
    hi_y = np.floor(max(ay, by) + ry)
    if not (hi_x >= 0.0 and lo_x <= w - 1.0 and hi_y >= 0.0 and lo_y <= h - 1.0):
        return                                # outside the image (or not a number)
    x_lo = max(lo_x, 0.0)
    x_hi = min(hi_x, w - 1.0)
    nx = ay - by
    ny = bx - ax
    c = nx * ax + ny * ay                     # the segment's line: nx X + ny Y = c
    reach = abs(nx) * (0.5 + rx) + abs(ny) * (0.5 + ry)
    for y in range(int(max(lo_y, 0.0)), int(min(hi_y, h - 1.0)) + 1):
        # Pixel centres X + 0.5 of this row within reach of the line: |nx X' + ny Y' - c| <= reach.
        rest = c - ny * (y + 0.5)
        if nx != 0.0:
            u = (rest - reach) / nx - 0.5
            v = (rest + reach) / nx - 0.5
            first = max(x_lo, np.ceil(min(u, v)))
            last = min(x_hi, np.floor(max(u, v)))
        elif abs(rest) <= reach:
            first, last = x_lo, x_hi
        else:
            continue
        for x in range(int(first), int(last) + 1):
            mask[y, x] = 1


@njit(cache=True, nogil=True)
def _to_camera(inv, p):
    """Camera-space coordinates of the world point p (inv: world-to-camera, 3 x 4)."""
    return (inv[0, 0] * p[0] + inv[0, 1] * p[1] + inv[0, 2] * p[2] + inv[0, 3],
            inv[1, 0] * p[0] + inv[1, 1] * p[1] + inv[1, 2] * p[2] + inv[1, 3],
            inv[2, 0] * p[0] + inv[2, 1] * p[1] + inv[2, 2] * p[2] + inv[2, 3])


@njit(cache=True, nogil=True)
def _clip(t0, t1, fa, fb):
    """Liang-Barsky step: the parameter range [t0, t1] of the segment a + t (b - a)
    where the affine function f (fa = f(a), fb = f(b)) is >= 0; t0 > t1: none."""
    if fa < 0.0 and fb < 0.0:
        return 1.0, 0.0
    if fa < 0.0:
        return max(t0, fa / (fa - fb)), t1
    if fb < 0.0:
        return t0, min(t1, fa / (fa - fb))
    return t0, t1


@njit(cache=True, nogil=True)
def _side(k, q, lo_x, hi_x, lo_y, hi_y, aperture, focus):
    """Side k (0..3: left, right, bottom, top) of the region a camera ray through
    the film bounds [lo_x, hi_x] x [lo_y, hi_y] can reach, as an affine function of
    the camera-space point q: >= 0 inside.  A lens of radius ``aperture`` focused
    at ``focus`` widens each side by aperture (1 + -q_z / focus)."""
    depth = -q[2]
    widen = aperture * (1.0 + depth / focus)
    if k == 0:
        return q[0] - lo_x * depth + widen
    if k == 1:
        return hi_x * depth - q[0] + widen
    if k == 2:
        return q[1] - lo_y * depth + widen
    return hi_y * depth - q[1] + widen


@njit(cache=True, nogil=True)
def _mark_edge(mask, a, b, film, aperture, focus):
    """Mark the pixels of the camera-space edge a-b (see the module).  Returns
    False where every pixel is to be marked: the edge reaches the camera's
    plane where a ray may see it (the lens plane with a lens, the pinhole
    itself without).

    The edge is first clipped (Liang-Barsky) to the region a camera ray through
    the film, widened by a pixel, can reach: q_x / -q_z in [x0 - 1 px, x1 + 1 px]
    (likewise y) for a pinhole; from a lens point o, |o| <= aperture, the film
    point of q is (q_x - o_x) / -q_z + o_x / focus, so the bounds widen by
    aperture (1 + -q_z / focus).  The projected end points then stay near the
    film whatever the emitter's extent."""
    h, w = mask.shape
    x0, x1, y0, y1 = film[0], film[1], film[2], film[3]
    sx = w / (x1 - x0)
    sy = h / (y1 - y0)
    lo_x, hi_x = x0 - 1.0 / sx, x1 + 1.0 / sx
    lo_y, hi_y = y0 - 1.0 / sy, y1 + 1.0 / sy
    t0 = 0.0
    t1 = 1.0
    for k in range(4):
        fa = _side(k, a, lo_x, hi_x, lo_y, hi_y, aperture, focus)
        fb = _side(k, b, lo_x, hi_x, lo_y, hi_y, aperture, focus)
        t0, t1 = _clip(t0, t1, fa, fb)
        if t0 > t1:
            return True                           # no camera ray can see it
    pa = (a[0] + t0 * (b[0] - a[0]), a[1] + t0 * (b[1] - a[1]), a[2] + t0 * (b[2] - a[2]))
    pb = (a[0] + t1 * (b[0] - a[0]), a[1] + t1 * (b[1] - a[1]), a[2] + t1 * (b[2] - a[2]))
    # Nearer the camera's plane than Z_NEAR (times the lens radius with a lens): every pixel.
    z_min = Z_NEAR * aperture
    if not (-pa[2] > z_min and -pb[2] > z_min):
        return False
    # Film point of a camera-space point q seen from the lens point o: q_xy / -q_z
    # + o (1 / focus - 1 / -q_z); |o| <= aperture widens the pinhole projection by r.
    r = 0.0
    if aperture > 0.0:
        r = aperture * max(abs(1.0 / focus - 1.0 / -pa[2]), abs(1.0 / focus - 1.0 / -pb[2]))
    _mark_segment(mask, (pa[0] / -pa[2] - x0) * sx, (y1 - pa[1] / -pa[2]) * sy, (pb[0] / -pb[2] - x0) * sx,
                  (y1 - pb[1] / -pb[2]) * sy, r * sx, r * sy)
    return True


@njit(cache=True, nogil=True)
def _mark_edges(mask, edges, inv, film, aperture, focus):
    """Mark the pixels of the world-space edges (E, 6); False: mark all."""
    for e in range(edges.shape[0]):
        a = _to_camera(inv, edges[e, 0:3])
        b = _to_camera(inv, edges[e, 3:6])
        if not _mark_edge(mask, a, b, film, aperture, focus):
            return False
    return True


@njit(cache=True, nogil=True, inline="always")
def _box_distance(box, p):
    """Distance from the point p to the axis-aligned box (lo xyz, hi xyz); 0 inside."""
    s = 0.0
    for a in range(3):
        g = max(box[a] - p[a], max(0.0, p[a] - box[3 + a]))
        s += g * g
    return math.sqrt(s)


@njit(cache=True, nogil=True)
def _visible_box_planes(box, rot, eye, lo_x, hi_x, lo_y, hi_y, aperture, focus, d0, planes):
    """Fill ``planes`` (11, 4) with the half-spaces n . q + c >= 0 (rows n, c;
    |n| = 1) in camera space whose intersection holds every point of the
    world-space box (lo xyz, hi xyz) a camera ray at depth >= d0 can reach: the
    box's six faces (world p = rot q + eye), the four sides of :func:`_side`
    and depth >= d0."""
    for a in range(3):
        for k in range(3):
            planes[2 * a, k] = rot[a, k]                  # p_a >= lo_a
            planes[2 * a + 1, k] = -rot[a, k]             # p_a <= hi_a
        planes[2 * a, 3] = eye[a] - box[a]
        planes[2 * a + 1, 3] = box[3 + a] - eye[a]
    for k in range(4):
        # _side is affine in q: its value at the origin and its gradient.
        c = _side(k, (0.0, 0.0, 0.0), lo_x, hi_x, lo_y, hi_y, aperture, focus)
        planes[6 + k, 0] = _side(k, (1.0, 0.0, 0.0), lo_x, hi_x, lo_y, hi_y, aperture, focus) - c
        planes[6 + k, 1] = _side(k, (0.0, 1.0, 0.0), lo_x, hi_x, lo_y, hi_y, aperture, focus) - c
        planes[6 + k, 2] = _side(k, (0.0, 0.0, 1.0), lo_x, hi_x, lo_y, hi_y, aperture, focus) - c
        planes[6 + k, 3] = c
    planes[10, 0], planes[10, 1], planes[10, 2], planes[10, 3] = 0.0, 0.0, -1.0, -d0
    for i in range(11):
        n = math.sqrt(planes[i, 0] * planes[i, 0] + planes[i, 1] * planes[i, 1] + planes[i, 2] * planes[i, 2])
        for k in range(4):
            planes[i, k] /= n


@njit(cache=True, nogil=True)
def _mark_boxes(mask, boxes, inv, film, aperture, focus, rot, eye, stretch):
    """Mark the pixels of the projected bounding rectangle of the part of each
    world-space box (B, 6: lo xyz, hi xyz) a camera ray can reach, whole;
    False: a box reaches the lens (the caller marks every pixel).

    Camera rays travel from the lens plane (depth -z = 0) to positive depths,
    inside the four sides of :func:`_side`.  Of a box, the part within those
    sides at depths >= d0 (d0 = Z_NEAR times its farthest corner's distance) is
    a convex polytope: its vertices are the feasible intersections of three of
    the eleven bounding planes (:func:`_visible_box_planes`), and its projection,
    widened by each vertex's circle of confusion, lies in the bounding rectangle
    of theirs.  A camera ray is at depth z < d0 only within
    aperture (1 + d0 / focus) + d0 |(f_x, f_y, 1)| of the eye (f: the widened
    film's farthest corner), so a box farther from the eye than that (in camera
    units: world distance / ``stretch``, the largest singular value of ``rot``,
    the camera's linear part; ``inv``: world-to-camera, 3 x 4) is seen only
    through that polytope; a box behind the camera, or beside the view, marks nothing.
    Nearer boxes mark every pixel."""
    h, w = mask.shape
    x0, x1, y0, y1 = film[0], film[1], film[2], film[3]
    sx = w / (x1 - x0)
    sy = h / (y1 - y0)
    lo_fx, hi_fx = x0 - 1.0 / sx, x1 + 1.0 / sx
    lo_fy, hi_fy = y0 - 1.0 / sy, y1 + 1.0 / sy
    fx_far = max(abs(lo_fx), abs(hi_fx))
    fy_far = max(abs(lo_fy), abs(hi_fy))
    reach = math.sqrt(fx_far * fx_far + fy_far * fy_far + 1.0)
    planes = np.empty((11, 4))
    for k in range(boxes.shape[0]):
        scale = 0.0
        for c in range(8):
            q = _to_camera(inv, (boxes[k, 3 if c & 1 else 0], boxes[k, 4 if c & 2 else 1],
                                 boxes[k, 5 if c & 4 else 2]))
            scale = max(scale, math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]))
        d0 = Z_NEAR * scale
        near = aperture * (1.0 + d0 / focus) + d0 * reach
        if not _box_distance(boxes[k], eye) > stretch * near:
            return False
        _visible_box_planes(boxes[k], rot, eye, lo_fx, hi_fx, lo_fy, hi_fy, aperture, focus, d0, planes)
        lo_x = math.inf
        hi_x = -math.inf
        lo_y = math.inf
        hi_y = -math.inf
        for i in range(11):
            for j in range(i + 1, 11):
                for m in range(j + 1, 11):
                    ok, v = _meet(planes, i, j, m)
                    if not (ok and _inside(planes, v, scale)):
                        continue
                    depth = max(-v[2], d0)
                    r = aperture * abs(1.0 / focus - 1.0 / depth) if aperture > 0.0 else 0.0
                    fx = v[0] / depth
                    fy = v[1] / depth
                    lo_x = min(lo_x, (fx - r - x0) * sx)
                    hi_x = max(hi_x, (fx + r - x0) * sx)
                    lo_y = min(lo_y, (y1 - fy - r) * sy)
                    hi_y = max(hi_y, (y1 - fy + r) * sy)
        if not lo_x <= hi_x:
            continue                              # no camera ray reaches it
        # The rectangle as a point (its centre) widened by its half sizes.
        cx = 0.5 * (lo_x + hi_x)
        cy = 0.5 * (lo_y + hi_y)
        _mark_segment(mask, cx, cy, cx, cy, 0.5 * (hi_x - lo_x), 0.5 * (hi_y - lo_y))
    return True


@njit(cache=True, nogil=True, inline="always")
def _meet(planes, i, j, m):
    """The point where the unit-normal planes i, j, m (rows n, c: n . q + c = 0)
    meet (Cramer's rule); not ok where they do not meet in one point."""
    a = planes[i]
    b = planes[j]
    c = planes[m]
    bxc = _cross(b, c)
    det = _dot(a, bxc)
    if not abs(det) > 1e-12:
        return False, (0.0, 0.0, 0.0)
    cxa = _cross(c, a)
    axb = _cross(a, b)
    # n_i . v = -c_i for the three planes: v = -(c_a (b x c) + c_b (c x a) + c_c (a x b)) / det.
    return True, (-(a[3] * bxc[0] + b[3] * cxa[0] + c[3] * axb[0]) / det,
                  -(a[3] * bxc[1] + b[3] * cxa[1] + c[3] * axb[1]) / det,
                  -(a[3] * bxc[2] + b[3] * cxa[2] + c[3] * axb[2]) / det)


@njit(cache=True, nogil=True, inline="always")
def _inside(planes, v, scale):
    """Whether v satisfies every half-space of the unit-normal ``planes``, to a
    rounding tolerance relative to the scene scale (a vertex a hair outside only
    makes the rectangle a hair larger)."""
    tol = 1e-9 * (scale + math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]))
    for i in range(planes.shape[0]):
        if not planes[i, 0] * v[0] + planes[i, 1] * v[1] + planes[i, 2] * v[2] + planes[i, 3] >= -tol:
            return False
    return True


def _world_to_camera(cam_to_world):
    """The 3 x 4 inverse of a 3 x 4 camera-to-world matrix."""
    m = np.asarray(cam_to_world, dtype=np.float64)[:3, :4]
    rot_inv = np.linalg.inv(m[:, :3])
    return np.hstack([rot_inv, -(rot_inv @ m[:, 3:4])])


def outline_edges(tri_v, tri_ng, tri_mat, emitters, eye=None):
    """The outline edges (E, 6) of the emissive triangles ``emitters`` (indices
    into tri_v (T, 9)): each edge that no other of them shares with the same
    material and plane (coplanar same-material neighbours emit the same radiance on
    both sides), and, seen from the point ``eye`` (a pinhole), each shared edge
    whose two triangles face it on different sides (a silhouette).  An edge is
    (lower end, upper end) in lexicographic order; edges are shared when their
    end points are equal."""
    t = np.asarray(emitters, dtype=np.int64).reshape(-1)
    if len(t) == 0:
        return np.zeros((0, 6))
    corners = tri_v[t].reshape(-1, 3, 3)
    a = corners.reshape(-1, 3)
    b = np.roll(corners, -1, axis=1).reshape(-1, 3)
    owner = np.repeat(t, 3)
    later = (b[:, 0] < a[:, 0]) | ((b[:, 0] == a[:, 0]) & ((b[:, 1] < a[:, 1]) | ((b[:, 1] == a[:, 1]) &
                                                                               (b[:, 2] < a[:, 2]))))
    edges = np.hstack([np.where(later[:, None], b, a), np.where(later[:, None], a, b)])
    order = np.lexsort(edges.T[::-1])
    edges, owner = edges[order], owner[order]
    new_group = np.ones(len(edges), dtype=bool)
    new_group[1:] = np.any(edges[1:] != edges[:-1], axis=1)
    start = np.flatnonzero(new_group)
    count = np.diff(np.append(start, len(edges)))
    keep = count != 2
    pair = np.flatnonzero(count == 2)
    t0, t1 = owner[start[pair]], owner[start[pair] + 1]
    n0, n1 = tri_ng[t0], tri_ng[t1]
    shared_keep = (tri_mat[t0] != tri_mat[t1]) | (np.einsum("ij,ij->i", n0, n1) < 1.0 - 1e-9)
    if eye is not None:
        e = np.asarray(eye, dtype=np.float64)
        side0 = np.einsum("ij,ij->i", n0, e - tri_v[t0, 0:3]) > 0.0
        side1 = np.einsum("ij,ij->i", n1, e - tri_v[t1, 0:3]) > 0.0
        shared_keep &= (tri_mat[t0] != tri_mat[t1]) | (side0 != side1)
    keep[pair] = shared_keep
    return np.ascontiguousarray(edges[start[keep]])


def emitter_edge_pixels(edges, boxes, cam_to_world, film_rect, width, height, aperture, focus):
    """(height, width) uint8: 1 where a pixel may see one of the world-space
    ``edges`` (E, 6) of emitters' outlines, or the projected bounding rectangle
    of one of the ``boxes`` (B, 6: lo, hi) of hittable lights (see the module),
    for a camera with the camera-to-world matrix ``cam_to_world`` (3 x 4 or
    4 x 4), the film rectangle (x0, x1, y0, y1) on its plane z = -1, and a thin
    lens of radius ``aperture`` focused at ``focus`` (0: a pinhole)."""
    mask = np.zeros((int(height), int(width)), dtype=np.uint8)
    if (len(edges) == 0 and len(boxes) == 0) or mask.size == 0:
        return mask
    film = np.asarray(film_rect, dtype=np.float64)
    inv = _world_to_camera(cam_to_world)
    m = np.asarray(cam_to_world, dtype=np.float64)
    rot, eye = np.ascontiguousarray(m[:3, :3]), np.ascontiguousarray(m[:3, 3])
    # Computed here, not in the compiled code: Numba's linear algebra needs SciPy, which Blender lacks.
    stretch = float(np.linalg.svd(rot, compute_uv=False)[0])
    args = (inv, film, float(aperture), float(focus))
    if not (_mark_edges(mask, np.ascontiguousarray(edges, dtype=np.float64).reshape(-1, 6), *args)
            and _mark_boxes(mask, np.ascontiguousarray(boxes, dtype=np.float64).reshape(-1, 6), *args, rot, eye,
                            stretch)):
        mask[:] = 1
    return mask


def lattice_generator(m):
    """The generator g of the m-point rank-1 lattice {(k / m, (k g mod m) / m)},
    g coprime to m (so that both coordinates take all m values k / m: an edge
    along either axis meets m strata), whose points lie farthest apart on the
    torus (largest minimum distance; the smallest g among ties, of g and its
    mirror m - g).  Its points are the shifts of the m positions at which a
    path sample evaluates the emission seen directly in an outline pixel."""
    m = int(m)
    if m < 2:
        return 1
    k = np.arange(1, m)
    best, best_d = 1, -1.0
    for g in range(1, m):
        if math.gcd(g, m) != 1:
            continue
        dx = k / m
        dy = (k * g % m) / m
        dx = np.minimum(dx, 1.0 - dx)
        dy = np.minimum(dy, 1.0 - dy)
        d = float(np.min(dx * dx + dy * dy))
        if d > best_d + 1e-15:
            best, best_d = g, d
    return best
