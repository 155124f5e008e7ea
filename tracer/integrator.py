"""The path-tracing kernel: one integrator loop, parameterised by
``integrator`` (``path`` or ``nee``).

``path`` is the estimator of the lecture slides: BSDF sampling only, emission
picked up when a path happens to hit a light or leaves to the background,
Russian roulette with survival probability q = min(1, max component of the
throughput), the weight divided by q (unbiased for any q > 0).  At albedo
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
index, dimension) -- see :mod:`tracer.layout` for which dimension is which.
Dimensions beyond the sampler's limit come from a hashed PRNG and the path is
counted.  Non-finite sample values (and values beyond the float32 range) are
dropped (counted as zero radiance) and counted.
"""
import math

import numpy as np
from numba import njit, prange

from .bsdf import C_TYPE, C_WEIGHT, eval_lobe, is_delta, sample_material
from .bvh import intersect_bvh, ray_meets_node
from .frame import orthonormal_basis, to_local, to_world
from .layout import LY_BASE, LY_BLOCK, LY_BSDF, LY_CHOICE, LY_COMP, LY_LENS, LY_LIGHT, LY_RR_START
from .lights import (L_CAMERA_VISIBLE, L_RGB, L_TRI, L_TYPE, LIGHT_TRIANGLE, hittable_light_emission, sample_light,
                     select_light, selection_pmf, triangle_light_pdf)
from .sampling.context import IP_MAX_DIMS
from .sampling.block import sample_block
from .sampling.kernel import pixel_sample_index, randomization_key
from .scene_arrays import M_CAMERA_VISIBLE, M_COUNT, M_EMIT, M_FIRST, M_TWO_SIDED
from .warps import sample_uniform_disk_concentric

# Integer settings (``opts``).
O_NEE, O_MAX_DEPTH, O_POWER, O_SAFETY_DEPTH, O_ROOT, O_LIGHT_ROOT, O_RR_CAP_DEPTH = 0, 1, 2, 3, 4, 5, 6
N_OPTS = 7
# Per-row statistics.
S_OVERFLOW, S_DIMS, S_NONFINITE, S_TRUNCATED, S_RAYS = 0, 1, 2, 3, 4
N_STATS = 5
FLOAT32_MAX = float(np.finfo(np.float32).max)


@njit(cache=True, nogil=True, inline="always")
def _fill(ip, tu, tf, x, y, idx, d0, count, key, ubuf, rec, rec_row):
    """Draw dimensions d0 .. d0+count-1 of this path into ubuf[:count] (one
    sampler call per block) and record them for the watched pixel."""
    sample_block(ip, tu, tf, x, y, idx, d0, count, key, ubuf)
    if rec_row >= 0:
        for k in range(count):
            if d0 + k < rec.shape[1]:
                rec[rec_row, d0 + k] = ubuf[k]


@njit(cache=True, nogil=True, inline="always")
def _mis(pa, pb, power):
    if power:
        a = pa * pa
        return a / (a + pb * pb)
    return pa / (pa + pb)


@njit(cache=True, nogil=True, inline="always")
def _bounce_base(layout, k):
    rr_start = layout[LY_RR_START]
    rr = max(0, k - rr_start) if rr_start > 0 else 0
    return layout[LY_BASE] + (k - 1) * layout[LY_BLOCK] + rr


@njit(cache=True, nogil=True, inline="always")
def _emitted(tri, t, d, camera_ray, nee, prev_delta, prev_pdf, prev_sel, power, tri_v, tri_i, tri_ng, mat, lights):
    """Radiance emitted by triangle ``tri`` towards the ray o + t d that hit it,
    times the MIS weight of the BSDF strategy; zero for a non-emitter, for the
    back of a one-sided emitter and for a light object hidden from the camera.
    ``prev_sel``: (point, normal, importance total) of the vertex the ray left,
    where NEE chose its light (the light pdf depends on that point)."""
    m = tri_i[tri, 0]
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
        l = tri_i[tri, 2]
        pmf = selection_pmf(lights, l, tri_v, tri_ng, prev_sel[0], prev_sel[1], prev_sel[2])
        w = _mis(prev_pdf, triangle_light_pdf(lights, l, abs(cos_o), t * t, tri_v, prev_sel[0], pmf), power)
    return er * w, eg * w, eb * w


@njit(cache=True, nogil=True)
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


@njit(cache=True, nogil=True, inline="always")
def _offset(p, ng, eps, w):
    """Move p off its surface by eps along the side of ng that w leaves into."""
    s = eps if (w[0] * ng[0] + w[1] * ng[1] + w[2] * ng[2]) > 0.0 else -eps
    return (p[0] + ng[0] * s, p[1] + ng[1] * s, p[2] + ng[2] * s)


@njit(cache=True, nogil=True)
def trace_path(x, y, idx, key, ip, tu, tf, layout, opts,
               tri_v, tri_n, tri_ng, tri_i, tri_eps, node_bounds, node_info,
               mat, comp, lights, light_cdf, hittable, background, cam, width, height,
               stack, ubuf, rec, rec_row):
    """Radiance of one camera path.  ``key`` is the pixel's randomization key
    (computed once per pixel).  Returns (r, g, b, dims_used, truncated, rays)."""
    nee = opts[O_NEE] != 0
    max_depth = opts[O_MAX_DEPTH]        # < 0: unlimited
    power = opts[O_POWER] != 0
    root = opts[O_ROOT]
    light_root = opts[O_LIGHT_ROOT]
    n_lights = lights.shape[0]
    n_base = layout[LY_BASE]
    _fill(ip, tu, tf, x, y, idx, 0, n_base, key, ubuf, rec, rec_row)
    top = n_base
    # ---- camera ray (pixel, lens, time)
    ux = ubuf[0]
    uy = ubuf[1]
    fx = cam[12] + (x + ux) / width * (cam[13] - cam[12])
    fy = cam[15] - (y + uy) / height * (cam[15] - cam[14])
    ox = 0.0
    oy = 0.0
    dx = fx
    dy = fy
    dz = -1.0
    lens = layout[LY_LENS]
    if lens >= 0:
        lx, ly = sample_uniform_disk_concentric(ubuf[lens], ubuf[lens + 1])
        ox = lx * cam[16]
        oy = ly * cam[16]
        f = cam[17]
        dx = fx * f - ox
        dy = fy * f - oy
        dz = -f
    # A shutter adds the time dimension (drawn and recorded), but nothing in a scene moves yet.
    o = (cam[0] * ox + cam[1] * oy + cam[3], cam[4] * ox + cam[5] * oy + cam[7],
         cam[8] * ox + cam[9] * oy + cam[11])
    d = (cam[0] * dx + cam[1] * dy + cam[2] * dz, cam[4] * dx + cam[5] * dy + cam[6] * dz,
         cam[8] * dx + cam[9] * dy + cam[10] * dz)
    inv = 1.0 / math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    d = (d[0] * inv, d[1] * inv, d[2] * inv)

    lr = 0.0
    lg = 0.0
    lb = 0.0
    br = 1.0
    bg = 1.0
    bb = 1.0
    prev_delta = True
    prev_pdf = 0.0
    prev_sel = ((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), -1.0)    # where NEE chose a light (see _emitted)
    skip = -1
    depth = 0
    rays = 0
    truncated = 0
    while True:
        rays += 1
        tri, t, b0, b1, b2 = intersect_bvh(o, d, 0.0, math.inf, skip, False, root, tri_v, node_bounds,
                                           node_info, stack)
        # ---- light objects in front of the hit (or of the sky): collect their emission, pass through.
        # A light in the plane of the surface hit (an area light flush with a ceiling) counts as in
        # front: ties within the surface's ray-offset scale go to the light, for NEE and BSDF rays alike.
        t_light = t + 4.0 * tri_eps[tri] if tri >= 0 else t
        if light_root >= 0 and ray_meets_node(o, d, t_light, node_bounds, light_root):
            er, eg, eb = _light_objects_emission(o, d, t_light, depth == 0, nee, prev_delta, prev_pdf, prev_sel, power,
                                                 light_root, tri_v, tri_i, tri_ng, node_bounds, node_info,
                                                 mat, lights, stack)
            lr += br * er
            lg += bg * eg
            lb += bb * eb
        # ---- lights rays can hit: point and spot lights with a radius (disks facing the ray's origin,
        # transparent) in front of the hit, and suns of non-zero angle seen by a ray that escaped
        for s in range(hittable.shape[0]):
            l = hittable[s]
            if depth == 0 and lights[l, L_CAMERA_VISIBLE] == 0.0:
                continue
            k, pdf_l = hittable_light_emission(lights, l, o, d, t_light, tri < 0, 1.0)
            if k > 0.0:
                w = 1.0
                if nee and not prev_delta:
                    pdf_l *= selection_pmf(lights, l, tri_v, tri_ng, prev_sel[0], prev_sel[1], prev_sel[2])
                    w = _mis(prev_pdf, pdf_l, power)
                lr += br * lights[l, L_RGB] * k * w
                lg += bg * lights[l, L_RGB + 1] * k * w
                lb += bb * lights[l, L_RGB + 2] * k * w
        if tri < 0:
            lr += br * background[0]
            lg += bg * background[1]
            lb += bb * background[2]
            break
        m = tri_i[tri, 0]
        ng = (tri_ng[tri, 0], tri_ng[tri, 1], tri_ng[tri, 2])
        cos_o = -(d[0] * ng[0] + d[1] * ng[1] + d[2] * ng[2])   # > 0: arriving on the front side
        # ---- emission picked up by hitting a light
        er, eg, eb = _emitted(tri, t, d, False, nee, prev_delta, prev_pdf, prev_sel, power, tri_v, tri_i, tri_ng,
                              mat, lights)
        lr += br * er
        lg += bg * eg
        lb += bb * eb
        if depth == max_depth:
            break
        if depth >= opts[O_SAFETY_DEPTH]:
            truncated = 1
            break
        n_comp = int(mat[m, M_COUNT])
        if n_comp == 0:
            break
        first = int(mat[m, M_FIRST])
        k = depth + 1
        base = _bounce_base(layout, k)
        # ---- local frame on the side of wo
        p = (b0 * tri_v[tri, 0] + b1 * tri_v[tri, 3] + b2 * tri_v[tri, 6],
             b0 * tri_v[tri, 1] + b1 * tri_v[tri, 4] + b2 * tri_v[tri, 7],
             b0 * tri_v[tri, 2] + b1 * tri_v[tri, 5] + b2 * tri_v[tri, 8])
        front = cos_o > 0.0
        sg = 1.0 if front else -1.0
        ngo = (ng[0] * sg, ng[1] * sg, ng[2] * sg)
        ns = ngo
        if tri_i[tri, 1] != 0:
            nx = b0 * tri_n[tri, 0] + b1 * tri_n[tri, 3] + b2 * tri_n[tri, 6]
            ny = b0 * tri_n[tri, 1] + b1 * tri_n[tri, 4] + b2 * tri_n[tri, 7]
            nz = b0 * tri_n[tri, 2] + b1 * tri_n[tri, 5] + b2 * tri_n[tri, 8]
            nl = math.sqrt(nx * nx + ny * ny + nz * nz)
            if nl > 0.0:
                cand = (nx / nl * sg, ny / nl * sg, nz / nl * sg)
                if -(d[0] * cand[0] + d[1] * cand[1] + d[2] * cand[2]) > 0.0:
                    ns = cand
        fs, ft = orthonormal_basis(ns)
        wo = to_local((-d[0], -d[1], -d[2]), fs, ft, ns)
        if wo[2] <= 0.0:
            break
        eps = tri_eps[tri]
        w_total = 0.0
        n_smooth = 0
        for c in range(first, first + n_comp):
            w_total += comp[c, C_WEIGHT]
            if not is_delta(comp[c, C_TYPE]):
                n_smooth += 1
        rr_start = layout[LY_RR_START]
        count = layout[LY_BLOCK] + (1 if rr_start > 0 and k >= rr_start else 0)
        _fill(ip, tu, tf, x, y, idx, base, count, key, ubuf, rec, rec_row)
        top = base + count
        # ---- next-event estimation
        sel_total = -1.0
        if nee and n_lights > 0 and n_smooth > 0:
            uc = ubuf[layout[LY_CHOICE]] if layout[LY_CHOICE] >= 0 else 0.0
            l, pmf_l, sel_total = select_light(lights, light_cdf, tri_v, tri_ng, p, ngo, uc)
            u0 = 0.5
            u1 = 0.5
            if layout[LY_LIGHT] >= 0:
                u0 = ubuf[layout[LY_LIGHT]]
                u1 = ubuf[layout[LY_LIGHT] + 1]
            if l < 0:
                l = 0                   # no light reaches p (pmf_l = 0: nothing is added)
            wi, dist, li, pdf_l, delta_l, ok = sample_light(lights, l, tri_v, tri_ng, p, u0, u1, pmf_l)
            if ok and pdf_l > 0.0 and (wi[0] * ngo[0] + wi[1] * ngo[1] + wi[2] * ngo[2]) > 0.0:
                wl = to_local(wi, fs, ft, ns)
                fr = 0.0
                fg = 0.0
                fb = 0.0
                pdf_b = 0.0
                for c in range(first, first + n_comp):
                    if is_delta(comp[c, C_TYPE]):
                        continue
                    fc, pc = eval_lobe(comp, c, wo, wl)
                    wc = comp[c, C_WEIGHT]
                    fr += wc * fc[0]
                    fg += wc * fc[1]
                    fb += wc * fc[2]
                    pdf_b += wc / w_total * pc
                if fr + fg + fb > 0.0:
                    q = _offset(p, ngo, eps, wi)
                    rays += 1
                    sdir = wi
                    t_shadow = math.inf
                    if dist < math.inf:
                        # Aim the shadow ray from the offset origin at the light point, itself
                        # moved off the light's surface towards p, and stop just short of it.
                        tx = (p[0] + wi[0] * dist, p[1] + wi[1] * dist, p[2] + wi[2] * dist)
                        if lights[l, L_TYPE] == LIGHT_TRIANGLE:
                            lt = int(lights[l, L_TRI])
                            nl = (tri_ng[lt, 0], tri_ng[lt, 1], tri_ng[lt, 2])
                            el = tri_eps[lt] if ((p[0] - tx[0]) * nl[0] + (p[1] - tx[1]) * nl[1]
                                                 + (p[2] - tx[2]) * nl[2]) > 0.0 else -tri_eps[lt]
                            tx = (tx[0] + nl[0] * el, tx[1] + nl[1] * el, tx[2] + nl[2] * el)
                        sx_ = tx[0] - q[0]
                        sy_ = tx[1] - q[1]
                        sz_ = tx[2] - q[2]
                        sl = math.sqrt(sx_ * sx_ + sy_ * sy_ + sz_ * sz_)
                        sdir = (sx_ / sl, sy_ / sl, sz_ / sl)
                        t_shadow = sl * (1.0 - 1e-9)
                    blocker, _t, _b0, _b1, _b2 = intersect_bvh(q, sdir, 0.0, t_shadow, tri, True, root,
                                                               tri_v, node_bounds, node_info, stack)
                    if blocker < 0:
                        w = 1.0 if delta_l else _mis(pdf_l, pdf_b, power)
                        s = w / pdf_l
                        lr += br * fr * li[0] * s
                        lg += bg * fg * li[1] * s
                        lb += bb * fb * li[2] * s
        # ---- choose a lobe and sample a direction
        uc = ubuf[layout[LY_COMP]] if layout[LY_COMP] >= 0 else 0.0
        wl, wgt, pdf, delta, ok = sample_material(comp, first, n_comp, w_total, wo, uc, ubuf[layout[LY_BSDF]],
                                                  ubuf[layout[LY_BSDF] + 1], front)
        if not ok:
            break
        wi = to_world(wl, fs, ft, ns)
        side = wi[0] * ngo[0] + wi[1] * ngo[1] + wi[2] * ngo[2]
        if (wl[2] > 0.0) != (side > 0.0) or side == 0.0:
            break                       # shading normal sent the ray through the geometry
        if not delta:
            prev_pdf = pdf              # the BSDF strategy's pdf of wi (for MIS)
            prev_sel = (p, ngo, sel_total)
        br *= wgt[0]
        bg *= wgt[1]
        bb *= wgt[2]
        prev_delta = delta
        # ---- Russian roulette
        if rr_start > 0 and k >= rr_start:
            u = ubuf[layout[LY_BLOCK]]
            q = min(1.0, max(br, max(bg, bb)))
            cap_depth = opts[O_RR_CAP_DEPTH]
            if k >= cap_depth:
                q = min(q, 1.0 - 1.0 / cap_depth)
            if not u < q:
                break
            br /= q
            bg /= q
            bb /= q
        if not max(br, max(bg, bb)) > 0.0:
            break
        o = _offset(p, ngo, eps, wi)
        d = wi
        skip = tri
        depth += 1
    return lr, lg, lb, top, truncated, rays


@njit(cache=True, nogil=True, parallel=True)
def render_rows(y0, y1, j0, j1, ip, tu, tf, layout, opts,
                tri_v, tri_n, tri_ng, tri_i, tri_eps, node_bounds, node_info, stack_size,
                mat, comp, lights, light_cdf, hittable, background, cam, width, height,
                accum, stats, rec, rec_x, rec_y):
    """Add samples j0..j1-1 of every pixel in rows y0..y1-1 to ``accum`` (H, W, 3),
    or (H, W, 6) to add the squared values to channels 3..5 as well.

    Rows run in parallel; each pixel sums its samples in index order, so the
    image is bit-identical whatever the thread count or pass split.  Samples
    with a non-finite value, or one beyond the float32 range of the image (a
    point light almost touching a surface), are dropped (they add zero) and
    counted: the mean of the samples kept always fits the float32 film.
    ``stats`` (H, N_STATS) receives per-row counters; ``rec`` (spp, D) the values
    consumed by pixel (rec_x, rec_y)."""
    for y in prange(y0, y1):
        stack = np.empty(stack_size, dtype=np.int64)
        ubuf = np.empty(max(layout[LY_BASE], layout[LY_BLOCK] + 1), dtype=np.float64)
        for x in range(width):
            recording = x == rec_x and y == rec_y
            key = randomization_key(ip, x, y)
            for j in range(j0, j1):
                idx = pixel_sample_index(ip, tu, tf, x, y, j)
                rec_row = j if recording and j < rec.shape[0] else -1
                r, g, b, top, trunc, rays = trace_path(
                    x, y, idx, key, ip, tu, tf, layout, opts, tri_v, tri_n, tri_ng, tri_i, tri_eps,
                    node_bounds, node_info, mat, comp, lights, light_cdf, hittable, background, cam,
                    width, height, stack, ubuf, rec, rec_row)
                stats[y, S_RAYS] += rays
                stats[y, S_TRUNCATED] += trunc
                if top > stats[y, S_DIMS]:
                    stats[y, S_DIMS] = top
                if top > ip[IP_MAX_DIMS]:
                    stats[y, S_OVERFLOW] += 1
                # Summed straight into the film in sample order: a render continued
                # in more passes is bit-identical to one done in a single pass.
                if abs(r) <= FLOAT32_MAX and abs(g) <= FLOAT32_MAX and abs(b) <= FLOAT32_MAX:
                    accum[y, x, 0] += r
                    accum[y, x, 1] += g
                    accum[y, x, 2] += b
                    if accum.shape[2] == 6:     # render(moments=True): sums of squares for the iid variance
                        accum[y, x, 3] += r * r
                        accum[y, x, 4] += g * g
                        accum[y, x, 5] += b * b
                else:
                    stats[y, S_NONFINITE] += 1
