"""Spherical triangles: the solid angle a triangle subtends at a point, its
uniform sampling, and the projected solid angle (irradiance) of a uniformly
emitting triangle.

* Solid angle: Van Oosterom & Strackee (1983), tan(Omega / 2) =
  |a . (b x c)| / (1 + a.b + b.c + c.a) for the unit directions a, b, c to the
  vertices, evaluated with atan2 so that Omega > pi needs no special case.
* Sampling: Arvo (1995), "Stratified sampling of spherical triangles": the first
  number picks the sub-triangle (a, b, c') of area u0 * Omega, whose vertex c'
  lies on the arc a -> c; the second a point on the arc b -> c' so that the
  density is uniform (pdf 1 / Omega).  Same construction as pbrt-v4 §6.5.4
  (SampleSphericalTriangle); here 1 - c'.b is taken as |c' - b|^2 / 2, free of
  cancellation for small triangles, and sin(alpha) from the triple product.
* Projected solid angle: Lambert's formula for a polygon, Phi = 1/2 sum over
  the edges of theta_e (n . g_e), g_e the unit normal of the edge's great
  circle, exact for a polygon wholly above the tangent plane of n; the
  irradiance of a uniformly emitting polygon of radiance L is E = L Phi.
"""
import math

from numba import njit

_JIT = dict(cache=True, nogil=True, inline="always")


@njit(**_JIT)
def _unit(x, y, z):
    n = math.sqrt(x * x + y * y + z * z)
    if not n > 0.0:
        return (0.0, 0.0, 0.0), 0.0
    return (x / n, y / n, z / n), n


@njit(**_JIT)
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(**_JIT)
def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(**_JIT)
def triangle_directions(tri_v, t, p):
    """Unit directions from p to the three vertices of triangle t; ok is False
    when p coincides with a vertex."""
    a, la = _unit(tri_v[t, 0] - p[0], tri_v[t, 1] - p[1], tri_v[t, 2] - p[2])
    b, lb = _unit(tri_v[t, 3] - p[0], tri_v[t, 4] - p[1], tri_v[t, 5] - p[2])
    c, lc = _unit(tri_v[t, 6] - p[0], tri_v[t, 7] - p[1], tri_v[t, 8] - p[2])
    return a, b, c, la > 0.0 and lb > 0.0 and lc > 0.0


@njit(**_JIT)
def spherical_triangle_area(a, b, c):
    """Solid angle of the spherical triangle of unit vectors a, b, c (Van Oosterom & Strackee 1983)."""
    det = abs(_dot(a, _cross(b, c)))
    return 2.0 * math.atan2(det, 1.0 + _dot(a, b) + _dot(b, c) + _dot(c, a))


@njit(**_JIT)
def sample_spherical_triangle(a, b, c, area, u0, u1):
    """A direction uniformly distributed (density 1 / area) on the spherical
    triangle a, b, c of solid angle ``area`` (Arvo 1995).  Returns (w, ok)."""
    zero = (0.0, 0.0, 0.0)
    n_ab = _cross(a, b)
    n_ac = _cross(a, c)
    l_ab = math.sqrt(_dot(n_ab, n_ab))
    l_ac = math.sqrt(_dot(n_ac, n_ac))
    if not (l_ab > 0.0 and l_ac > 0.0 and area > 0.0):
        return zero, False
    # The angle alpha at vertex a, between the great circles a-b and a-c.
    cos_alpha = _dot(n_ab, n_ac) / (l_ab * l_ac)
    sin_alpha = abs(_dot(a, _cross(b, c))) / (l_ab * l_ac)
    # Sub-triangle of area A' = u0 * area: phi = A' - alpha.
    ap = u0 * area
    s = math.sin(ap) * cos_alpha - math.cos(ap) * sin_alpha
    t = math.cos(ap) * cos_alpha + math.sin(ap) * sin_alpha
    uu = t - cos_alpha
    vv = s + sin_alpha * _dot(a, b)
    den = (vv * s + uu * t) * sin_alpha
    if den == 0.0:
        return zero, False
    q = ((vv * t - uu * s) * cos_alpha - vv) / den
    q = min(1.0, max(-1.0, q))
    # c' = q a + sqrt(1 - q^2) (unit part of c orthogonal to a)
    ca = _dot(c, a)
    e, le = _unit(c[0] - ca * a[0], c[1] - ca * a[1], c[2] - ca * a[2])
    if not le > 0.0:
        return zero, False
    sq = math.sqrt(max(0.0, 1.0 - q * q))
    cp = (q * a[0] + sq * e[0], q * a[1] + sq * e[1], q * a[2] + sq * e[2])
    # A point on the arc b -> c': 1 - cos(theta) = u1 (1 - c'.b), the latter as |c' - b|^2 / 2.
    dx = cp[0] - b[0]
    dy = cp[1] - b[1]
    dz = cp[2] - b[2]
    h = u1 * 0.5 * (dx * dx + dy * dy + dz * dz)
    z = 1.0 - h
    sz = math.sqrt(max(0.0, h * (2.0 - h)))
    cb = _dot(cp, b)
    f, lf = _unit(cp[0] - cb * b[0], cp[1] - cb * b[1], cp[2] - cb * b[2])
    if not lf > 0.0:
        return zero, False
    w, lw = _unit(z * b[0] + sz * f[0], z * b[1] + sz * f[1], z * b[2] + sz * f[2])
    return w, lw > 0.0


@njit(**_JIT)
def _edge_term(a, b, n):
    """theta (n . g) for the great-circle arc a -> b (g the unit normal of a x b)."""
    g = _cross(a, b)
    lg = math.sqrt(_dot(g, g))
    if not lg > 0.0:
        return 0.0
    theta = math.atan2(lg, _dot(a, b))
    return theta * _dot(g, n) / lg


@njit(**_JIT)
def projected_solid_angle(a, b, c, n):
    """Lambert's formula: the cosine-weighted solid angle (about unit n) of the
    spherical triangle a, b, c, exact when the triangle lies wholly above the
    plane normal to n; either winding."""
    s = _edge_term(a, b, n) + _edge_term(b, c, n) + _edge_term(c, a, n)
    return 0.5 * abs(s)
