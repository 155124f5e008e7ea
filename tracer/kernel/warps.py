"""Warps from [0,1)^2 to directions and points by the transformation method
(CDF inversion).  pbrt-v4 §A.5 (sampling functions)."""
import math

from numba import njit

from .trig import sin_cos_2pi

_JIT = dict(cache=True, nogil=True, inline="always")
INV_PI = 1.0 / math.pi


@njit(**_JIT)
def sample_uniform_disk_concentric(u0, u1):
    """Shirley–Chiu concentric map of the square onto the unit disk (pbrt-v4 §A.5.1)."""
    ox = 2.0 * u0 - 1.0
    oy = 2.0 * u1 - 1.0
    if ox == 0.0 and oy == 0.0:
        return 0.0, 0.0
    if abs(ox) > abs(oy):
        r = ox
        theta = (math.pi / 4.0) * (oy / ox)
    else:
        r = oy
        theta = math.pi / 2.0 - (math.pi / 4.0) * (ox / oy)
    return r * math.cos(theta), r * math.sin(theta)


@njit(**_JIT)
def sample_cosine_hemisphere(u0, u1):
    """Cosine-weighted direction about +z (Malley's method: polar map onto the disk
    then project up).  Returns the local direction; pdf = cos(theta) / pi.

    The polar map (r = sqrt(u0), phi = 2 pi u1) is used rather than the concentric
    one because it is monotone in u0: z = sqrt(1 - u0) is exactly 0 only for
    u0 = 1, which a sampler never returns."""
    r = math.sqrt(u0)
    sin_phi, cos_phi = sin_cos_2pi(u1)
    z = math.sqrt(max(0.0, 1.0 - u0))
    return (r * cos_phi, r * sin_phi, z)


@njit(**_JIT)
def sample_uniform_cone(u0, u1, one_minus_cos):
    """Uniform direction in the cone about +z with 1 - cos(theta) <= ``one_minus_cos``
    (pbrt-v4 §A.5.4, written in 1 - cos so that narrow cones lose nothing to
    cancellation: 1 - cos = 2 sin^2(theta / 2) is exact to rounding for any
    angle, where cos(theta) rounds to 1 below 1e-8 rad).
    pdf = 1 / (2 pi one_minus_cos)."""
    v = u0 * one_minus_cos                       # 1 - cos(theta)
    cos_t = 1.0 - v
    sin_t = math.sqrt(max(0.0, v * (2.0 - v)))   # sin^2 = (1 - cos)(1 + cos)
    sin_phi, cos_phi = sin_cos_2pi(u1)
    return (sin_t * cos_phi, sin_t * sin_phi, cos_t)


def cone_one_minus_cos(half_angle):
    """1 - cos(half_angle) = 2 sin^2(half_angle / 2), without cancellation; the
    cone's solid angle is 2 pi times it."""
    s = math.sin(0.5 * half_angle)
    return 2.0 * s * s


@njit(**_JIT)
def sample_uniform_triangle(u0, u1):
    """Barycentrics (b0, b1, b2) uniform over a triangle (pbrt-v4 §6.5.4, the
    square-to-triangle map of Heitz 2019 that keeps stratification)."""
    if u0 < u1:
        b0 = u0 / 2.0
        b1 = u1 - b0
    else:
        b1 = u1 / 2.0
        b0 = u0 - b1
    return b0, b1, 1.0 - b0 - b1
