"""Spherical rectangles: the solid angle a rectangle subtends at a point and its
uniform sampling.

Ureña, Fajardo and King (2013), "An Area-Preserving Parametrization for
Spherical Rectangles" (EGSR), §3-4.  In the local frame of the rectangle
(corner s, unit edges x and y, z = x cross y turned so that the reference point
o lies at z0 <= 0 below it, o at the origin) the rectangle spans
[x0, x1] x [y0, y1] at height z0.  The four planes through o and an edge have
the inner normals

    n0 ~ (0, z0, -y0)   (edge y = y0)       n1 ~ (-z0, 0, x1)  (edge x = x1)
    n2 ~ (0, -z0, y1)   (edge y = y1)       n3 ~ (z0, 0, -x0)  (edge x = x0)

(the cross products of consecutive corners, written out), the interior angles
of the spherical quadrilateral are g_i = acos(-n_i . n_(i+1)), and its area
(the solid angle) is S = g0 + g1 + g2 + g3 - 2 pi.  A first number u picks the
x of the sample by the area of the sub-rectangle left of it (au = u S + k,
k = 2 pi - g2 - g3); a second v picks y uniformly in h = cos of the angle to
the y axis, between its values at the two ends of that column (Ureña et al.,
Algorithm 1).  The density is 1 / S in solid angle.

This module knows nothing of the light table; :mod:`tracer.kernel.lights` holds the
rule of when to use it.
"""
import math

from numba import njit

_JIT = dict(cache=True, nogil=True, inline="always")


@njit(**_JIT)
def _norm2(a, b):
    """sqrt(a^2 + b^2)."""
    return math.sqrt(a * a + b * b)


@njit(**_JIT)
def rectangle_frame(s, x, y, z, lx, ly, o):
    """The local frame of the rectangle (corner s, unit edges x and y, orthogonal,
    of lengths lx, ly, unit normal z = x cross y) seen from o: (x, y, z, x0, y0,
    z0, x1, y1), the axes with z turned away from o and the rectangle's extent
    [x0, x1] x [y0, y1] at height z0 <= 0."""
    d = (s[0] - o[0], s[1] - o[1], s[2] - o[2])
    x0 = d[0] * x[0] + d[1] * x[1] + d[2] * x[2]
    y0 = d[0] * y[0] + d[1] * y[1] + d[2] * y[2]
    z0 = d[0] * z[0] + d[1] * z[1] + d[2] * z[2]
    if z0 > 0.0:
        z = (-z[0], -z[1], -z[2])
        z0 = -z0
    return x, y, z, x0, y0, z0, x0 + lx, y0 + ly


@njit(**_JIT)
def _angle_sum(c0, c1):
    """g0 + g1 in [0, 2 pi] for the angles g0, g1 in [0, pi] of cosines c0, c1
    (one atan2 for two acos)."""
    c0 = min(1.0, max(-1.0, c0))
    c1 = min(1.0, max(-1.0, c1))
    s0 = math.sqrt(1.0 - c0 * c0)
    s1 = math.sqrt(1.0 - c1 * c1)
    g = math.atan2(s0 * c1 + c0 * s1, c0 * c1 - s0 * s1)
    return g + 2.0 * math.pi if g < 0.0 else g


@njit(**_JIT)
def spherical_rectangle_angles(x0, y0, z0, x1, y1):
    """(S, k, b0, b1) of the rectangle [x0, x1] x [y0, y1] at height z0 < 0 seen
    from the origin: its solid angle S, and the constants the sampling needs
    (k = 2 pi - g2 - g3, b0 = n0.z, b1 = n2.z).  S = 0 when z0 = 0 (the origin
    in the rectangle's plane: nothing to sample there)."""
    if not z0 < 0.0:
        return 0.0, 0.0, 0.0, 0.0
    l0 = _norm2(z0, y0)
    l1 = _norm2(z0, x1)
    l2 = _norm2(z0, y1)
    l3 = _norm2(z0, x0)
    # n0 = (0, z0, -y0) / l0, n1 = (-z0, 0, x1) / l1, n2 = (0, -z0, y1) / l2, n3 = (z0, 0, -x0) / l3;
    # g_i = acos(-n_i . n_(i+1)).
    g01 = _angle_sum((y0 * x1) / (l0 * l1), -(x1 * y1) / (l1 * l2))
    g23 = _angle_sum((x0 * y1) / (l2 * l3), -(x0 * y0) / (l3 * l0))
    k = 2.0 * math.pi - g23
    area = g01 - k
    return max(area, 0.0), k, -y0 / l0, y1 / l2


@njit(**_JIT)
def sample_spherical_rectangle(frame, angles, o, u, v):
    """A point of the rectangle whose direction from o is uniformly distributed
    in the solid angle S it subtends (density 1 / S; Ureña et al. 2013,
    Algorithm 1).  ``frame``: :func:`rectangle_frame`, ``angles``:
    :func:`spherical_rectangle_angles`.  Returns (point, ok)."""
    x, y, z, x0, y0, z0, x1, y1 = frame
    area, k, b0, b1 = angles
    if not area > 0.0:
        return o, False
    # x of the sample: the sub-rectangle [x0, xu] subtends u S.
    au = u * area + k
    sin_au = math.sin(au)
    if sin_au == 0.0:
        return o, False
    fu = (math.cos(au) * b0 - b1) / sin_au
    cu = 1.0 / math.sqrt(fu * fu + b0 * b0)
    if not fu > 0.0:
        cu = -cu
    cu = min(1.0, max(-1.0, cu))
    den = 1.0 - cu * cu
    if den > 0.0:
        xu = -(cu * z0) / math.sqrt(den)
    else:
        xu = x1 if cu > 0.0 else x0            # the limit of the line above (z0 < 0)
    xu = min(x1, max(x0, xu))
    # y of the sample: uniform in h = cos of the angle to the y axis along that column.
    dd = _norm2(xu, z0)
    h0 = y0 / _norm2(dd, y0)
    h1 = y1 / _norm2(dd, y1)
    hv = h0 + v * (h1 - h0)
    hv2 = hv * hv
    yv = hv * dd / math.sqrt(1.0 - hv2) if hv2 < 1.0 - 1e-12 else y1
    yv = min(y1, max(y0, yv))
    q = (o[0] + xu * x[0] + yv * y[0] + z0 * z[0],
         o[1] + xu * x[1] + yv * y[1] + z0 * z[1],
         o[2] + xu * x[2] + yv * y[2] + z0 * z[2])
    return q, True
