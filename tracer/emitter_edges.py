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
per path sample in those pixels (:func:`tracer.integrator.outline_direct_light`):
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
light with a radius, a sun with an angle), the projection of its bounding box.
Where an emitter comes closer to the camera plane than ``Z_NEAR`` times the
scene's size with a lens, every pixel is marked.  The mask decides only where
the extra camera rays go: the estimate is unbiased with any mask; occluders in
front of an emitter and emitters seen in mirrors are not outlines here.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

# Edges are clipped to z <= -Z_NEAR * scene size in camera space (the camera looks along -z).
Z_NEAR = 1e-9


@njit(cache=True, nogil=True)
def _mark_segment(mask, ax, ay, bx, by, rx, ry):
    """Mark the pixels (unit squares [x, x+1] x [y, y+1]) that the segment
    (ax, ay)-(bx, by), in pixel coordinates, meets once every pixel is widened
    by rx, ry on each side: a separating-axis test on the x and y axes and the
    segment's normal."""
    h, w = mask.shape
    lo_x = math.floor(min(ax, bx) - rx)
    hi_x = math.floor(max(ax, bx) + rx)
    lo_y = math.floor(min(ay, by) - ry)
    hi_y = math.floor(max(ay, by) + ry)
    if not (hi_x >= 0.0 and lo_x <= w - 1.0 and hi_y >= 0.0 and lo_y <= h - 1.0):
        return                                # outside the image (or not a number)
    x0 = int(max(lo_x, 0.0))
    x1 = int(min(hi_x, w - 1.0))
    y0 = int(max(lo_y, 0.0))
    y1 = int(min(hi_y, h - 1.0))
    nx = ay - by
    ny = bx - ax
    c = nx * ax + ny * ay                     # the segment's line: nx X + ny Y = c
    reach = abs(nx) * (0.5 + rx) + abs(ny) * (0.5 + ry)
    for y in range(y0, y1 + 1):
        for x in range(x0, x1 + 1):
            if abs(nx * (x + 0.5) + ny * (y + 0.5) - c) <= reach:
                mask[y, x] = 1


@njit(cache=True, nogil=True)
def _to_camera(inv, p):
    """Camera-space coordinates of the world point p (inv: world-to-camera, 3 x 4)."""
    return (inv[0, 0] * p[0] + inv[0, 1] * p[1] + inv[0, 2] * p[2] + inv[0, 3],
            inv[1, 0] * p[0] + inv[1, 1] * p[1] + inv[1, 2] * p[2] + inv[1, 3],
            inv[2, 0] * p[0] + inv[2, 1] * p[1] + inv[2, 2] * p[2] + inv[2, 3])


@njit(cache=True, nogil=True)
def _mark_edge(mask, a, b, film, aperture, focus, z_near):
    """Mark the pixels of the camera-space edge a-b (see the module).  Returns
    False when the edge reaches the lens plane with a lens (the caller then marks
    every pixel)."""
    h, w = mask.shape
    za = a[2]
    zb = b[2]
    if za > -z_near and zb > -z_near:
        return True                           # behind the camera
    if za > -z_near or zb > -z_near:
        if aperture > 0.0:
            return False
        # Clip to z = -z_near (the part behind projects outside any finite film).
        s = (-z_near - za) / (zb - za)
        c = (a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1]), -z_near)
        if za > -z_near:
            a = c
        else:
            b = c
    x0, x1, y0, y1 = film[0], film[1], film[2], film[3]
    sx = w / (x1 - x0)
    sy = h / (y1 - y0)
    # Film point of a camera-space point q seen from the lens point o: q_xy / -q_z
    # + o (1 / focus - 1 / -q_z); |o| <= aperture widens the pinhole projection by r.
    r = 0.0
    if aperture > 0.0:
        r = aperture * max(abs(1.0 / focus - 1.0 / -a[2]), abs(1.0 / focus - 1.0 / -b[2]))
    pax = (a[0] / -a[2] - x0) * sx
    pay = (y1 - a[1] / -a[2]) * sy
    pbx = (b[0] / -b[2] - x0) * sx
    pby = (y1 - b[1] / -b[2]) * sy
    _mark_segment(mask, pax, pay, pbx, pby, r * sx, r * sy)
    return True


@njit(cache=True, nogil=True)
def _mark_edges(mask, edges, inv, film, aperture, focus, z_near):
    """Mark the pixels of the world-space edges (E, 6); False: mark all."""
    for e in range(edges.shape[0]):
        a = _to_camera(inv, edges[e, 0:3])
        b = _to_camera(inv, edges[e, 3:6])
        if not _mark_edge(mask, a, b, film, aperture, focus, z_near):
            return False
    return True


@njit(cache=True, nogil=True)
def _mark_boxes(mask, boxes, inv, film, aperture, focus, z_near):
    """Mark the pixels of the projected bounding rectangle of each world-space
    box (B, 6: lo xyz, hi xyz), whole; False: a box reaches the camera plane
    (the caller marks every pixel)."""
    h, w = mask.shape
    x0, x1, y0, y1 = film[0], film[1], film[2], film[3]
    sx = w / (x1 - x0)
    sy = h / (y1 - y0)
    for k in range(boxes.shape[0]):
        lo_x = math.inf
        hi_x = -math.inf
        lo_y = math.inf
        hi_y = -math.inf
        for c in range(8):
            p = (boxes[k, 3 if c & 1 else 0], boxes[k, 4 if c & 2 else 1], boxes[k, 5 if c & 4 else 2])
            q = _to_camera(inv, p)
            if not q[2] < -z_near:
                return False
            r = aperture * abs(1.0 / focus - 1.0 / -q[2]) if aperture > 0.0 else 0.0
            fx = q[0] / -q[2]
            fy = q[1] / -q[2]
            lo_x = min(lo_x, (fx - r - x0) * sx)
            hi_x = max(hi_x, (fx + r - x0) * sx)
            lo_y = min(lo_y, (y1 - fy - r) * sy)
            hi_y = max(hi_y, (y1 - fy + r) * sy)
        # The rectangle as a point (its centre) widened by its half sizes.
        cx = 0.5 * (lo_x + hi_x)
        cy = 0.5 * (lo_y + hi_y)
        _mark_segment(mask, cx, cy, cx, cy, 0.5 * (hi_x - lo_x), 0.5 * (hi_y - lo_y))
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
    whose two triangles face it on different sides (a silhouette)."""
    owners = {}
    for t in emitters:
        corners = [tuple(tri_v[t, 3 * i:3 * i + 3]) for i in range(3)]
        for i in range(3):
            owners.setdefault(tuple(sorted((corners[i], corners[(i + 1) % 3]))), []).append(t)
    out = []
    for (a, b), ts in owners.items():
        keep = len(ts) != 2 or tri_mat[ts[0]] != tri_mat[ts[1]]
        if not keep:
            n0, n1 = tri_ng[ts[0]], tri_ng[ts[1]]
            keep = float(n0 @ n1) < 1.0 - 1e-9
            if keep and eye is not None:
                side0 = float(n0 @ (np.asarray(eye) - tri_v[ts[0], 0:3]))
                side1 = float(n1 @ (np.asarray(eye) - tri_v[ts[1], 0:3]))
                keep = (side0 > 0.0) != (side1 > 0.0)
        if keep:
            out.append(a + b)
    return np.array(out, dtype=np.float64).reshape(-1, 6)


def emitter_edge_pixels(edges, boxes, cam_to_world, film_rect, width, height, aperture, focus, scene_size):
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
    z_near = Z_NEAR * max(float(scene_size), 1e-300)
    args = (inv, film, float(aperture), float(focus), z_near)
    if not (_mark_edges(mask, np.ascontiguousarray(edges, dtype=np.float64).reshape(-1, 6), *args)
            and _mark_boxes(mask, np.ascontiguousarray(boxes, dtype=np.float64).reshape(-1, 6), *args)):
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
