"""Profile (not a test): where the render kernel's time goes per path.

Usage::

    PYTHONPATH=$PWD .venv/bin/python scripts/profile_kernel.py                  # Cornell box 128x128, 16 spp, nee
    PYTHONPATH=$PWD .venv/bin/python scripts/profile_kernel.py --size 64 --spp 8 --integrator path --threads 1

Renders the Cornell box with an instrumented copy of the path loop -- the same
step functions of :mod:`tracer.kernel.integrator` in the same order, with the CPU's
cycle counter (``llvm.readcyclecounter``) read around each -- and prints the
cycles per path sample spent in each part:

* sampler   -- ``randomization_key``, ``pixel_sample_index`` and every block of
               sample values (``sample_block``);
* camera    -- the camera ray;
* bvh       -- closest-hit traversal of camera and bounce rays;
* emission  -- light objects / hittable lights passed, background, emitter hit;
* shading   -- hit point, frame, lobe sums, BSDF sampling, roulette, offset;
* nee       -- light sampling and BSDF evaluation for next-event estimation;
* shadow    -- the shadow rays' any-hit traversal;
* outline   -- the extra positions of pixels on an emitter's outline (integrator.outline_direct_light);
* film      -- statistics and the sum into the film.

The rest of a path's cycles (loop control, the counter reads themselves) is
"other".  The instrumented image is checked against ``tracer.render`` (same
scene and settings) to be bit-identical, so the copy cannot drift from the
kernel unnoticed.  Cycle counts are per thread and include waiting for the
memory; on a busy machine compare only runs made side by side.
"""
import argparse
import sys
import time

import numpy as np
from llvmlite import ir
from numba import njit, prange, types
from numba.core import cgutils
from numba.extending import intrinsic

import tracer
from tracer.kernel import integrator as K
from tracer.kernel.borrow import borrowed
from tracer.geometry.bvh import intersect_bvh
from tracer.kernel.frame import orthonormal_basis, to_local
from tracer.kernel.emitter_edges import lattice_generator
from tracer.kernel.kernel_args import (S_NONFINITE, S_RAYS, O_LIGHT_ROOT, O_MAX_DEPTH, O_NEE, O_OUTLINE_SAMPLES,
                                       O_POWER, O_ROOT, O_RR_CAP_DEPTH, O_SAFETY_DEPTH, F_RR_THRESHOLD, FilmArgs,
                                       make_settings, sampler_args, scene_args)
from tracer.kernel.layout import LY_BLOCK, LY_CAMERA, LY_CHOICE, LY_LIGHT
from tracer.kernel.lights import L_PMF, choose_light, sample_light, select_light
from tracer.render import OUTLINE_SAMPLES, RR_CAP_DEPTH, RR_THRESHOLD, SAFETY_DEPTH
from tracer.sampling import make_context
from tracer.sampling.block import sample_block_inline
from tracer.sampling.kernel import pixel_sample_index, randomization_key
from tracer.kernel.scene_arrays import M_COUNT, M_FIRST, TI_MATERIAL, flatten_scene

PARTS = ("sampler", "camera", "bvh", "emission", "shading", "nee", "shadow", "outline", "film", "total")
P_SAMPLER, P_CAMERA, P_BVH, P_EMISSION, P_SHADING, P_NEE, P_SHADOW, P_OUTLINE, P_FILM, P_TOTAL = range(len(PARTS))


@intrinsic
def cycles(typingctx):
    def codegen(context, builder, signature, args):
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.IntType(64), []),
                                            "llvm.readcyclecounter")
        return builder.call(fn, [])
    return types.int64(), codegen


@njit(nogil=True, inline="always")
def _next_event(layout, power, root, ubuf, tri, p, ngo, eps, fs, ft, ns, wo, front, transmits, first, n_comp,
                w_total, L, beta, tri_v, tri_ng, tri_eps, node_bounds, node_info, comp, lights, light_cdf, stack,
                prof, y):
    """integrator.next_event with the shadow ray timed apart."""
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
        l = 0
    wi, dist, li, pdf_l, delta_l, ok = sample_light(lights, l, tri_v, tri_ng, p, u0, u1, pmf_l)
    side = wi[0] * ngo[0] + wi[1] * ngo[1] + wi[2] * ngo[2]
    if not (ok and pdf_l > 0.0 and (side > 0.0 or (transmits and side < 0.0))):
        return L, 0, sel_total
    wl = to_local(wi, fs, ft, ns)
    if transmits and (wl[2] > 0.0) != (side > 0.0):
        return L, 0, sel_total
    fr, fg, fb, pdf_b = K._eval_material(comp, first, n_comp, w_total, wo, wl, front)
    if not fr + fg + fb > 0.0:
        return L, 0, sel_total
    q = K._offset(p, ngo, eps, wi)
    sdir, t_shadow = K._shadow_ray(l, p, q, wi, dist, lights, tri_ng, tri_eps)
    c0 = cycles()
    blocker, _t, _b0, _b1, _b2 = intersect_bvh(q, sdir, 0.0, t_shadow, tri, True, root, tri_v, node_bounds,
                                               node_info, stack)
    prof[y, P_SHADOW] += cycles() - c0
    if blocker >= 0:
        return L, 1, sel_total
    w = 1.0 if delta_l else K._mis(pdf_l, pdf_b, power)
    s = w / pdf_l
    return ((L[0] + beta[0] * fr * li[0] * s, L[1] + beta[1] * fg * li[1] * s, L[2] + beta[2] * fb * li[2] * s), 1,
            sel_total)


@njit(nogil=True, _nrt=False)          # as integrator.trace_path
def trace_path_profiled(x, y, idx, key, rec_row, scene, film, sampler, settings, stack, ubuf, lobes, prof):
    """integrator.trace_path with the parts timed into prof[y]."""
    tri_v, tri_n, tri_ng, tri_i, tri_eps, node_bounds, node_info = (scene.tri_v, scene.tri_n, scene.tri_ng,
                                                                     scene.tri_i, scene.tri_eps, scene.node_bounds,
                                                                     scene.node_info)
    mat, comp, lights, light_cdf, hittable, background = (scene.mat, scene.comp, scene.lights, scene.light_cdf,
                                                          scene.hittable, scene.background)
    ip, tu, tf = sampler.ip, sampler.tu, sampler.tf
    layout = settings.layout
    opts = settings.opts
    rr_threshold = settings.fopts[F_RR_THRESHOLD]
    rec = film.rec
    nee = opts[O_NEE] != 0
    max_depth = opts[O_MAX_DEPTH]
    power = opts[O_POWER] != 0
    root = opts[O_ROOT]
    light_root = opts[O_LIGHT_ROOT]
    n_lights = lights.shape[0]
    outline = opts[O_OUTLINE_SAMPLES] > 1 and scene.emitter_px[y, x] != 0
    outline_nee = nee and n_lights > 0 and max_depth != 0
    n_camera = layout[LY_CAMERA]
    c0 = cycles()
    sample_block_inline(ip, tu, tf, x, y, idx, 0, K._prefetch_count(layout), key, ubuf)
    K._record(ubuf, 0, n_camera, rec, rec_row)
    c1 = cycles()
    prof[y, P_SAMPLER] += c1 - c0
    top = n_camera
    o, d = K.camera_ray(scene.cam, None, 0.0, layout, ubuf, x, y, film.width, film.height)
    prof[y, P_CAMERA] += cycles() - c1
    L = (0.0, 0.0, 0.0)
    beta = (1.0, 1.0, 1.0)
    prev_delta = True
    prev_pdf = 0.0
    prev_sel = ((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), -1.0)
    skip = -1
    depth = 0
    rays = 0
    truncated = 0
    while True:
        rays += 1
        c0 = cycles()
        tri, t, b0, b1, b2 = intersect_bvh(o, d, 0.0, np.inf, skip, False, root, tri_v, node_bounds, node_info,
                                           stack)
        c1 = cycles()
        prof[y, P_BVH] += c1 - c0
        L = K.collect_emission(o, d, tri, t, depth == 0, nee, prev_delta, prev_pdf, prev_sel, power, light_root, L,
                               beta,
                               tri_v, tri_i, tri_ng, tri_eps, node_bounds, node_info, mat, lights, hittable,
                               background, stack)
        c0 = cycles()
        prof[y, P_EMISSION] += c0 - c1
        if tri < 0 or depth == max_depth:
            break
        if depth >= opts[O_SAFETY_DEPTH]:
            truncated = 1
            break
        m = tri_i[tri, TI_MATERIAL]
        n_comp = int(mat[m, M_COUNT])
        if n_comp == 0:
            break
        comp, first = K.material_lobes(scene, m, tri, b0, b1, b2, lobes)
        k = depth + 1
        p, ngo, ns, front = K.shading_point(tri, b0, b1, b2, d, tri_v, tri_n, tri_ng, tri_i, None, 0.0)
        fs, ft = orthonormal_basis(ns)
        wo = to_local((-d[0], -d[1], -d[2]), fs, ft, ns)
        if wo[2] <= 0.0:
            prof[y, P_SHADING] += cycles() - c0
            break
        eps = tri_eps[tri]
        w_total, n_smooth, transmits = K._lobe_totals(comp, first, n_comp)
        base = K._bounce_base(layout, k)
        count = layout[LY_BLOCK] + (1 if K._roulette_at(layout, k) else 0)
        c1 = cycles()
        prof[y, P_SHADING] += c1 - c0
        if k <= K.PREFETCH_BOUNCES:
            ub = ubuf[base:]
        else:
            sample_block_inline(ip, tu, tf, x, y, idx, base, count, key, ubuf)
            ub = ubuf
        K._record(ub, base, count, rec, rec_row)
        c0 = cycles()
        prof[y, P_SAMPLER] += c0 - c1
        top = base + count
        sel_total = -1.0
        if nee and n_lights > 0 and n_smooth > 0:
            s0 = prof[y, P_SHADOW]
            L, shadow_rays, sel_total = _next_event(layout, power, root, ub, tri, p, ngo, eps, fs, ft, ns, wo, front,
                                         transmits, first, n_comp,
                                         w_total, L, beta, tri_v, tri_ng, tri_eps, node_bounds, node_info, comp,
                                         lights, light_cdf, stack, prof, y)
            rays += shadow_rays
            c1 = cycles()
            prof[y, P_NEE] += c1 - c0 - (prof[y, P_SHADOW] - s0)
            c0 = c1
        if outline:
            L, extra = K.outline_direct_light(L, outline_nee, scene, film, layout, opts, ubuf, x, y, stack, 0.0, lobes)
            rays += extra
            outline = False
            comp, first = K.material_lobes(scene, m, tri, b0, b1, b2, lobes)
            c1 = cycles()
            prof[y, P_OUTLINE] += c1 - c0
            c0 = c1
        ok, wi, wgt, pdf, delta = K.sample_bsdf(comp, layout, ub, first, n_comp, w_total, wo, front, fs, ft, ns,
                                                ngo)
        if not ok:
            prof[y, P_SHADING] += cycles() - c0
            break
        if not delta:
            prev_pdf = pdf
            prev_sel = (p, ngo, sel_total)
        beta = (beta[0] * wgt[0], beta[1] * wgt[1], beta[2] * wgt[2])
        prev_delta = delta
        if K._roulette_at(layout, k):
            beta, survived = K.russian_roulette(beta, ub[layout[LY_BLOCK]], k, opts[O_RR_CAP_DEPTH], rr_threshold)
            if not survived:
                prof[y, P_SHADING] += cycles() - c0
                break
        if not max(beta[0], max(beta[1], beta[2])) > 0.0:
            prof[y, P_SHADING] += cycles() - c0
            break
        o = K._offset(p, ngo, eps, wi)
        d = wi
        skip = tri
        depth += 1
        prof[y, P_SHADING] += cycles() - c0
    if outline:
        c0 = cycles()
        L, extra = K.outline_direct_light(L, outline_nee, scene, film, layout, opts, ubuf, x, y, stack, 0.0, lobes)
        rays += extra
        if outline_nee:
            b1 = K._bounce_base(layout, 1)
            K._record(ubuf[b1:], b1, layout[LY_BLOCK], rec, rec_row)
            top = max(top, b1 + layout[LY_BLOCK])
        prof[y, P_OUTLINE] += cycles() - c0
    return L[0], L[1], L[2], top, truncated, rays


@njit(nogil=True, parallel=True)
def _rows_profiled(y0, y1, j0, j1, scene, film, sampler, settings, stacks, ubufs, lobes, _stacks_owner, _ubufs_owner,
                   _lobes_owner, prof):
    accum = film.accum
    stats = film.stats
    ip, tu, tf = sampler.ip, sampler.tu, sampler.tf
    width = film.width
    for y in prange(y0, y1):
        stack = stacks[y - y0]
        ubuf = ubufs[y - y0]
        lobe_tab = lobes[y - y0]
        for x in range(width):
            c0 = cycles()
            key = randomization_key(ip, x, y)
            c1 = cycles()
            prof[y, P_SAMPLER] += c1 - c0
            prof[y, P_TOTAL] += c1 - c0
            for j in range(j0, j1):
                t0 = cycles()
                idx = pixel_sample_index(ip, tu, tf, x, y, j)
                prof[y, P_SAMPLER] += cycles() - t0
                r, g, b, top, trunc, rays = trace_path_profiled(x, y, idx, key, -1, scene, film, sampler, settings,
                                                                stack, ubuf, lobe_tab, prof)
                c0 = cycles()
                stats[y, S_RAYS] += rays
                stats[y, S_NONFINITE] += K._add_sample(accum, y, x, r, g, b)
                c1 = cycles()
                prof[y, P_FILM] += c1 - c0
                prof[y, P_TOTAL] += c1 - t0


@njit(nogil=True)
def rows_profiled(y0, y1, j0, j1, scene, film, sampler, settings, prof):
    """As integrator.render_rows."""
    n_rows = max(0, y1 - y0)
    stacks = np.empty((n_rows, settings.stack_size), dtype=np.int64)
    ubufs = np.empty((n_rows, K.ubuf_size(settings.layout)), dtype=np.float64)
    lobes = np.empty((n_rows, scene.comp.shape[0], scene.comp.shape[1]), dtype=np.float64)
    _rows_profiled(y0, y1, j0, j1, borrowed(scene), borrowed(film), borrowed(sampler), borrowed(settings),
                   borrowed(stacks), borrowed(ubufs), borrowed(lobes), stacks, ubufs, lobes, prof)


def cycles_per_second():
    @njit
    def read():
        return cycles()
    read()
    t0, c0 = time.perf_counter(), read()
    time.sleep(0.2)
    return (read() - c0) / (time.perf_counter() - t0)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--integrator", default="nee", choices=("path", "nee"))
    ap.add_argument("--sampler", default="sobol")
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args(argv)
    import numba
    numba.set_num_threads(a.threads)
    scene = tracer.cornell_box(a.size, a.size)
    arrays = flatten_scene(scene)
    w, h = arrays.width, arrays.height
    ctx = make_context(a.sampler, None, mapping="per-pixel", seed=0, n=a.spp, width=w, height=h)
    settings = make_settings(arrays.layout(a.integrator, 1).as_array(), nee=a.integrator == "nee", max_depth=None,
                             power=True, safety_depth=SAFETY_DEPTH, rr_cap_depth=RR_CAP_DEPTH, root=arrays.root,
                             light_root=arrays.light_root, stack_size=arrays.bvh_stack_size,
                             rr_threshold=RR_THRESHOLD, outline_samples=OUTLINE_SAMPLES,
                             outline_lattice=lattice_generator(OUTLINE_SAMPLES))
    accum = np.zeros((h, w, 3))
    film = FilmArgs(w, h, accum, np.zeros((h, 5), np.int64), np.zeros((0, 1)), -1, -1)
    prof = np.zeros((h, len(PARTS)), np.int64)
    sa, sm = scene_args(arrays), sampler_args(ctx)
    rows_profiled(0, 0, 0, 0, sa, film, sm, settings, prof)          # compile
    t0 = time.perf_counter()
    rows_profiled(0, h, 0, a.spp, sa, film, sm, settings, prof)
    seconds = time.perf_counter() - t0
    ref = tracer.render(scene, sampler=a.sampler, spp=a.spp, integrator=a.integrator, threads=a.threads)
    same = np.array_equal((accum / a.spp).astype(np.float32), ref.image)
    n = w * h * a.spp
    rays = int(film.stats[:, S_RAYS].sum())
    hz = cycles_per_second()
    tot = prof.sum(axis=0)
    print(f"Cornell box {w}x{h}, {a.spp} spp, {a.integrator}, {a.sampler}, {a.threads} threads: {n} paths, "
          f"{rays / n:.2f} rays/path; instrumented {seconds:.3f} s, render() {ref.seconds:.3f} s; "
          f"image identical to render(): {same}")
    print(f"{'part':10s} {'cycles/path':>12s} {'ns/path':>9s} {'share':>7s}")
    for i, name in enumerate(PARTS[:-1]):
        print(f"{name:10s} {tot[i] / n:12.0f} {tot[i] / n / hz * 1e9:9.0f} {tot[i] / tot[P_TOTAL]:7.1%}")
    other = tot[P_TOTAL] - tot[:P_TOTAL].sum()
    print(f"{'other':10s} {other / n:12.0f} {other / n / hz * 1e9:9.0f} {other / tot[P_TOTAL]:7.1%}")
    print(f"{'total':10s} {tot[P_TOTAL] / n:12.0f} {tot[P_TOTAL] / n / hz * 1e9:9.0f}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
