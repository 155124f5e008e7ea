"""The path-tracing kernel: one integrator loop, parameterised by
``integrator`` (``path`` or ``nee``).

``path`` is the estimator of the lecture slides: BSDF sampling only, emission
picked up when a path happens to hit a light or leaves to the background,
Russian roulette with survival probability q = min(1, max component of the
throughput / ``rr_threshold``), the weight divided by q (unbiased for any
q > 0; threshold 1 is the lecture's rule, the default 0.5 lets the first
bounces through, see :func:`russian_roulette`).  At albedo
a < 1 paths then last 1 / (1 - a) bounces on average, which is unbounded as
a -> 1; from bounce ``O_RR_CAP_DEPTH`` = D on, q is also capped at 1 - 1/D
(still unbiased: only the variance grows), so even an albedo-1 enclosure ends
after about 2 D bounces on average, and the hard cut at ``O_SAFETY_DEPTH``
(counted as truncated) is reached with probability below (1 - 1/D)^(S - D) --
e^-15 for the defaults D = 2^12, S = 2^16 -- where a cut at S bounces alone
would bias the mean by -a^S (-36 % at a = 0.999 for the former S = 1024).

``nee`` adds next-event estimation at every non-delta vertex and combines it
with BSDF sampling by multiple importance sampling (Veach 1997, §9.2; power
heuristic with beta = 2 by default, balance heuristic on request).

Every random number comes from the sampler as a function of (pixel, sample
index, dimension) -- see :mod:`tracer.kernel.layout` for which dimension is which.
Dimensions beyond the sampler's limit come from a hashed PRNG and the path is
counted.  Non-finite sample values (and values beyond the float32 range) are
dropped (counted as zero radiance) and counted.

The kernels take the argument structs of :mod:`tracer.kernel.kernel_args` (scene,
film, sampler, settings).  :func:`trace_path` is the loop over the vertices of
one path; each step of it is a function of its own: :func:`camera_ray`,
:func:`collect_emission` (light objects and hittable lights passed, the
background or the emitter hit), :func:`shading_point`, :func:`next_event`
(light sampling, MIS-weighted), :func:`sample_bsdf` and :func:`russian_roulette`.
A path sample sees the scene at its time s, the fraction of the shutter its
``time`` dimension draws: the camera, the triangles its rays meet (shadow rays
included) and their normals are taken at s (motion blur: :mod:`tracer.geometry.motion`,
:mod:`tracer.kernel.camera_motion`).  Lights do not move.  A scene without motion
passes a ``SceneArgs`` (a moving one a ``MovingSceneArgs``, a textured one a
``TexturedSceneArgs``, both a ``MovingTexturedSceneArgs``, see
:mod:`tracer.kernel.kernel_args`), and Numba compiles the kernel for each apart: a
scene without motion or textures has exactly the reads it had before they existed.
Radiance ``L`` and throughput ``beta`` are RGB tuples; every step adds to ``L``
in the same order, with the same operations, as the single loop before it, so
images are bit-identical.
"""
import math

import numpy as np
from numba import njit, prange
from numba.extending import overload

from .bsdf import C_TYPE, C_WEIGHT, ROUGH_DIELECTRIC, eval_lobe, is_delta, sample_material
from .borrow import borrowed
from ..geometry.bvh import intersect_bvh, intersect_bvh_at, ray_meets_tree
from ..geometry.motion import face_normal, interpolated, motion_of
from .camera_motion import camera_to_world, path_time
from .frame import orthonormal_basis, to_local, to_world
from .kernel_args import (A_SUM, A_SUM_SQ, F_RR_THRESHOLD, N_ACCUM_MOMENTS, O_LIGHT_ROOT, O_MAX_DEPTH, O_NEE,
                          O_OUTLINE_LATTICE, O_OUTLINE_SAMPLES, O_POWER, O_ROOT, O_RR_CAP_DEPTH, O_SAFETY_DEPTH,
                          S_DIMS, S_NONFINITE, S_OVERFLOW, S_RAYS, S_TRUNCATED)
from .layout import (DIM_PIXEL_X, DIM_PIXEL_Y, LY_BASE, LY_BLOCK, LY_BSDF, LY_CAMERA, LY_CHOICE, LY_COMP, LY_LENS,
                     LY_LIGHT, LY_RR_START, LY_SPAN, LY_SPAN_RR)
from .lights import (L_CAMERA_VISIBLE, L_PMF, L_RGB, L_TRI, L_TYPE, LIGHT_RECT, LIGHT_TRIANGLE, area_light_pdf,
                     choose_light, hittable_light_emission, sample_light, select_light, selection_pmf)
from ..sampling.context import IP_MAX_DIMS
from ..sampling.block import sample_block_inline
from ..sampling.kernel import pixel_sample_index, randomization_key
from .scene_arrays import (CAM_APERTURE, CAM_FILM_X0, CAM_FILM_X1, CAM_FILM_Y0, CAM_FILM_Y1, CAM_FOCUS,
                           M_CAMERA_VISIBLE, M_COUNT, M_EMIT, M_FIRST, M_TEXTURED, M_TWO_SIDED, TI_LIGHT,
                           TI_MATERIAL, TI_SMOOTH)
from .textures import textured_lobes
from .warps import sample_uniform_disk_concentric

FLOAT32_MAX = float(np.finfo(np.float32).max)
# The steps of trace_path are inlined into it by Numba (as the one loop they came from).
_STEP = dict(cache=True, nogil=True, inline="always")


# ---------------------------------------------------------------- small helpers

# The camera's dimensions and those of the first PREFETCH_BOUNCES bounces are drawn in one
# sampler call (they are contiguous, with the pads of the camera's and the first bounces'
# spans between them, see tracer.kernel.layout): a call costs about as much as eight values
# (the entry's arguments and set-up), and nearly every path that leaves the camera
# bounces.  Values are a function of the dimension alone, so the image is the same;
# only what a path consumes is recorded and counted.
PREFETCH_BOUNCES = 2


@njit(**_STEP)
def _record(ub, d0, count, rec, rec_row):
    """Record the values ub[:count] of dimensions d0 .. d0+count-1 for the watched pixel."""
    if rec_row >= 0:
        for k in range(count):
            if d0 + k < rec.shape[1]:
                rec[rec_row, d0 + k] = ub[k]


@njit(**_STEP)
def ubuf_size(layout):
    """Entries of the per-path buffer of sample values: the prefetched dimensions
    (camera and the first PREFETCH_BOUNCES bounces), or a later bounce's block."""
    return max(_prefetch_count(layout), layout[LY_BLOCK] + 1)


@njit(**_STEP)
def _mis(pa, pb, power):
    """MIS weight of the strategy with pdf ``pa`` against ``pb`` (Veach 1997, 9.2.4):
    power heuristic pa^2 / (pa^2 + pb^2) or balance heuristic pa / (pa + pb).
    Where the squares (or both pdfs) underflow to 0 (pdfs below ~1e-162, e.g. a
    light of denormal power) the same weight is taken as 1 / (1 + (pb/pa)^2): Numba
    raises ZeroDivisionError on x / 0.0, which ended renders (issue 32, item 11)."""
    if power:
        a = pa * pa
        s = a + pb * pb
        if s > 0.0:
            return a / s
    else:
        s = pa + pb
        if s > 0.0:
            return pa / s
    if not pa > 0.0:
        return 0.0
    r = pb / pa
    return 1.0 / (1.0 + r * r) if power else 1.0 / (1.0 + r)


@njit(**_STEP)
def _bounce_base(layout, k):
    """First dimension of bounce k (see DimensionLayout.bounce_base): the camera's
    span, then the even spans of bounces 1 .. k-1 (those from rr_start on hold rr)."""
    rr_start = layout[LY_RR_START]
    plain = k - 1 if rr_start <= 0 else min(k - 1, rr_start - 1)
    return layout[LY_BASE] + plain * layout[LY_SPAN] + (k - 1 - plain) * layout[LY_SPAN_RR]


@njit(**_STEP)
def _prefetch_count(layout):
    """Dimensions drawn with the camera's: up to the last one bounce PREFETCH_BOUNCES
    consumes (the pads between the spans included, the last span's own pad not)."""
    k = PREFETCH_BOUNCES
    return _bounce_base(layout, k) + layout[LY_BLOCK] + (1 if _roulette_at(layout, k) else 0)


@njit(**_STEP)
def _roulette_at(layout, k):
    """Whether bounce k plays Russian roulette (and so has the rr dimension)."""
    rr_start = layout[LY_RR_START]
    return rr_start > 0 and k >= rr_start


@njit(**_STEP)
def _offset(p, ng, eps, w):
    """Move p off its surface by eps along the side of ng that w leaves into."""
    s = eps if (w[0] * ng[0] + w[1] * ng[1] + w[2] * ng[2]) > 0.0 else -eps
    return (p[0] + ng[0] * s, p[1] + ng[1] * s, p[2] + ng[2] * s)


@njit(**_STEP)
def _add_scaled(L, beta, e):
    """L + beta * e, per channel."""
    return (L[0] + beta[0] * e[0], L[1] + beta[1] * e[1], L[2] + beta[2] * e[2])


# ---------------------------------------------------------------- camera

@njit(**_STEP)
def camera_ray(cam, motion, s, layout, ubuf, x, y, width, height):
    """The camera ray through pixel (x, y) at the position in the pixel that
    the camera block ``ubuf`` holds (and the lens position, when the layout has
    a lens), from the camera at time ``s``: (origin, unit direction)."""
    return camera_ray_at(cam, motion, s, layout, ubuf, ubuf[DIM_PIXEL_X], ubuf[DIM_PIXEL_Y], x, y, width, height)


@njit(**_STEP)
def camera_ray_at(cam, motion, s, layout, ubuf, ux, uy, x, y, width, height):
    """The camera ray through the point (x + ux, y + uy) of the film (pixel
    units), at the lens position the camera block ``ubuf`` holds, from the
    camera at time ``s`` (``motion``: None, or a moving scene's struct)."""
    fx = cam[CAM_FILM_X0] + (x + ux) / width * (cam[CAM_FILM_X1] - cam[CAM_FILM_X0])
    fy = cam[CAM_FILM_Y1] - (y + uy) / height * (cam[CAM_FILM_Y1] - cam[CAM_FILM_Y0])
    ox = 0.0
    oy = 0.0
    dx = fx
    dy = fy
    dz = -1.0
    lens = layout[LY_LENS]
    if lens >= 0:
        lx, ly = sample_uniform_disk_concentric(ubuf[lens], ubuf[lens + 1])
        ox = lx * cam[CAM_APERTURE]
        oy = ly * cam[CAM_APERTURE]
        f = cam[CAM_FOCUS]
        dx = fx * f - ox
        dy = fy * f - oy
        dz = -f
    o, d = camera_to_world(cam, motion, s, ox, oy, dx, dy, dz)
    inv = 1.0 / math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    return o, (d[0] * inv, d[1] * inv, d[2] * inv)


# ---------------------------------------------------------------- emission along a ray

@njit(**_STEP)
def _emitted(tri, t, d, camera_ray, nee, prev_delta, prev_pdf, prev_sel, power, tri_v, tri_i, tri_ng, mat, lights):
    """Radiance emitted by triangle ``tri`` towards the ray o + t d that hit it,
    times the MIS weight of the BSDF strategy; zero for a non-emitter, for the
    back of a one-sided emitter and for a light object hidden from the camera.
    ``prev_sel``: (point, normal, importance total) of the vertex the ray left,
    where NEE chose its light (the light pdf depends on that point)."""
    m = tri_i[tri, TI_MATERIAL]
    er = mat[m, M_EMIT]
    eg = mat[m, M_EMIT + 1]
    eb = mat[m, M_EMIT + 2]
    if not er + eg + eb > 0.0 or (camera_ray and mat[m, M_CAMERA_VISIBLE] == 0.0):
        return 0.0, 0.0, 0.0
    cos_o = -(d[0] * tri_ng[tri, 0] + d[1] * tri_ng[tri, 1] + d[2] * tri_ng[tri, 2])
    if not (cos_o > 0.0 or mat[m, M_TWO_SIDED] != 0.0):
        return 0.0, 0.0, 0.0
    w = 1.0
    if nee and not prev_delta:
        l = tri_i[tri, TI_LIGHT]
        pmf = selection_pmf(lights, l, tri_v, tri_ng, prev_sel[0], prev_sel[1], prev_sel[2])
        w = _mis(prev_pdf, area_light_pdf(lights, l, abs(cos_o), t * t, tri_v, tri_ng, prev_sel[0], pmf), power)
    return er * w, eg * w, eb * w


@njit(cache=True, nogil=True, _nrt=False)
def _light_objects_emission(o, d, t_max, camera_ray, nee, prev_delta, prev_pdf, prev_sel, power, light_root,
                            tri_v, tri_i, tri_ng, node_bounds, node_info, mat, lights, stack):
    """Summed emission (MIS-weighted) of the light objects the ray o + t d
    crosses before t_max, nearest first; each is passed through."""
    er = 0.0
    eg = 0.0
    eb = 0.0
    t_lo = 0.0
    while True:
        lt, tl, _b0, _b1, _b2 = intersect_bvh(o, d, t_lo, t_max, -1, False, light_root, tri_v, node_bounds,
                                              node_info, stack)
        if lt < 0:
            return er, eg, eb
        r, g, b = _emitted(lt, tl, d, camera_ray, nee, prev_delta, prev_pdf, prev_sel, power, tri_v, tri_i, tri_ng,
                           mat, lights)
        er += r
        eg += g
        eb += b
        t_lo = tl


@njit(**_STEP)
def collect_emission(o, d, tri, t, camera_ray, nee, prev_delta, prev_pdf, prev_sel, power, light_root, L, beta,
                     tri_v, tri_i, tri_ng, tri_eps, node_bounds, node_info, mat, lights, hittable, background,
                     stack):
    """Add to L (weighted by beta) what the ray o + t d that hit ``tri`` at t
    (tri < 0: escaped) receives: the light objects in front of the hit, the
    hittable lights (disks of point/spot lights with a radius in front of the
    hit, suns of non-zero angle for an escaped ray), then the background (escaped)
    or the emission of the triangle hit; MIS-weighted against NEE."""
    # Light objects in front of the hit (or of the sky): collect their emission, pass through.
    # A light in the plane of the surface hit (an area light flush with a ceiling) counts as in
    # front: ties within the surface's ray-offset scale go to the light, for NEE and BSDF rays alike.
    t_light = t + 4.0 * tri_eps[tri] if tri >= 0 else t
    if light_root >= 0 and ray_meets_tree(o, d, t_light, node_bounds, light_root):
        L = _add_scaled(L, beta, _light_objects_emission(o, d, t_light, camera_ray, nee, prev_delta, prev_pdf,
                                                         prev_sel, power, light_root, tri_v, tri_i, tri_ng, node_bounds,
                                                         node_info, mat, lights, stack))
    # Lights rays can hit: point and spot lights with a radius (disks facing the ray's origin,
    # transparent) in front of the hit, and suns of non-zero angle seen by a ray that escaped.
    for s in range(hittable.shape[0]):
        l = hittable[s]
        if camera_ray and lights[l, L_CAMERA_VISIBLE] == 0.0:
            continue
        k, pdf_l = hittable_light_emission(lights, l, o, d, t_light, tri < 0, 1.0)
        if k > 0.0:
            w = 1.0
            if nee and not prev_delta:
                pdf_l *= selection_pmf(lights, l, tri_v, tri_ng, prev_sel[0], prev_sel[1], prev_sel[2])
                w = _mis(prev_pdf, pdf_l, power)
            L = (L[0] + beta[0] * lights[l, L_RGB] * k * w, L[1] + beta[1] * lights[l, L_RGB + 1] * k * w,
                 L[2] + beta[2] * lights[l, L_RGB + 2] * k * w)
    if tri < 0:
        return _add_scaled(L, beta, (background[0], background[1], background[2]))
    # Emission picked up by hitting a light.
    return _add_scaled(L, beta, _emitted(tri, t, d, False, nee, prev_delta, prev_pdf, prev_sel, power, tri_v, tri_i,
                                         tri_ng, mat, lights))


# ---------------------------------------------------------------- the surface hit

@njit(**_STEP)
def shading_point(tri, b0, b1, b2, d, tri_v, tri_n, tri_ng, tri_i, motion, s):
    """The hit point p on ``tri`` (barycentrics b0, b1, b2) of the ray with
    direction d, the triangle taken at time ``s`` (``motion``: None, or a
    moving scene's struct); the geometric normal ngo and the shading normal ns on the side of
    wo = -d; whether wo is on the front side."""
    ng = face_normal(tri_ng, tri_v, motion, s, tri)
    cos_o = -(d[0] * ng[0] + d[1] * ng[1] + d[2] * ng[2])   # > 0: arriving on the front side
    p = interpolated(tri_v, 0, motion, s, tri, b0, b1, b2)
    front = cos_o > 0.0
    sg = 1.0 if front else -1.0
    ngo = (ng[0] * sg, ng[1] * sg, ng[2] * sg)
    ns = ngo
    if tri_i[tri, TI_SMOOTH] != 0:
        nx, ny, nz = interpolated(tri_n, 1, motion, s, tri, b0, b1, b2)
        nl = math.sqrt(nx * nx + ny * ny + nz * nz)
        if nl > 0.0:
            cand = (nx / nl * sg, ny / nl * sg, nz / nl * sg)
            if -(d[0] * cand[0] + d[1] * cand[1] + d[2] * cand[2]) > 0.0:
                ns = cand
    return p, ngo, ns, front


def material_lobes(scene, m, tri, b0, b1, b2, lobes):
    """The lobe table and first row of material m at the hit (tri, b0, b1, b2):
    the scene's table itself, or -- for a textured material (M_TEXTURED) -- the
    thread's scratch table ``lobes`` holding the material's lobes with their
    colours / roughnesses looked up at the hit's UV (tracer.kernel.textures).
    Chosen by the type of ``scene`` when the kernel compiles: a struct without
    textures (no ``tex`` field, tracer.kernel.kernel_args) always reads the
    scene's table, with no test per hit."""
    raise NotImplementedError("compiled only (numba overload)")


@overload(material_lobes, inline="always")
def _material_lobes(scene, m, tri, b0, b1, b2, lobes):
    if "tex" not in getattr(scene, "fields", ()):
        def untextured(scene, m, tri, b0, b1, b2, lobes):
            return scene.comp, int(scene.mat[m, M_FIRST])
        return untextured

    def textured(scene, m, tri, b0, b1, b2, lobes):
        first = int(scene.mat[m, M_FIRST])
        if scene.mat[m, M_TEXTURED] == 0.0:
            return scene.comp, first
        u, v = _interpolate_uv(scene.tri_uv, tri, b0, b1, b2)
        return textured_lobes(scene.comp, first, int(scene.mat[m, M_COUNT]), scene.tex, scene.texels, u, v,
                              lobes), 0
    return textured


@njit(**_STEP)
def _interpolate_uv(a, tri, b0, b1, b2):
    """Barycentric interpolation of the corners' texture coordinates (T, 6) of ``tri``."""
    return (b0 * a[tri, 0] + b1 * a[tri, 2] + b2 * a[tri, 4], b0 * a[tri, 1] + b1 * a[tri, 3] + b2 * a[tri, 5])


@njit(**_STEP)
def _lobe_totals(comp, first, n_comp):
    """Summed weight of a material's lobes, the number of non-delta ones, and
    whether one of those transmits (a rough dielectric: NEE samples lights on
    both sides of the surface)."""
    w_total = 0.0
    n_smooth = 0
    transmits = False
    for c in range(first, first + n_comp):
        w_total += comp[c, C_WEIGHT]
        ctype = comp[c, C_TYPE]
        if not is_delta(ctype):
            n_smooth += 1
            transmits |= ctype == ROUGH_DIELECTRIC
    return w_total, n_smooth, transmits


@njit(**_STEP)
def _eval_material(comp, first, n_comp, w_total, wo, wi, front):
    """f cos (RGB) of the material's non-delta lobes for (wo, wi), local frame
    (``front``: wo on the front side), and the BSDF strategy's pdf of wi (for MIS)."""
    fr = 0.0
    fg = 0.0
    fb = 0.0
    pdf_b = 0.0
    for c in range(first, first + n_comp):
        if is_delta(comp[c, C_TYPE]):
            continue
        fc, pc = eval_lobe(comp, c, wo, wi, front)
        wc = comp[c, C_WEIGHT]
        fr += wc * fc[0]
        fg += wc * fc[1]
        fb += wc * fc[2]
        pdf_b += (wc / w_total if n_comp > 1 else 1.0) * pc      # one lobe: w / w = 1 exactly
    return fr, fg, fb, pdf_b


# ---------------------------------------------------------------- next-event estimation

@njit(**_STEP)
def _shadow_ray(l, p, q, wi, dist, lights, tri_ng, tri_eps):
    """Direction and end t of the shadow ray from q (p offset) towards the
    point of light l sampled at distance ``dist`` along wi (inf: a sun).

    Towards a point the direction is the vector from q to the (offset) light
    point itself, not normalized, and the ray ends at t = 1 - 1e-9: the same
    segment as a unit direction and length, as the traversal and the triangle
    test are invariant to the direction's scale, without a square root and
    three divisions on the way to the shadow ray."""
    if not dist < math.inf:
        return wi, math.inf
    # Aim the shadow ray from the offset origin at the light point, itself
    # moved off the light's surface towards p, and stop just short of it.
    tx = (p[0] + wi[0] * dist, p[1] + wi[1] * dist, p[2] + wi[2] * dist)
    if lights[l, L_TYPE] == LIGHT_TRIANGLE or lights[l, L_TYPE] == LIGHT_RECT:
        lt = int(lights[l, L_TRI])
        nl = (tri_ng[lt, 0], tri_ng[lt, 1], tri_ng[lt, 2])
        el = tri_eps[lt] if ((p[0] - tx[0]) * nl[0] + (p[1] - tx[1]) * nl[1]
                             + (p[2] - tx[2]) * nl[2]) > 0.0 else -tri_eps[lt]
        tx = (tx[0] + nl[0] * el, tx[1] + nl[1] * el, tx[2] + nl[2] * el)
    return (tx[0] - q[0], tx[1] - q[1], tx[2] - q[2]), 1.0 - 1e-9


@njit(**_STEP)
def next_event(layout, power, root, ubuf, tri, p, ngo, eps, fs, ft, ns, wo, front, transmits, first, n_comp,
               w_total, L, beta, tri_v, tri_ng, tri_eps, node_bounds, node_info, comp, lights, light_cdf, stack, motion,
               s):
    """Next-event estimation at p on ``tri``: sample a light (choice and
    position from the bounce's light slots), trace the shadow ray, add the
    MIS-weighted contribution to L.  The light is chosen in proportion to its
    estimated contribution at p (:func:`tracer.kernel.lights.select_light`), or,
    where the material ``transmits`` (lights on both sides of the surface count,
    and that estimate sees one side only), with the power pmf.  Returns
    (L, shadow rays traced, the importance total of the choice: -1 for the power pmf).  The shadow
    ray meets the geometry at the path's time ``s`` (lights do not move)."""
    uc = ubuf[layout[LY_CHOICE]] if layout[LY_CHOICE] >= 0 else 0.0
    if transmits:
        l = choose_light(light_cdf, uc)
        pmf_l = lights[l, L_PMF]
        sel_total = -1.0
    else:
        l, pmf_l, sel_total = select_light(lights, light_cdf, tri_v, tri_ng, p, ngo, uc)
    u0 = 0.5
    u1 = 0.5
    if layout[LY_LIGHT] >= 0:
        u0 = ubuf[layout[LY_LIGHT]]
        u1 = ubuf[layout[LY_LIGHT] + 1]
    if l < 0:
        l = 0                   # no light reaches p (pmf_l = 0: nothing is added)
    wi, dist, li, pdf_l, delta_l, ok = sample_light(lights, l, tri_v, tri_ng, p, u0, u1, pmf_l)
    side = wi[0] * ngo[0] + wi[1] * ngo[1] + wi[2] * ngo[2]
    if not (ok and pdf_l > 0.0 and (side > 0.0 or (transmits and side < 0.0))):
        return L, 0, sel_total
    wl = to_local(wi, fs, ft, ns)
    if transmits and (wl[2] > 0.0) != (side > 0.0):
        return L, 0, sel_total          # the shading normal puts wi on the other side of the geometry
    fr, fg, fb, pdf_b = _eval_material(comp, first, n_comp, w_total, wo, wl, front)
    if not fr + fg + fb > 0.0:
        return L, 0, sel_total
    q = _offset(p, ngo, eps, wi)
    sdir, t_shadow = _shadow_ray(l, p, q, wi, dist, lights, tri_ng, tri_eps)
    blocker, _t, _b0, _b1, _b2 = intersect_bvh_at(q, sdir, 0.0, t_shadow, tri, True, root, tri_v, node_bounds,
                                                  node_info, stack, motion, s)
    if blocker >= 0:
        return L, 1, sel_total
    w = 1.0 if delta_l else _mis(pdf_l, pdf_b, power)
    s = w / pdf_l
    return ((L[0] + beta[0] * fr * li[0] * s, L[1] + beta[1] * fg * li[1] * s, L[2] + beta[2] * fb * li[2] * s), 1,
            sel_total)


# ---------------------------------------------------------------- pixels on an emitter's outline

@njit(cache=True, nogil=True, _nrt=False)
def outline_direct_light(L0, with_nee, scene, film, layout, opts, ubuf, x, y, stack, s, lobes):
    """The mean over n positions in pixel (x, y) of the light a path finds
    before its first bounce: the emission its camera ray sees and (``with_nee``)
    the light sampled at its first vertex (next-event estimation, MIS-weighted).
    ``L0`` is that of the path's own position; the n - 1 others are shifted from
    it by the points (k / n, (k g mod n) / n), k = 1 .. n-1, of a rank-1 lattice
    modulo 1, and take the path's lens and first-bounce light values.  Each
    position is uniform in the pixel when the path's is, so the mean estimates
    the same integral: unbiased, with the BSDF-sampled half of the MIS pair and
    every later bounce left to the path itself.  All positions see the scene at
    the path's time ``s``.  For the pixels an emitter's
    outline crosses (:mod:`tracer.kernel.emitter_edges`), where that light is a step
    across the pixel.  n and the lattice's generator g are the settings'
    ``O_OUTLINE_SAMPLES`` and ``O_OUTLINE_LATTICE``.  Returns (mean RGB, rays
    traced).  ``lobes``: the thread's scratch lobe table (material_lobes)."""
    n = opts[O_OUTLINE_SAMPLES]
    g = opts[O_OUTLINE_LATTICE]
    power = opts[O_POWER] != 0
    root = opts[O_ROOT]
    light_root = opts[O_LIGHT_ROOT]
    cam, width, height, motion = scene.cam, film.width, film.height, motion_of(scene)
    tri_v, tri_n, tri_ng, tri_i, tri_eps, node_bounds, node_info = (scene.tri_v, scene.tri_n, scene.tri_ng,
                                                                     scene.tri_i, scene.tri_eps, scene.node_bounds,
                                                                     scene.node_info)
    mat, lights, light_cdf, hittable, background = (scene.mat, scene.lights, scene.light_cdf, scene.hittable,
                                                    scene.background)
    ux0 = ubuf[DIM_PIXEL_X]
    uy0 = ubuf[DIM_PIXEL_Y]
    ub = ubuf[_bounce_base(layout, 1):]
    er, eg, eb = L0
    rays = 0
    prev_sel = ((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), -1.0)
    for k in range(1, n):
        ux = ux0 + k / n
        uy = uy0 + (k * g % n) / n
        o, d = camera_ray_at(cam, motion, s, layout, ubuf, ux - 1.0 if ux >= 1.0 else ux,
                             uy - 1.0 if uy >= 1.0 else uy, x, y, width, height)
        tri, t, b0, b1, b2 = intersect_bvh_at(o, d, 0.0, math.inf, -1, False, root, tri_v, node_bounds, node_info,
                                              stack, motion, s)
        rays += 1
        e = collect_emission(o, d, tri, t, True, with_nee, True, 0.0, prev_sel, power, light_root, (0.0, 0.0, 0.0),
                             (1.0, 1.0, 1.0), tri_v, tri_i, tri_ng, tri_eps, node_bounds, node_info, mat, lights,
                             hittable, background, stack)
        if with_nee and tri >= 0:
            m = tri_i[tri, TI_MATERIAL]
            n_comp = int(mat[m, M_COUNT])
            if n_comp > 0:
                tab, first = material_lobes(scene, m, tri, b0, b1, b2, lobes)
                p, ngo, ns, front = shading_point(tri, b0, b1, b2, d, tri_v, tri_n, tri_ng, tri_i, motion, s)
                fs, ft = orthonormal_basis(ns)
                wo = to_local((-d[0], -d[1], -d[2]), fs, ft, ns)
                w_total, n_smooth, transmits = _lobe_totals(tab, first, n_comp)
                if wo[2] > 0.0 and n_smooth > 0:
                    e, shadow_rays, _sel = next_event(layout, power, root, ub, tri, p, ngo, tri_eps[tri], fs, ft, ns,
                                                      wo, front, transmits, first, n_comp, w_total, e,
                                                      (1.0, 1.0, 1.0), tri_v, tri_ng, tri_eps, node_bounds, node_info,
                                                      tab, lights, light_cdf, stack, motion, s)
                    rays += shadow_rays
        er += e[0]
        eg += e[1]
        eb += e[2]
    return (er / n, eg / n, eb / n), rays


# ---------------------------------------------------------------- BSDF sampling and Russian roulette

@njit(**_STEP)
def sample_bsdf(comp, layout, ubuf, first, n_comp, w_total, wo, front, fs, ft, ns, ngo):
    """Choose a lobe (the bounce's component slot) and sample a direction (its
    BSDF slots).  Returns (ok, wi in world space, weight f cos / pdf (RGB),
    pdf, delta); not ok when sampling failed or the shading normal sent the
    ray through the geometry."""
    uc = ubuf[layout[LY_COMP]] if layout[LY_COMP] >= 0 else 0.0
    wl, wgt, pdf, delta, ok = sample_material(comp, first, n_comp, w_total, wo, uc, ubuf[layout[LY_BSDF]],
                                              ubuf[layout[LY_BSDF] + 1], front)
    if not ok:
        return False, wl, wgt, pdf, delta
    wi = to_world(wl, fs, ft, ns)
    side = wi[0] * ngo[0] + wi[1] * ngo[1] + wi[2] * ngo[2]
    if (wl[2] > 0.0) != (side > 0.0) or side == 0.0:
        return False, wi, wgt, pdf, delta
    return True, wi, wgt, pdf, delta


@njit(**_STEP)
def russian_roulette(beta, u, k, cap_depth, threshold):
    """Survival with probability q = min(1, max(beta) / threshold), capped at
    1 - 1/cap_depth from bounce cap_depth on; a survivor's beta is divided by q.
    Returns (beta, survived).

    threshold = 1 is the lecture's rule q = min(1, max(beta)).  Below 1 a path
    plays only once its throughput has fallen under the threshold, and survives
    with throughput max(beta) = threshold (a weight window's lower bound): the
    first bounces, which carry most of the image, are not cut short.  Unbiased
    for any threshold in (0, 1] (E[beta'] = q beta / q)."""
    q = min(1.0, max(beta[0], max(beta[1], beta[2])) / threshold)
    if k >= cap_depth:
        q = min(q, 1.0 - 1.0 / cap_depth)
    if not u < q:
        return beta, False
    return (beta[0] / q, beta[1] / q, beta[2] / q), True


# ---------------------------------------------------------------- one path

# Compiled without Numba's reference counting (_nrt=False): the path loop allocates
# nothing, and the increments and decrements of every array handed to an inlined step
# (atomics, and barriers to the optimizer) made the loop 1.4-1.6x slower.
@njit(cache=True, nogil=True, _nrt=False)
def trace_path(x, y, idx, key, rec_row, scene, film, sampler, settings, stack, ubuf, lobes):
    """Radiance of one camera path.  ``key`` is the pixel's randomization key
    (computed once per pixel); ``rec_row`` >= 0: record the values drawn in
    that row of ``film.rec``; ``lobes``: the thread's scratch lobe table (for
    textured materials, :func:`material_lobes`).  Returns (r, g, b, dims_used,
    truncated, rays)."""
    # The structs are unpacked once per path; the inlined steps take the arrays they read.
    tri_v, tri_n, tri_ng, tri_i, tri_eps, node_bounds, node_info = (scene.tri_v, scene.tri_n, scene.tri_ng,
                                                                     scene.tri_i, scene.tri_eps, scene.node_bounds,
                                                                     scene.node_info)
    mat, lights, light_cdf, hittable, background = (scene.mat, scene.lights, scene.light_cdf, scene.hittable,
                                                    scene.background)
    ip, tu, tf = sampler.ip, sampler.tu, sampler.tf
    layout = settings.layout
    opts = settings.opts
    rr_threshold = settings.fopts[F_RR_THRESHOLD]
    rec = film.rec
    nee = opts[O_NEE] != 0
    max_depth = opts[O_MAX_DEPTH]        # < 0: unlimited
    power = opts[O_POWER] != 0
    root = opts[O_ROOT]
    light_root = opts[O_LIGHT_ROOT]
    n_lights = lights.shape[0]
    # A pixel on an emitter's outline averages the light found before the first bounce over
    # several positions (outline_direct_light): once, after the first vertex's NEE, or at the
    # end of a path that ended at its camera ray.
    outline = opts[O_OUTLINE_SAMPLES] > 1 and scene.emitter_px[y, x] != 0
    outline_nee = nee and n_lights > 0 and max_depth != 0
    n_camera = layout[LY_CAMERA]
    motion = motion_of(scene)               # None where nothing moves (the static kernel)
    sample_block_inline(ip, tu, tf, x, y, idx, 0, _prefetch_count(layout), key, ubuf)
    _record(ubuf, 0, n_camera, rec, rec_row)
    top = n_camera
    s = path_time(motion, layout, ubuf)     # the path's time in the shutter (0 where nothing moves)
    o, d = camera_ray(scene.cam, motion, s, layout, ubuf, x, y, film.width, film.height)
    L = (0.0, 0.0, 0.0)
    beta = (1.0, 1.0, 1.0)
    prev_delta = True
    prev_pdf = 0.0
    prev_sel = ((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), -1.0)    # where NEE chose a light (see _emitted)
    skip = -1
    depth = 0
    rays = 0
    truncated = 0
    while True:
        rays += 1
        tri, t, b0, b1, b2 = intersect_bvh_at(o, d, 0.0, math.inf, skip, False, root, tri_v, node_bounds,
                                              node_info, stack, motion, s)
        L = collect_emission(o, d, tri, t, depth == 0, nee, prev_delta, prev_pdf, prev_sel, power, light_root, L,
                             beta,
                             tri_v, tri_i, tri_ng, tri_eps, node_bounds, node_info, mat, lights, hittable,
                             background, stack)
        if tri < 0 or depth == max_depth:
            break
        if depth >= opts[O_SAFETY_DEPTH]:
            truncated = 1
            break
        m = tri_i[tri, TI_MATERIAL]
        n_comp = int(mat[m, M_COUNT])
        if n_comp == 0:
            break
        tab, first = material_lobes(scene, m, tri, b0, b1, b2, lobes)
        k = depth + 1
        p, ngo, ns, front = shading_point(tri, b0, b1, b2, d, tri_v, tri_n, tri_ng, tri_i, motion, s)
        fs, ft = orthonormal_basis(ns)
        wo = to_local((-d[0], -d[1], -d[2]), fs, ft, ns)
        if wo[2] <= 0.0:
            break
        eps = tri_eps[tri]
        w_total, n_smooth, transmits = _lobe_totals(tab, first, n_comp)
        base = _bounce_base(layout, k)
        count = layout[LY_BLOCK] + (1 if _roulette_at(layout, k) else 0)
        if k <= PREFETCH_BOUNCES:
            ub = ubuf[base:]            # drawn with the camera's
        else:
            sample_block_inline(ip, tu, tf, x, y, idx, base, count, key, ubuf)
            ub = ubuf
        _record(ub, base, count, rec, rec_row)
        top = base + count
        sel_total = -1.0
        if nee and n_lights > 0 and n_smooth > 0:
            L, shadow_rays, sel_total = next_event(layout, power, root, ub, tri, p, ngo, eps, fs, ft, ns, wo, front,
                                                   transmits, first, n_comp, w_total, L, beta, tri_v, tri_ng, tri_eps,
                                                   node_bounds, node_info, tab, lights, light_cdf, stack, motion,
                                                   s)
            rays += shadow_rays
        if outline:
            L, extra = outline_direct_light(L, outline_nee, scene, film, layout, opts, ubuf, x, y, stack, s, lobes)
            rays += extra
            outline = False
            tab, first = material_lobes(scene, m, tri, b0, b1, b2, lobes)     # the scratch table was reused
        ok, wi, wgt, pdf, delta = sample_bsdf(tab, layout, ub, first, n_comp, w_total, wo, front, fs, ft, ns, ngo)
        if not ok:
            break
        if not delta:
            prev_pdf = pdf              # the BSDF strategy's pdf of wi (for MIS)
            prev_sel = (p, ngo, sel_total)
        beta = (beta[0] * wgt[0], beta[1] * wgt[1], beta[2] * wgt[2])
        prev_delta = delta
        if _roulette_at(layout, k):
            beta, survived = russian_roulette(beta, ub[layout[LY_BLOCK]], k, opts[O_RR_CAP_DEPTH], rr_threshold)
            if not survived:
                break
        if not max(beta[0], max(beta[1], beta[2])) > 0.0:
            break
        o = _offset(p, ngo, eps, wi)
        d = wi
        skip = tri
        depth += 1
    if outline:
        # The path ended at its camera ray (L: what that ray saw); the prefetched camera
        # and first-bounce values are still in ubuf.
        L, extra = outline_direct_light(L, outline_nee, scene, film, layout, opts, ubuf, x, y, stack, s, lobes)
        rays += extra
        if outline_nee:
            b1 = _bounce_base(layout, 1)
            _record(ubuf[b1:], b1, layout[LY_BLOCK], rec, rec_row)
            top = max(top, b1 + layout[LY_BLOCK])
    return L[0], L[1], L[2], top, truncated, rays


# ---------------------------------------------------------------- the film

@njit(cache=True, nogil=True)
def _add_sample(accum, y, x, r, g, b):
    """Sum one sample into pixel (x, y) of the film; returns 1 (the sample
    is dropped, to be counted) when it is non-finite or beyond the float32
    range (the mean of the samples kept then always fits the float32 film)."""
    if abs(r) <= FLOAT32_MAX and abs(g) <= FLOAT32_MAX and abs(b) <= FLOAT32_MAX:
        accum[y, x, A_SUM] += r
        accum[y, x, A_SUM + 1] += g
        accum[y, x, A_SUM + 2] += b
        if accum.shape[2] == N_ACCUM_MOMENTS:     # render(moments=True): sums of squares for the iid variance
            accum[y, x, A_SUM_SQ] += r * r
            accum[y, x, A_SUM_SQ + 1] += g * g
            accum[y, x, A_SUM_SQ + 2] += b * b
        return 0
    return 1


@njit(cache=True, nogil=True)
def render_rows(y0, y1, j0, j1, scene, film, sampler, settings, workers):
    """Add samples j0..j1-1 of every pixel in rows y0..y1-1 to ``film.accum``
    (see :func:`_render_rows`) with ``workers`` threads, the arrays of the
    structs borrowed (no reference counting, see :mod:`tracer.kernel.borrow`: the
    caller holds them), and a borrowed traversal stack and sample buffer per
    worker."""
    n_workers = max(1, min(workers, y1 - y0))
    # Each worker's stack and buffer on cache lines of their own (64 bytes, 8 entries).
    stacks = np.empty((n_workers, _padded(settings.stack_size)), dtype=np.int64)
    # A buffer holds the prefetched sample values or a later bounce's block.
    ubufs = np.empty((n_workers, _padded(ubuf_size(settings.layout))), dtype=np.float64)
    # A scratch lobe table per worker: a textured material's lobes at the hit (material_lobes).
    lobes = np.empty((n_workers, scene.comp.shape[0], scene.comp.shape[1]), dtype=np.float64)
    # stacks, ubufs and lobes are passed as well so that they live until the call returns.
    _render_rows(y0, y1, j0, j1, borrowed(scene), borrowed(film), borrowed(sampler), borrowed(settings),
                 borrowed(stacks), borrowed(ubufs), borrowed(lobes), n_workers, stacks, ubufs, lobes)


@njit(cache=True, nogil=True)
def _padded(n):
    """n rounded up to whole cache lines of 8-byte entries, plus one line."""
    return (n + 7) // 8 * 8 + 8


@njit(cache=True, nogil=True, parallel=True)
def _render_rows(y0, y1, j0, j1, scene, film, sampler, settings, stacks, ubufs, lobes, n_workers, _stacks_owner,
                 _ubufs_owner, _lobes_owner):
    """Add samples j0..j1-1 of every pixel in rows y0..y1-1 to ``film.accum``
    (H, W, N_ACCUM), or (H, W, N_ACCUM_MOMENTS) to add the squared values to the
    A_SUM_SQ channels as well.

    Rows run in parallel, dealt to the ``n_workers`` threads in turn (stack and
    buffer row w for worker w); each pixel sums its samples in index order, so
    the image is bit-identical whatever the thread count or pass split.  Samples
    with a non-finite value, or one beyond the float32 range of the image (a
    point light almost touching a surface), are dropped (they add zero) and
    counted.  ``film.stats`` (H, N_STATS) receives per-row counters; ``film.rec``
    (spp, D) the values consumed by pixel (film.rec_x, film.rec_y)."""
    # The arrays the loop body writes are taken out of the structs first: Numba 0.6x
    # loses writes through a struct field made inside a prange body (film.accum[...] += v).
    accum = film.accum
    stats = film.stats
    ip, tu, tf = sampler.ip, sampler.tu, sampler.tf
    width = film.width
    rec_x = film.rec_x
    rec_y = film.rec_y
    n_rec = film.rec.shape[0]
    max_dims = ip[IP_MAX_DIMS]
    # Rows are dealt to the threads in turn (worker w renders rows y0 + w, y0 + w + n, ...):
    # prange's even split gives each thread a contiguous band, and bands differ in cost
    # (rows that see the light or the background), which left a thread idle for ~6 % of
    # a 32-row call of the Cornell box; neighbouring rows cost nearly the same.
    for w in prange(n_workers):
        for y in range(y0 + w, y1, n_workers):
            stack = stacks[w]
            ubuf = ubufs[w]
            lobe_tab = lobes[w]
            # The row's counters are summed here and written once: rows next to each other
            # are on different threads, and their stats rows share a cache line.
            rays_sum = 0
            truncated = 0
            overflow = 0
            dropped = 0
            dims = stats[y, S_DIMS]
            for x in range(width):
                recording = x == rec_x and y == rec_y
                key = randomization_key(ip, x, y)
                for j in range(j0, j1):
                    idx = pixel_sample_index(ip, tu, tf, x, y, j)
                    rec_row = j if recording and j < n_rec else -1
                    r, g, b, top, trunc, rays = trace_path(x, y, idx, key, rec_row, scene, film, sampler, settings,
                                                           stack, ubuf, lobe_tab)
                    rays_sum += rays
                    truncated += trunc
                    dims = max(dims, top)
                    if top > max_dims:
                        overflow += 1
                    # Summed straight into the film in sample order: a render continued
                    # in more passes is bit-identical to one done in a single pass.
                    dropped += _add_sample(accum, y, x, r, g, b)
            stats[y, S_RAYS] += rays_sum
            stats[y, S_TRUNCATED] += truncated
            stats[y, S_OVERFLOW] += overflow
            stats[y, S_NONFINITE] += dropped
            stats[y, S_DIMS] = dims
