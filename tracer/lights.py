"""Light sampling for next-event estimation and the pdfs MIS needs.

One table holds every light: emissive triangles (uniform area sampling,
converted to solid angle), point and spot lights (delta positions; spot falloff
is Cycles' smoothstep over the outer ``blend`` part of the cone; with a radius,
Cycles' *Soft Falloff* light: a disk centred at the light that always faces the
shaded point, sampled uniformly by area -- Cycles' ``point_light_sample`` for
non-sphere lights -- and hit by rays as a disk facing their origin), and
directional lights (delta direction, or a uniformly sampled cone for a sun of
non-zero angular diameter, described by 1 - cos of its half angle so that a
narrow sun's solid angle has no cancellation; a sun becomes a delta light only
where its disk cannot be represented, with the same irradiance).  A light is
chosen with probability proportional to an estimate of its power (``L_PMF``),
by inverting the CDF with one number.
"""
import math

from numba import njit

from .warps import sample_uniform_cone, sample_uniform_disk_concentric, sample_uniform_triangle
from .frame import orthonormal_basis, to_world

LIGHT_TRIANGLE, LIGHT_POINT, LIGHT_SPOT, LIGHT_SUN = 0, 1, 2, 3
# Columns of the light table.
L_TYPE, L_TRI, L_RGB, L_POS, L_DIR, L_COS_MAX, L_SMOOTH, L_AREA, L_TWO_SIDED, L_PMF = 0, 1, 2, 5, 8, 11, 12, 13, 14, 15
L_RADIUS, L_CAMERA_VISIBLE = 16, 17
# A sun's cone: 1 - cos(half angle), stored without cancellation (warps.cone_one_minus_cos);
# 0 for a delta sun.
L_SUN_OMC = 18
N_LIGHT_COLS = 19

_JIT = dict(cache=True, nogil=True, inline="always")


@njit(**_JIT)
def choose_light(cdf, u):
    """Index l with cdf[l] <= u < cdf[l + 1]; zero-probability entries are never chosen."""
    lo = 0
    hi = cdf.shape[0] - 2
    while lo < hi:
        mid = (lo + hi) // 2
        if cdf[mid + 1] <= u:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(**_JIT)
def spot_falloff(lights, l, cos_axis):
    cos_outer = lights[l, L_COS_MAX]
    if cos_axis <= cos_outer:
        return 0.0
    smooth = lights[l, L_SMOOTH]
    t = cos_axis - cos_outer
    if smooth > 0.0 and t < smooth:
        x = t / smooth
        return x * x * (3.0 - 2.0 * x)
    return 1.0


@njit(**_JIT)
def sample_light(lights, l, tri_v, tri_ng, p, u0, u1):
    """Sample light l as seen from point p.

    Returns (wi, dist, radiance-or-intensity factor (rgb), pdf in solid angle
    including the selection probability, delta, valid).  For delta lights the
    returned "pdf" is the selection probability and the factor already contains
    the 1/r^2 falloff."""
    ltype = lights[l, L_TYPE]
    pmf = lights[l, L_PMF]
    zero = (0.0, 0.0, 0.0)
    if ltype == LIGHT_TRIANGLE:
        t = int(lights[l, L_TRI])
        b0, b1, b2 = sample_uniform_triangle(u0, u1)
        q = (b0 * tri_v[t, 0] + b1 * tri_v[t, 3] + b2 * tri_v[t, 6],
             b0 * tri_v[t, 1] + b1 * tri_v[t, 4] + b2 * tri_v[t, 7],
             b0 * tri_v[t, 2] + b1 * tri_v[t, 5] + b2 * tri_v[t, 8])
        dx = q[0] - p[0]
        dy = q[1] - p[1]
        dz = q[2] - p[2]
        d2 = dx * dx + dy * dy + dz * dz
        if not d2 > 0.0:
            return zero, 0.0, zero, 0.0, False, False
        dist = math.sqrt(d2)
        wi = (dx / dist, dy / dist, dz / dist)
        cos_l = -(wi[0] * tri_ng[t, 0] + wi[1] * tri_ng[t, 1] + wi[2] * tri_ng[t, 2])
        if lights[l, L_TWO_SIDED] != 0.0:
            cos_l = abs(cos_l)
        if cos_l <= 0.0:
            return wi, dist, zero, 0.0, False, False
        pdf = pmf * d2 / (cos_l * lights[l, L_AREA])
        return wi, dist, (lights[l, L_RGB], lights[l, L_RGB + 1], lights[l, L_RGB + 2]), pdf, False, True
    if ltype == LIGHT_SUN:
        axis = (lights[l, L_DIR], lights[l, L_DIR + 1], lights[l, L_DIR + 2])
        rgb = (lights[l, L_RGB], lights[l, L_RGB + 1], lights[l, L_RGB + 2])
        omc = lights[l, L_SUN_OMC]
        if omc <= 0.0:
            return axis, math.inf, rgb, pmf, True, True
        s, tt = orthonormal_basis(axis)
        wi = to_world(sample_uniform_cone(u0, u1, omc), s, tt, axis)
        return wi, math.inf, rgb, sun_pdf(lights, l), False, True
    # point or spot
    radius = lights[l, L_RADIUS]
    dx = lights[l, L_POS] - p[0]
    dy = lights[l, L_POS + 1] - p[1]
    dz = lights[l, L_POS + 2] - p[2]
    d2 = dx * dx + dy * dy + dz * dz
    if not d2 > 0.0:
        return zero, 0.0, zero, 0.0, True, False
    dist = math.sqrt(d2)
    if radius > 0.0:
        # A point of the disk facing p: n points from the light's centre towards p.
        n = (-dx / dist, -dy / dist, -dz / dist)
        s, tt = orthonormal_basis(n)
        ux, uy = sample_uniform_disk_concentric(u0, u1)
        qx = dx + radius * (ux * s[0] + uy * tt[0])
        qy = dy + radius * (ux * s[1] + uy * tt[1])
        qz = dz + radius * (ux * s[2] + uy * tt[2])
        q2 = qx * qx + qy * qy + qz * qz
        ql = math.sqrt(q2)
        wi = (qx / ql, qy / ql, qz / ql)
        cos_d = -(wi[0] * n[0] + wi[1] * n[1] + wi[2] * n[2])
        if not cos_d > 0.0:
            return wi, ql, zero, 0.0, False, False
        k = disk_light_falloff(lights, l, wi)
        if k <= 0.0:
            return wi, ql, zero, 0.0, False, False
        k /= math.pi * radius * radius
        pdf = pmf * q2 / (math.pi * radius * radius * cos_d)
        return wi, ql, (lights[l, L_RGB] * k, lights[l, L_RGB + 1] * k, lights[l, L_RGB + 2] * k), pdf, False, True
    wi = (dx / dist, dy / dist, dz / dist)
    k = 1.0 / d2
    if ltype == LIGHT_SPOT:
        cos_axis = -(wi[0] * lights[l, L_DIR] + wi[1] * lights[l, L_DIR + 1] + wi[2] * lights[l, L_DIR + 2])
        k *= spot_falloff(lights, l, cos_axis)
        if k <= 0.0:
            return wi, dist, zero, 0.0, True, False
    return wi, dist, (lights[l, L_RGB] * k, lights[l, L_RGB + 1] * k, lights[l, L_RGB + 2] * k), pmf, True, True


@njit(**_JIT)
def triangle_light_pdf(lights, l, cos_l, d2):
    """Solid-angle pdf (with selection) that NEE gives a point of light triangle l."""
    if cos_l <= 0.0:
        return 0.0
    return lights[l, L_PMF] * d2 / (cos_l * lights[l, L_AREA])


@njit(**_JIT)
def sun_pdf(lights, l):
    """Solid-angle pdf (with selection) of a direction in the cone of sun l (not a delta sun)."""
    return lights[l, L_PMF] / (2.0 * math.pi * lights[l, L_SUN_OMC])


@njit(**_JIT)
def in_sun_cone(lights, l, d):
    """Whether the unit direction d lies in the cone of sun l: |d - axis|^2 =
    2 (1 - cos) <= 2 omc, a chord test that stays accurate for narrow cones
    (d . axis >= cos_max rounds to an empty or a wrong cone below 1e-8 rad)."""
    ex = d[0] - lights[l, L_DIR]
    ey = d[1] - lights[l, L_DIR + 1]
    ez = d[2] - lights[l, L_DIR + 2]
    return ex * ex + ey * ey + ez * ez <= 2.0 * lights[l, L_SUN_OMC]


@njit(**_JIT)
def disk_light_falloff(lights, l, wi):
    """Spot cone factor (1 for a point light) towards a point that sees the light in direction wi."""
    if lights[l, L_TYPE] != LIGHT_SPOT:
        return 1.0
    cos_axis = -(wi[0] * lights[l, L_DIR] + wi[1] * lights[l, L_DIR + 1] + wi[2] * lights[l, L_DIR + 2])
    return spot_falloff(lights, l, cos_axis)


@njit(**_JIT)
def disk_light_hit(lights, l, o, d, t_max):
    """Where the ray o + t d (t < t_max) meets the disk of point/spot light l
    (radius > 0) facing the ray's origin.  Returns (t, cos at the disk); t < 0: a miss."""
    cx = lights[l, L_POS] - o[0]
    cy = lights[l, L_POS + 1] - o[1]
    cz = lights[l, L_POS + 2] - o[2]
    dc = math.sqrt(cx * cx + cy * cy + cz * cz)
    if not dc > 0.0:
        return -1.0, 0.0
    cos_d = (d[0] * cx + d[1] * cy + d[2] * cz) / dc      # the disk's normal is -c / dc
    if not cos_d > 0.0:
        return -1.0, 0.0
    t = dc / cos_d
    if not t < t_max:
        return -1.0, 0.0
    hx = d[0] * t - cx
    hy = d[1] * t - cy
    hz = d[2] * t - cz
    r = lights[l, L_RADIUS]
    if hx * hx + hy * hy + hz * hz > r * r:
        return -1.0, 0.0
    return t, cos_d


@njit(**_JIT)
def disk_light_pdf(lights, l, cos_d, t):
    """Solid-angle pdf (with selection) that NEE gives a point of disk light l at distance t."""
    r = lights[l, L_RADIUS]
    return lights[l, L_PMF] * t * t / (math.pi * r * r * cos_d)


@njit(**_JIT)
def hittable_light_emission(lights, l, o, d, t_max, escaped):
    """What a ray o + t d (t < t_max) receives from hittable light l -- a sun of
    non-zero angle (only for a ray that ``escaped`` the scene) or a point/spot
    light with a radius.  Returns (k, pdf): radiance = the light's RGB * k (0: not
    hit) and the solid-angle pdf NEE gives that direction (for MIS)."""
    if lights[l, L_TYPE] == LIGHT_SUN:
        if escaped and in_sun_cone(lights, l, d):
            return 1.0, sun_pdf(lights, l)
        return 0.0, 0.0
    th, cos_d = disk_light_hit(lights, l, o, d, t_max)
    if not th > 0.0:
        return 0.0, 0.0
    r = lights[l, L_RADIUS]
    return disk_light_falloff(lights, l, d) / (math.pi * r * r), disk_light_pdf(lights, l, cos_d, th)
