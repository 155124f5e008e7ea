"""Watertight ray–triangle intersection (Woop, Benthin, Wald, "Watertight
Ray/Triangle Intersection", JCGT 2(1), 2013; pbrt-v4 §6.5.3), in float64.

A ray is prepared once (`prepare_ray`): the axis kz of largest |d| becomes the
ray's z, and the shear (sx, sy, sz) maps the ray onto +z.  Edge functions are
then evaluated in that space, so a ray through a shared edge or vertex hits at
least one of the triangles sharing it: no cracks between triangles.
"""
from numba import njit

_JIT = dict(cache=True, nogil=True, inline="always")


@njit(**_JIT)
def prepare_ray(o, d):
    """Per-ray constants: the axis permutation (kx, ky, kz), the shear (sx, sy,
    sz) and the permuted origin (ox, oy, oz), as scalars (runtime indexing of a
    tuple is slow in Numba, so it happens once per ray)."""
    ax, ay, az = abs(d[0]), abs(d[1]), abs(d[2])
    if ax > ay and ax > az:
        kz = 0
    elif ay > az:
        kz = 1
    else:
        kz = 2
    kx = kz + 1 if kz < 2 else 0
    ky = kx + 1 if kx < 2 else 0
    if d[kz] < 0.0:
        kx, ky = ky, kx
    sz = 1.0 / d[kz]
    return kx, ky, kz, d[kx] * sz, d[ky] * sz, sz, o[kx], o[ky], o[kz]


@njit(**_JIT)
def intersect_triangle(tri_v, i, kx, ky, kz, sx, sy, sz, ox, oy, oz, t_max):
    """Intersect the prepared ray with triangle ``i`` of ``tri_v`` (T, 9).

    Returns (t, b0, b1, b2) with t > 0 and t < t_max, or t = -1.0 for a miss.
    b are the barycentric weights of vertices 0, 1, 2."""
    return _woop(tri_v[i, kx] - ox, tri_v[i, ky] - oy, tri_v[i, kz] - oz,
                 tri_v[i, 3 + kx] - ox, tri_v[i, 3 + ky] - oy, tri_v[i, 3 + kz] - oz,
                 tri_v[i, 6 + kx] - ox, tri_v[i, 6 + ky] - oy, tri_v[i, 6 + kz] - oz, sx, sy, sz, t_max)


@njit(**_JIT)
def _lerp(a, b, s):
    """a + s (b - a): exactly a at s = 0 and exactly a where b == a."""
    return a + s * (b - a)


@njit(**_JIT)
def intersect_moving_triangle(tri_v, tri_v1, s, i, kx, ky, kz, sx, sy, sz, ox, oy, oz, t_max):
    """As :func:`intersect_triangle` for triangle ``i`` at the fraction ``s`` of
    the shutter: its corners linearly interpolated between ``tri_v`` (open) and
    ``tri_v1`` (close), as Cycles interpolates deformation motion."""
    return _woop(_lerp(tri_v[i, kx], tri_v1[i, kx], s) - ox, _lerp(tri_v[i, ky], tri_v1[i, ky], s) - oy,
                 _lerp(tri_v[i, kz], tri_v1[i, kz], s) - oz,
                 _lerp(tri_v[i, 3 + kx], tri_v1[i, 3 + kx], s) - ox, _lerp(tri_v[i, 3 + ky], tri_v1[i, 3 + ky], s) - oy,
                 _lerp(tri_v[i, 3 + kz], tri_v1[i, 3 + kz], s) - oz,
                 _lerp(tri_v[i, 6 + kx], tri_v1[i, 6 + kx], s) - ox, _lerp(tri_v[i, 6 + ky], tri_v1[i, 6 + ky], s) - oy,
                 _lerp(tri_v[i, 6 + kz], tri_v1[i, 6 + kz], s) - oz, sx, sy, sz, t_max)


@njit(**_JIT)
def _woop(a0, a1, a2, b0_, b1_, b2_, c0, c1, c2, sx, sy, sz, t_max):
    """The watertight test of the triangle with corners a, b, c relative to the
    ray origin, in the ray's permuted axes: (t, b0, b1, b2) or t = -1.0."""
    ax = a0 - sx * a2
    ay = a1 - sy * a2
    bx = b0_ - sx * b2_
    by = b1_ - sy * b2_
    cx = c0 - sx * c2
    cy = c1 - sy * c2
    e0 = bx * cy - by * cx   # weight of vertex 0
    e1 = cx * ay - cy * ax   # weight of vertex 1
    e2 = ax * by - ay * bx   # weight of vertex 2
    if (e0 < 0.0 or e1 < 0.0 or e2 < 0.0) and (e0 > 0.0 or e1 > 0.0 or e2 > 0.0):
        return -1.0, 0.0, 0.0, 0.0
    det = e0 + e1 + e2
    if det == 0.0:
        return -1.0, 0.0, 0.0, 0.0
    t_scaled = e0 * (sz * a2) + e1 * (sz * b2_) + e2 * (sz * c2)
    if det < 0.0 and (t_scaled >= 0.0 or t_scaled < t_max * det):
        return -1.0, 0.0, 0.0, 0.0
    if det > 0.0 and (t_scaled <= 0.0 or t_scaled > t_max * det):
        return -1.0, 0.0, 0.0, 0.0
    inv = 1.0 / det
    return t_scaled * inv, e0 * inv, e1 * inv, e2 * inv
