"""Light sampling for next-event estimation and the pdfs MIS needs.

One table holds every light: emissive triangles (sampled uniformly in the solid
angle they subtend -- spherical triangles, Arvo 1995, :mod:`tracer.geometry.spherical` --
where ``use_solid_angle`` says so, else uniformly by area, converted to solid
angle; the pdf therefore depends on the shading point, and MIS asks the same
rule at the point a BSDF ray left), emissive rectangles (two triangles of one
emitter that form a rectangle, merged by :mod:`tracer.kernel.scene_arrays`: sampled
uniformly in solid angle -- spherical rectangles, Ureña et al. 2013,
:mod:`tracer.geometry.spherical_rectangle` -- under the same rule, else by area),
point and spot lights (delta positions; spot falloff
is Cycles' smoothstep over the outer ``blend`` part of the cone; with a radius,
Cycles' *Soft Falloff* light: a disk centred at the light that always faces the
shaded point, sampled uniformly by area -- Cycles' ``point_light_sample`` for
non-sphere lights -- and hit by rays as a disk facing their origin), and
directional lights (delta direction, or a uniformly sampled cone for a sun of
non-zero angular diameter, described by 1 - cos of its half angle so that a
narrow sun's solid angle has no cancellation; a sun becomes a delta light only
where its disk cannot be represented, with the same irradiance).  A light is
chosen by inverting a CDF with one number: with 2 to
scene_arrays.LOCAL_SELECTION_MAX_LIGHTS lights in proportion to
``light_importance`` at the shading point (its unshadowed irradiance on a
diffuse surface there, 0 only where NEE cannot receive anything from it), with
more lights in proportion to an estimate of its power (``L_PMF``).
"""
import math

from numba import njit

from .warps import sample_uniform_cone, sample_uniform_disk_concentric, sample_uniform_triangle
from .frame import orthonormal_basis, to_world
from ..geometry.spherical import (projected_solid_angle, sample_spherical_triangle, spherical_triangle_area,
                                  triangle_directions)
from ..geometry.spherical_rectangle import rectangle_frame, sample_spherical_rectangle, spherical_rectangle_angles

LIGHT_TRIANGLE, LIGHT_POINT, LIGHT_SPOT, LIGHT_SUN, LIGHT_RECT = 0, 1, 2, 3, 4
# Columns of the light table.
L_TYPE, L_TRI, L_RGB, L_POS, L_DIR, L_COS_MAX, L_SMOOTH, L_AREA, L_TWO_SIDED, L_PMF = 0, 1, 2, 5, 8, 11, 12, 13, 14, 15
L_RADIUS, L_CAMERA_VISIBLE = 16, 17
# A sun's cone: 1 - cos(half angle), stored without cancellation (warps.cone_one_minus_cos);
# 0 for a delta sun.
L_SUN_OMC = 18
# L_SOLID_ANGLE: 1 = a triangle light is sampled by solid angle where the rule
# ``use_solid_angle`` allows it, 0 = always by area.  L_SEL_LUM: the luminance the
# per-point selection estimate multiplies (radiance of an emitter, intensity of a
# point/spot light, irradiance of a sun).  L_LOCAL_SEL: 1 = the table's lights are
# chosen in proportion to ``light_importance`` at the shading point (same value in
# every row), 0 = by the power pmf L_PMF.
L_SOLID_ANGLE, L_SEL_LUM, L_LOCAL_SEL = 19, 20, 21
# A rectangle light: corner L_POS, unit edge directions L_DIR (x) and L_EDGE_Y (y,
# orthogonal to x), unit normal L_RECT_Z = x cross y, edge lengths L_LEN (x, y);
# L_TRI and L_TRI2 its two triangles (L_TRI: the one whose normal and ray offset the
# shadow ray uses, the larger offset of the two), L_AREA = the product of the lengths.
L_EDGE_Y, L_TRI2, L_RECT_Z, L_LEN = 22, 25, 26, 29
# L_SA_MIN: a triangle or rectangle light is sampled by solid angle only where the
# squared distances from the shading point to its points differ by at least this
# factor (``_solid_angle_candidate``; set by :mod:`tracer.kernel.scene_arrays`).
L_SA_MIN = 31
N_LIGHT_COLS = 32

# Solid-angle sampling of a triangle light (spherical triangle) is used where the
# triangle subtends between these solid angles at the shading point, area sampling
# elsewhere: below, area sampling is as good (d^2 / cos is nearly constant over a
# small far triangle) and cheaper; near 2 pi the point almost touches the plane of
# the triangle and Arvo's construction loses precision.  pbrt-v4 uses the same
# bounds (§6.5.4, Triangle::Sample: 3e-4 and 6.22).
SOLID_ANGLE_MIN, SOLID_ANGLE_MAX = 3e-4, 6.22

_JIT = dict(cache=True, nogil=True, inline="always")
# The larger entry points are compiled once and called (not inlined at every call site:
# each copy is compiled again, and the render kernel calls them from several steps);
# without reference counting, like intersect_bvh (they allocate nothing).
_CALL = dict(cache=True, nogil=True, _nrt=False)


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
def use_solid_angle(lights, l, omega):
    """The one rule: whether triangle light l, subtending ``omega`` at the shading
    point, is sampled by solid angle (else by area).  NEE and the MIS weight of a
    BSDF ray that hits the light both ask it, so their pdfs agree."""
    return lights[l, L_SOLID_ANGLE] != 0.0 and SOLID_ANGLE_MIN <= omega <= SOLID_ANGLE_MAX


@njit(**_JIT)
def _triangle_distance_spread(tri_v, tri_ng, t, p):
    """An upper bound of d_max^2 / d_min^2 over triangle t seen from p: the
    farthest vertex over the distance to the triangle's plane."""
    far = 0.0
    for k in range(3):
        dx = tri_v[t, 3 * k] - p[0]
        dy = tri_v[t, 3 * k + 1] - p[1]
        dz = tri_v[t, 3 * k + 2] - p[2]
        far = max(far, dx * dx + dy * dy + dz * dz)
    h = ((tri_v[t, 0] - p[0]) * tri_ng[t, 0] + (tri_v[t, 1] - p[1]) * tri_ng[t, 1]
         + (tri_v[t, 2] - p[2]) * tri_ng[t, 2])
    return far / (h * h) if h != 0.0 else math.inf


@njit(**_JIT)
def _rect_distance_spread(frame):
    """d_max^2 / d_min^2 over the rectangle of ``frame`` (rectangle_frame): its
    farthest corner over its nearest point."""
    _x, _y, _z, x0, y0, z0, x1, y1 = frame
    cx = min(x1, max(x0, 0.0))
    cy = min(y1, max(y0, 0.0))
    near = cx * cx + cy * cy + z0 * z0
    far = max(x0 * x0, x1 * x1) + max(y0 * y0, y1 * y1) + z0 * z0
    return far / near if near > 0.0 else math.inf


@njit(**_JIT)
def _solid_angle_candidate(lights, l, spread):
    """Whether the exact solid angle of light l (which allows solid-angle
    sampling, L_SOLID_ANGLE) is computed at a point from which the squared
    distances to the light's points differ by the factor ``spread`` (at most):
    area sampling's 1 / pdf there is d^2 / |cos| = d^3 / h (h: the height above
    the light's plane), which varies by spread^(3/2) over the light; where that
    is below L_SA_MIN^(3/2) (a far light) area sampling is about as good at a
    fraction of the cost (L_SA_MIN, set by :mod:`tracer.kernel.scene_arrays`; 0: always
    a candidate)."""
    return spread >= lights[l, L_SA_MIN]


@njit(**_JIT)
def _triangle_solid_angle(lights, l, tri_v, tri_ng, p):
    """Unit directions from p to the vertices of triangle light l and its solid
    angle there (0, not computed, where area sampling is used:
    ``_solid_angle_candidate``)."""
    if lights[l, L_SOLID_ANGLE] == 0.0 or not _solid_angle_candidate(
            lights, l, _triangle_distance_spread(tri_v, tri_ng, int(lights[l, L_TRI]), p)):
        zero = (0.0, 0.0, 0.0)
        return zero, zero, zero, 0.0
    a, b, c, ok = triangle_directions(tri_v, int(lights[l, L_TRI]), p)
    if not ok:
        return a, b, c, 0.0
    return a, b, c, spherical_triangle_area(a, b, c)


@njit(**_JIT)
def _emitter_sample(lights, l, wi, dist, cos_l, pdf):
    """NEE's result for a point of emitter l (a triangle or a rectangle light)
    in direction wi at distance dist, where cos_l is the cosine at the light
    (> 0 on its front side) and ``pdf`` the solid-angle pdf: invalid behind a
    one-sided emitter."""
    if lights[l, L_TWO_SIDED] != 0.0:
        cos_l = abs(cos_l)
    if cos_l <= 0.0:
        return wi, dist, (0.0, 0.0, 0.0), 0.0, False, False
    return wi, dist, (lights[l, L_RGB], lights[l, L_RGB + 1], lights[l, L_RGB + 2]), pdf, False, True


@njit(**_JIT)
def _emitter_point(lights, l, ng, p, q, pmf, omega):
    """NEE's result for the sampled point q (normal ng) of emitter l seen from p,
    chosen with probability pmf: sampled uniformly in the solid angle omega
    (pdf pmf / omega), or, for omega = 0, uniformly by area (pdf
    pmf d^2 / (|cos| area))."""
    zero = (0.0, 0.0, 0.0)
    dx = q[0] - p[0]
    dy = q[1] - p[1]
    dz = q[2] - p[2]
    d2 = dx * dx + dy * dy + dz * dz
    if not d2 > 0.0:
        return zero, 0.0, zero, 0.0, False, False
    dist = math.sqrt(d2)
    wi = (dx / dist, dy / dist, dz / dist)
    cos_l = -(wi[0] * ng[0] + wi[1] * ng[1] + wi[2] * ng[2])
    if omega > 0.0:
        pdf = pmf / omega
    else:
        pdf = pmf * d2 / (abs(cos_l) * lights[l, L_AREA]) if cos_l != 0.0 else 0.0
    return _emitter_sample(lights, l, wi, dist, cos_l, pdf)


@njit(**_JIT)
def _sample_triangle_light(lights, l, tri_v, tri_ng, p, u0, u1, pmf):
    zero = (0.0, 0.0, 0.0)
    t = int(lights[l, L_TRI])
    ng = (tri_ng[t, 0], tri_ng[t, 1], tri_ng[t, 2])
    a, b, c, omega = _triangle_solid_angle(lights, l, tri_v, tri_ng, p)
    if use_solid_angle(lights, l, omega):
        # Spherical triangle (Arvo 1995); the distance from the ray's meeting with the plane.
        wi, ok = sample_spherical_triangle(a, b, c, omega, u0, u1)
        dn = wi[0] * ng[0] + wi[1] * ng[1] + wi[2] * ng[2]
        if not ok or dn == 0.0:
            return wi, 0.0, zero, 0.0, False, False
        dist = ((tri_v[t, 0] - p[0]) * ng[0] + (tri_v[t, 1] - p[1]) * ng[1] + (tri_v[t, 2] - p[2]) * ng[2]) / dn
        if not dist > 0.0:
            return wi, 0.0, zero, 0.0, False, False
        return _emitter_sample(lights, l, wi, dist, -dn, pmf / omega)
    b0, b1, b2 = sample_uniform_triangle(u0, u1)
    q = (b0 * tri_v[t, 0] + b1 * tri_v[t, 3] + b2 * tri_v[t, 6],
         b0 * tri_v[t, 1] + b1 * tri_v[t, 4] + b2 * tri_v[t, 7],
         b0 * tri_v[t, 2] + b1 * tri_v[t, 5] + b2 * tri_v[t, 8])
    return _emitter_point(lights, l, ng, p, q, pmf, 0.0)


@njit(**_JIT)
def _rect_solid_angle(lights, l, p):
    """The frame of rectangle light l seen from p and its solid angle there
    (:mod:`tracer.geometry.spherical_rectangle`; the angles are zero, not computed, where
    area sampling is used: ``_solid_angle_candidate``)."""
    s = (lights[l, L_POS], lights[l, L_POS + 1], lights[l, L_POS + 2])
    x = (lights[l, L_DIR], lights[l, L_DIR + 1], lights[l, L_DIR + 2])
    y = (lights[l, L_EDGE_Y], lights[l, L_EDGE_Y + 1], lights[l, L_EDGE_Y + 2])
    z = (lights[l, L_RECT_Z], lights[l, L_RECT_Z + 1], lights[l, L_RECT_Z + 2])
    frame = rectangle_frame(s, x, y, z, lights[l, L_LEN], lights[l, L_LEN + 1], p)
    if lights[l, L_SOLID_ANGLE] == 0.0 or not _solid_angle_candidate(lights, l, _rect_distance_spread(frame)):
        return frame, (0.0, 0.0, 0.0, 0.0)
    return frame, spherical_rectangle_angles(frame[3], frame[4], frame[5], frame[6], frame[7])


@njit(**_JIT)
def _sample_rect_light(lights, l, tri_ng, p, u0, u1, pmf):
    t = int(lights[l, L_TRI])
    ng = (tri_ng[t, 0], tri_ng[t, 1], tri_ng[t, 2])
    frame, angles = _rect_solid_angle(lights, l, p)
    omega = angles[0]
    if use_solid_angle(lights, l, omega):
        q, ok = sample_spherical_rectangle(frame, angles, p, u0, u1)
        if not ok:
            zero = (0.0, 0.0, 0.0)
            return zero, 0.0, zero, 0.0, False, False
        return _emitter_point(lights, l, ng, p, q, pmf, omega)
    a = u0 * lights[l, L_LEN]
    b = u1 * lights[l, L_LEN + 1]
    q = (lights[l, L_POS] + a * lights[l, L_DIR] + b * lights[l, L_EDGE_Y],
         lights[l, L_POS + 1] + a * lights[l, L_DIR + 1] + b * lights[l, L_EDGE_Y + 1],
         lights[l, L_POS + 2] + a * lights[l, L_DIR + 2] + b * lights[l, L_EDGE_Y + 2])
    return _emitter_point(lights, l, ng, p, q, pmf, 0.0)


@njit(**_JIT)
def sample_light(lights, l, tri_v, tri_ng, p, u0, u1, pmf=-1.0):
    """Sample light l as seen from point p; ``pmf`` is the probability with which
    l was chosen there (< 0: the table's power pmf L_PMF).

    Returns (wi, dist, radiance-or-intensity factor (rgb), pdf in solid angle
    including the selection probability, delta, valid).  For delta lights the
    returned "pdf" is the selection probability and the factor already contains
    the 1/r^2 falloff.  Triangle lights are sampled by solid angle or by area
    (``use_solid_angle``), rectangle lights likewise."""
    ltype = lights[l, L_TYPE]
    if pmf < 0.0:
        pmf = lights[l, L_PMF]
    zero = (0.0, 0.0, 0.0)
    if ltype == LIGHT_TRIANGLE:
        return _sample_triangle_light(lights, l, tri_v, tri_ng, p, u0, u1, pmf)
    if ltype == LIGHT_RECT:
        return _sample_rect_light(lights, l, tri_ng, p, u0, u1, pmf)
    if ltype == LIGHT_SUN:
        axis = (lights[l, L_DIR], lights[l, L_DIR + 1], lights[l, L_DIR + 2])
        rgb = (lights[l, L_RGB], lights[l, L_RGB + 1], lights[l, L_RGB + 2])
        omc = lights[l, L_SUN_OMC]
        if omc <= 0.0:
            return axis, math.inf, rgb, pmf, True, True
        s, tt = orthonormal_basis(axis)
        wi = to_world(sample_uniform_cone(u0, u1, omc), s, tt, axis)
        return wi, math.inf, rgb, pmf / (2.0 * math.pi * lights[l, L_SUN_OMC]), False, True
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


@njit(**_CALL)
def area_light_pdf(lights, l, cos_l, d2, tri_v, tri_ng, p, pmf=-1.0):
    """Solid-angle pdf (with selection) that NEE at point p gives the point of
    light l (a triangle or a rectangle light) at squared distance d2 where |cos|
    at the light is cos_l: pmf / Omega(p) where ``use_solid_angle``, else
    pmf d2 / (cos_l area).  ``pmf``: the selection probability of l at p
    (< 0: L_PMF)."""
    if cos_l <= 0.0:
        return 0.0
    if pmf < 0.0:
        pmf = lights[l, L_PMF]
    if lights[l, L_TYPE] == LIGHT_RECT:
        _frame, angles = _rect_solid_angle(lights, l, p)
        omega = angles[0]
    else:
        _a, _b, _c, omega = _triangle_solid_angle(lights, l, tri_v, tri_ng, p)
    if use_solid_angle(lights, l, omega):
        return pmf / omega
    return pmf * d2 / (cos_l * lights[l, L_AREA])


@njit(**_JIT)
def sun_pdf(lights, l, pmf=-1.0):
    """Solid-angle pdf (with selection pmf, < 0: L_PMF) of a direction in the cone of sun l (not a delta sun)."""
    if pmf < 0.0:
        pmf = lights[l, L_PMF]
    return pmf / (2.0 * math.pi * lights[l, L_SUN_OMC])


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
def disk_light_pdf(lights, l, cos_d, t, pmf=-1.0):
    """Solid-angle pdf (with selection pmf, < 0: L_PMF) that NEE gives a point of disk light l at distance t."""
    if pmf < 0.0:
        pmf = lights[l, L_PMF]
    r = lights[l, L_RADIUS]
    return pmf * t * t / (math.pi * r * r * cos_d)


@njit(**_JIT)
def hittable_light_emission(lights, l, o, d, t_max, escaped, pmf=-1.0):
    """What a ray o + t d (t < t_max) receives from hittable light l -- a sun of
    non-zero angle (only for a ray that ``escaped`` the scene) or a point/spot
    light with a radius.  Returns (k, pdf): radiance = the light's RGB * k (0: not
    hit) and the solid-angle pdf NEE gives that direction (for MIS), with the
    selection probability ``pmf`` (< 0: L_PMF)."""
    if lights[l, L_TYPE] == LIGHT_SUN:
        if escaped and in_sun_cone(lights, l, d):
            return 1.0, sun_pdf(lights, l, pmf)
        return 0.0, 0.0
    th, cos_d = disk_light_hit(lights, l, o, d, t_max)
    if not th > 0.0:
        return 0.0, 0.0
    r = lights[l, L_RADIUS]
    return disk_light_falloff(lights, l, d) / (math.pi * r * r), disk_light_pdf(lights, l, cos_d, th, pmf)


# ---------------------------------------------------------------- selection at the shading point

@njit(**_JIT)
def _triangle_importance(lights, l, t, tri_v, tri_ng, p, n):
    """Unshadowed irradiance a surface at p with normal n receives from triangle
    t of light l, up to its luminance: the projected solid angle (Lambert's formula)
    where the triangle is wholly above the surface's tangent plane, else its solid
    angle times the largest vertex cosine.  0 exactly where NEE gets nothing (the
    triangle wholly below the plane, or p behind a one-sided emitter)."""
    side = ((p[0] - tri_v[t, 0]) * tri_ng[t, 0] + (p[1] - tri_v[t, 1]) * tri_ng[t, 1]
            + (p[2] - tri_v[t, 2]) * tri_ng[t, 2])
    if lights[l, L_TWO_SIDED] == 0.0 and not side > 0.0:
        return 0.0
    a, b, c, ok = triangle_directions(tri_v, t, p)
    if not ok:
        return 0.0
    ca = a[0] * n[0] + a[1] * n[1] + a[2] * n[2]
    cb = b[0] * n[0] + b[1] * n[1] + b[2] * n[2]
    cc = c[0] * n[0] + c[1] * n[1] + c[2] * n[2]
    c_max = max(ca, max(cb, cc))
    if not c_max > 0.0:
        return 0.0
    if min(ca, min(cb, cc)) > 0.0:
        e = projected_solid_angle(a, b, c, n)
    else:
        e = spherical_triangle_area(a, b, c) * c_max
    # A sliver seen edge-on can round to 0 although part of it lies above the plane.
    return max(e, 1e-300)


@njit(**_JIT)
def _cone_cos(cos_axis, cos_h, sin_h):
    """cos(max(theta - h, 0)): the largest cosine to n over a cone of half angle h
    whose axis makes the angle theta (cos_axis) with n."""
    if cos_axis >= cos_h:
        return 1.0
    sin_axis = math.sqrt(max(0.0, 1.0 - cos_axis * cos_axis))
    return cos_axis * cos_h + sin_axis * sin_h


@njit(**_CALL)
def light_importance(lights, l, tri_v, tri_ng, p, n):
    """Estimate of what light l gives a surface at p with (geometric) normal n,
    ignoring occlusion and the BSDF: luminance x unshadowed irradiance for a
    diffuse surface (triangles: see ``_triangle_importance``, rectangles: the sum
    over their two triangles; point/spot lights:
    I cos / d^2, with the spot's falloff, and for a light with a radius r the
    largest cosine over its disk and I / (d^2 + r^2); suns: E times the largest
    cosine over their cone).  Positive wherever NEE can receive light from l
    (which samples only directions above the plane of n), so choosing lights in
    proportion to it is unbiased."""
    lum = lights[l, L_SEL_LUM]
    ltype = lights[l, L_TYPE]
    if ltype == LIGHT_TRIANGLE:
        return lum * _triangle_importance(lights, l, int(lights[l, L_TRI]), tri_v, tri_ng, p, n)
    if ltype == LIGHT_RECT:                     # Lambert's formula adds over the two triangles
        return lum * (_triangle_importance(lights, l, int(lights[l, L_TRI]), tri_v, tri_ng, p, n)
                      + _triangle_importance(lights, l, int(lights[l, L_TRI2]), tri_v, tri_ng, p, n))
    if ltype == LIGHT_SUN:
        omc = lights[l, L_SUN_OMC]
        cos_axis = lights[l, L_DIR] * n[0] + lights[l, L_DIR + 1] * n[1] + lights[l, L_DIR + 2] * n[2]
        k = _cone_cos(cos_axis, 1.0 - omc, math.sqrt(max(0.0, omc * (2.0 - omc))))
        return lum * k if k > 0.0 else 0.0
    dx = lights[l, L_POS] - p[0]
    dy = lights[l, L_POS + 1] - p[1]
    dz = lights[l, L_POS + 2] - p[2]
    d2 = dx * dx + dy * dy + dz * dz
    if not d2 > 0.0:
        return 0.0
    dist = math.sqrt(d2)
    cos_axis = (dx * n[0] + dy * n[1] + dz * n[2]) / dist
    radius = lights[l, L_RADIUS]
    if radius > 0.0:
        h = math.atan2(radius, dist)            # angular radius of the disk facing p
        k = _cone_cos(cos_axis, math.cos(h), math.sin(h))
        return lum * k / (d2 + radius * radius) if k > 0.0 else 0.0
    if not cos_axis > 0.0:
        return 0.0
    k = cos_axis / d2
    if ltype == LIGHT_SPOT:
        k *= spot_falloff(lights, l, -(dx * lights[l, L_DIR] + dy * lights[l, L_DIR + 1]
                                        + dz * lights[l, L_DIR + 2]) / dist)
    return lum * k


@njit(**_JIT)
def local_selection(lights):
    """Whether lights are chosen by ``light_importance`` at the shading point (set by flatten_scene)."""
    return lights.shape[0] > 1 and lights[0, L_LOCAL_SEL] != 0.0


@njit(**_JIT)
def select_light(lights, cdf, tri_v, tri_ng, p, n, u):
    """Choose a light for NEE at p (geometric normal n, on the side NEE samples)
    with one number u.  Returns (l, pmf, total): pmf is the probability of l, total
    the sum of the importances at p (``selection_pmf`` needs it), -1 where the
    power pmf is used (``local_selection`` off, or an importance overflowed).
    l < 0: no light can reach p.

    Per point: one pass of weighted reservoir sampling driven by the one number
    (light k replaces the choice with probability w_k / (w_0 + ... + w_k), u
    rescaled to [0, 1) after each decision), so each importance is evaluated
    once and l is chosen with probability w_l / total; with two lights the set
    of u choosing each is an interval, as with CDF inversion."""
    if not local_selection(lights):
        l = choose_light(cdf, u)
        return l, lights[l, L_PMF], -1.0
    u_in = u
    total = 0.0
    chosen = -1
    w_chosen = 0.0
    for k in range(lights.shape[0]):
        w = light_importance(lights, k, tri_v, tri_ng, p, n)
        if not w > 0.0:
            continue
        total += w
        q = w / total
        if u < q:
            chosen = k
            w_chosen = w
            u = u / q
        else:
            u = (u - q) / (1.0 - q)
        u = min(u, 0.9999999999999999)
    if not total < math.inf:
        l = choose_light(cdf, u_in)
        return l, lights[l, L_PMF], -1.0
    if chosen < 0:
        return -1, 0.0, 0.0
    return chosen, w_chosen / total, total


@njit(**_CALL)
def selection_pmf(lights, l, tri_v, tri_ng, p, n, total):
    """The probability ``select_light`` at p (normal n, importance sum ``total``
    it returned) gave light l: for the MIS weight of a BSDF ray from p that hits l."""
    if total < 0.0:
        return lights[l, L_PMF]
    if not total > 0.0:
        return 0.0
    return light_importance(lights, l, tri_v, tri_ng, p, n) / total
