"""Convergence study on renders: error vs spp and vs seconds, per sampler, over seeds.

``python -m tracer study SCENE --samplers ... --spp ... --seeds R [--reference REF.exr|auto|cycles] -o DIR``

Every (sampler, spp, seed) render becomes one row of ``DIR/results.csv``
(written atomically as soon as it is finished; a re-run skips finished rows).
``DIR/summary.json`` holds, per ``sampler:randomize``, the fitted slope of log
RMSE vs log spp with its confidence interval, the error at every spp with a
band over seeds, efficiency 1/(MSE * seconds) and the spp and seconds
predicted to reach a target RMSE.

Timing: ``seconds`` is the renderer's own render time (JIT compilation and
scene loading excluded); every sampler is warmed first by a tiny render, and
each row records the thread count.

Reference: ``REF.exr`` (given), ``auto`` (rendered once into DIR/reference.exr
with a randomized sampler of a family the study does not use, as K = 4
independent renders whose spread estimates the reference's own MSE, reused by
later runs), or ``cycles`` (rendered by Blender Cycles through bpy, needs a
``.blend`` SCENE).  Points where the measured MSE is below 4x the reference's
estimated MSE are left out of the slope fit (they measure the reference's noise).
"""
from __future__ import annotations

import dataclasses
import math
import os
import time

import numpy as np

from . import sources
from .error_estimates import StudyEstimates
from .metrics import image_errors
from .runner import Cancelled, add_predictions, series_summary, stats_row, stop_check
from .store import ResultTable, atomic_write_bytes, check_run_config, read_json, write_json

RESULT_COLUMNS = ["sampler", "randomize", "spp", "seed", "seconds", "rmse", "relmse", "bias", "samples_per_s",
                  "threads", "mapping", "integrator", "dimensions"]
REFERENCE_SPLITS = 4
# Reference candidates by family, tried in order: the first whose family the study does not use.
_REFERENCE_CANDIDATES = (("halton", "owen", "halton"), ("sobol", "owen", "sobol"), ("random", None, "random"),
                         ("lattice", "cranley-patterson", "lattice"))
_FAMILIES = {"halton": "halton", "hammersley": "halton", "sobol": "sobol", "padded": "sobol", "zsobol": "sobol",
             "pmj02": "sobol", "random": "random", "xorshift": "random", "mt19937": "random", "rand15": "random",
             "lattice": "lattice", "stratified": "stratified", "latin-hypercube": "stratified",
             "cmj": "stratified"}


def family(sampler):
    return _FAMILIES.get(sampler, sampler)


def small_scene(scene, width, height=None):
    """A copy of ``scene`` rendered at ``width`` x ``height`` pixels (same film rectangle)."""
    height = height or max(1, round(width * scene.camera.height / scene.camera.width))
    cam = dataclasses.replace(scene.camera, width=int(width), height=int(height))
    return dataclasses.replace(scene, camera=cam)


def _thread_count(threads):
    if threads:
        return int(threads)
    try:
        import numba
        return int(numba.get_num_threads())
    except Exception:  # pragma: no cover - numba always present with the tracer
        return os.cpu_count() or 1


def choose_reference_spec(specs):
    used = {family(s.sampler) for s in specs}
    for name, rnd, fam in _REFERENCE_CANDIDATES:
        if fam not in used:
            try:
                return sources.resolve(name, rnd)
            except ValueError:
                continue
    return sources.resolve("random", None)


class _CancelFlag:
    """Adapts any stop callable to the renderer's ``cancel.is_set()``."""

    def __init__(self, stop):
        self.is_set = stop


def _render(scene, spec, spp, seed, opts, cancel=None):
    from .. import render
    extra = {"sampler_options": {"decorrelate": False}} if opts.get("same_pattern") else {}
    return render(scene, sampler=spec.sampler, randomize=spec.randomize, spp=int(spp), seed=int(seed),
                  integrator=opts["integrator"], max_depth=opts["max_depth"], mapping=opts["mapping"],
                  threads=opts["threads"], cancel=None if cancel is None else _CancelFlag(stop_check(cancel)),
                  moments=True, **extra)


def load_reference_exr(path, scene):
    from .. import read_exr
    if not os.path.exists(path):
        raise ValueError(f"--reference {path}: no such file")
    image, header = read_exr(path)
    image = np.asarray(image, np.float64)[..., :3]
    want = (scene.camera.height, scene.camera.width)
    if image.shape[:2] != want:
        raise ValueError(f"--reference {path}: image is {image.shape[1]}x{image.shape[0]}, "
                         f"the scene renders {want[1]}x{want[0]}")
    if not np.all(np.isfinite(image)):
        raise ValueError(f"--reference {path}: image holds NaN/Inf values")
    return image, header


def auto_reference(scene, specs, outdir, spp, opts, progress=None, cancel=None):
    """Render (or reuse) DIR/reference.exr; return (image, info)."""
    from .. import write_exr
    spec = choose_reference_spec(specs)
    path = os.path.join(outdir, "reference.exr")
    meta_path = os.path.join(outdir, "reference.json")
    want = {"kind": "auto", "sampler": spec.sampler, "randomize": spec.randomize, "spp": int(spp),
            "splits": REFERENCE_SPLITS, "integrator": opts["integrator"], "max_depth": opts["max_depth"],
            "scene": opts["scene_id"], "width": scene.camera.width, "height": scene.camera.height}
    if os.path.exists(path) and os.path.exists(meta_path):
        meta = read_json(meta_path)
        if all(meta.get(k) == v for k, v in want.items()):
            image, _ = load_reference_exr(path, scene)
            return image, meta
    per = max(1, int(math.ceil(spp / REFERENCE_SPLITS)))
    images, secs = [], 0.0
    stop = stop_check(cancel)
    for k in range(REFERENCE_SPLITS):
        if stop():
            raise Cancelled
        if progress:
            progress(k, REFERENCE_SPLITS, f"reference {spec.label} {per} spp x {REFERENCE_SPLITS} ({k + 1})")
        res = _render(scene, spec, per, 7919 + k, dict(opts, same_pattern=False))   # reference: decorrelated
        images.append(np.asarray(res.image, np.float64))
        secs += res.seconds
    stack = np.stack(images)
    image = stack.mean(axis=0)
    # Variance of the mean of K independent renders, per pixel/channel, averaged: the reference's MSE.
    mse_est = float(np.mean(stack.var(axis=0, ddof=1)) / REFERENCE_SPLITS)
    meta = dict(want, spp=int(spp), rendered_spp=per * REFERENCE_SPLITS, seconds=secs, mse_estimate=mse_est)
    write_exr(path, image.astype(np.float32), {"sampler": spec.sampler, "randomize": spec.randomize,
                                               "spp": per * REFERENCE_SPLITS, "seed": 7919,
                                               "integrator": opts["integrator"], "seconds": secs})
    write_json(meta_path, meta)
    return image, meta


def cycles_reference(scene_path, outdir, spp, opts, width):
    from .cycles import render_cycles_reference
    path = os.path.join(outdir, "reference.exr")
    render_cycles_reference(scene_path, path, spp=spp, max_depth=opts["max_depth"], width=width)
    return path


def default_crop(scene, size=64):
    w, h = scene.camera.width, scene.camera.height
    s = min(size, w, h)
    return ((w - s) // 2, (h - s) // 2, s, s)


def run_study(scene, specs, spps, seeds, outdir, *, reference="auto", reference_spp=None, scene_path=None,
              integrator="path", max_depth=None, mapping="per-pixel", same_pattern=False, threads=None, crop=None,
              crop_spp=None,
              target_rmse=None, level=0.95, plots=True, progress=None, cancel=None, overwrite=False, warmup=True):
    """Run the render convergence study and write results.csv, summary.json, plots into ``outdir``.

    Parameters
    ----------
    scene : Scene
    specs : list of SamplerSpec
    spps : list of int
    seeds : int
        R, the number of independent seeds (0..R-1) per (sampler, spp).
    outdir : str
    reference : str
        A path to an EXR, ``"auto"`` or ``"cycles"``.
    reference_spp : int, optional
        spp of an ``auto``/``cycles`` reference (default max(16 * max spp, 256)).
    scene_path : str, optional
        The scene file (identifies the scene for reuse; the .blend for Cycles).
    integrator, max_depth, mapping, threads :
        Passed to ``tracer.render``.
    same_pattern : bool
        Give every pixel the same sample pattern (the sampler option
        ``decorrelate=False``): error shows as structured aliasing instead of noise.
    crop : (x, y, w, h), optional
        Crop for the image grid (default a centred 64 x 64 square).
    crop_spp : int, optional
        spp shown in the crop grid (default: the largest spp <= 16 in ``spps``).
    target_rmse : float, optional
        RMSE for the predicted cost (default half the smallest measured RMSE).
    level : float
        Confidence level.
    progress, cancel :
        ``progress(done, total, text)``; ``cancel`` callable/Event checked between
        renders and passed to the renderer (a cancelled render is discarded).

    Returns
    -------
    dict
        The summary; ``summary["run"]["complete"]`` is False when stopped early.
    """
    if seeds < 1:
        raise ValueError(f"--seeds must be >= 1, got {seeds}")
    if not specs:
        raise ValueError("--samplers: no sampler given")
    crop = tuple(crop) if crop else default_crop(scene)
    cx, cy, cw, ch = crop
    if cw < 1 or ch < 1 or cx < 0 or cy < 0 or cx + cw > scene.camera.width or cy + ch > scene.camera.height:
        raise ValueError(f"--crop {cx},{cy},{cw},{ch} is outside the {scene.camera.width}x{scene.camera.height} image")
    given_ref = None
    if reference == "cycles":
        if not scene_path or not str(scene_path).endswith(".blend"):
            raise ValueError("--reference cycles needs a .blend SCENE (Cycles renders the same file)")
    elif reference != "auto":
        given_ref, _ = load_reference_exr(reference, scene)     # validate before touching DIR
    os.makedirs(outdir, exist_ok=True)
    if overwrite:
        for name in ("results.csv", "run.json", "summary.json"):
            p = os.path.join(outdir, name)
            if os.path.exists(p):
                os.unlink(p)
    scene_id = os.path.abspath(scene_path) if scene_path else scene.source
    opts = {"integrator": integrator, "max_depth": max_depth, "mapping": mapping, "threads": threads,
            "scene_id": scene_id, "same_pattern": bool(same_pattern)}
    check_run_config(outdir, {"command": "study",
                              "fixed": {"scene": scene_id, "width": scene.camera.width,
                                        "height": scene.camera.height, "integrator": integrator,
                                        "max_depth": max_depth, "mapping": mapping,
                                        "same_pattern": bool(same_pattern),
                                        "reference": reference if reference in ("auto", "cycles")
                                        else os.path.abspath(reference)}})
    table = ResultTable(os.path.join(outdir, "results.csv"), RESULT_COLUMNS, ["sampler", "randomize", "spp", "seed"],
                        types={"sampler": str, "randomize": str, "spp": int, "seed": int, "threads": int,
                               "mapping": str, "integrator": str, "dimensions": int})
    stop = stop_check(cancel)
    nthreads = _thread_count(threads)
    if crop_spp is None:
        small = [s for s in spps if s <= 16]
        crop_spp = max(small) if small else min(spps)
    crops_dir = os.path.join(outdir, "crops")
    timings = {"render": 0.0, "overhead": 0.0, "reference": 0.0, "warmup": 0.0, "plots": 0.0}
    t_start = time.perf_counter()
    ref_info = {}
    complete = False
    summary = None
    try:
        t0 = time.perf_counter()
        if reference == "auto":
            rspp = reference_spp or max(16 * max(spps), 256)
            ref_image, ref_info = auto_reference(scene, specs, outdir, rspp, opts, progress, cancel)
        elif reference == "cycles":
            rspp = reference_spp or max(16 * max(spps), 256)
            path = cycles_reference(scene_path, outdir, rspp, opts, scene.camera.width)
            ref_image, _ = load_reference_exr(path, scene)
            ref_info = {"kind": "cycles", "spp": rspp, "path": path}
        else:
            ref_image = given_ref
            ref_info = {"kind": "file", "path": os.path.abspath(reference)}
        timings["reference"] = time.perf_counter() - t0
        estimates = StudyEstimates(outdir, ref_image, seeds, level=level, crop=crop, crop_spp=crop_spp)
        todo = [(spec, spp, seed) for spec in specs for spp in spps for seed in range(seeds)]
        total = len(todo)
        if warmup:
            t0 = time.perf_counter()
            tiny = small_scene(scene, 8)
            for spec in specs:
                if any(not table.has(sampler=s.sampler, randomize=s.randomize, spp=p, seed=r)
                       for s, p, r in todo if s == spec):
                    _render(tiny, spec, min(spps), 0, opts)
            timings["warmup"] = time.perf_counter() - t0
        done = 0
        for spec, spp, seed in todo:
            if table.has(sampler=spec.sampler, randomize=spec.randomize, spp=spp, seed=seed):
                done += 1
                continue
            if stop():
                raise Cancelled
            if progress:
                progress(done, total, f"{spec.label} spp={spp} seed={seed}")
            res = _render(scene, spec, spp, seed, opts, cancel=cancel)
            if getattr(res, "cancelled", False) or stop():
                raise Cancelled       # a render cut short is not a valid row
            t_over = time.perf_counter()
            image = np.asarray(res.image, np.float64)
            err = image_errors(image, ref_image)
            row = {"sampler": spec.sampler, "randomize": spec.randomize, "spp": spp, "seed": seed,
                   "seconds": float(res.seconds), "rmse": err["rmse"], "relmse": err["relmse"], "bias": err["bias"],
                   "samples_per_s": float(res.samples_per_second), "threads": nthreads, "mapping": mapping,
                   "integrator": integrator, "dimensions": int(getattr(res, "dims_used", 0))}
            table.add(row)
            estimates.add(spec, spp, seed, res)
            if seed == 0 and spp == crop_spp:
                _save_crop(crops_dir, spec, spp, image[cy:cy + ch, cx:cx + cw])
            timings["render"] += float(res.seconds)
            timings["overhead"] += time.perf_counter() - t_over
            done += 1
        if progress:
            progress(done, total, "done")
        complete = True
    except Cancelled:
        pass
    finally:
        t_over = time.perf_counter()
        summary = _summarize(table, specs, spps, seeds, level, ref_info, target_rmse, complete, crop, crop_spp,
                             nthreads, opts)
        write_json(os.path.join(outdir, "summary.json"), summary)
        timings["overhead"] += time.perf_counter() - t_over
    if plots and complete:
        t0 = time.perf_counter()
        from . import plots as plotmod
        names = plotmod.study_plots(summary, outdir)
        crop_list = _load_crops(crops_dir, specs, crop_spp)
        if crop_list:
            crop_list.append(("reference", ref_image[cy:cy + ch, cx:cx + cw]))
            plotmod.crop_grid_plot(crop_list, os.path.join(outdir, "crops.png"),
                                   title=f"crop {cx},{cy} {cw}x{ch} at {crop_spp} spp (seed 0)")
            names.append("crops.png")
        summary["run"]["plots"] = names
        timings["plots"] = time.perf_counter() - t0
        timings["overhead"] += timings["plots"]
    if complete:
        summary["run"]["estimates"] = estimates.finish(specs, spps, plots=plots)
    timings["total"] = time.perf_counter() - t_start
    summary["run"]["timings"] = timings
    summary["run"]["overhead_fraction"] = (timings["overhead"] / timings["render"]) if timings["render"] > 0 else None
    write_json(os.path.join(outdir, "summary.json"), summary)
    return summary


def _crop_path(folder, spec, spp):
    return os.path.join(folder, f"{spec.sampler}_{spec.randomize}_spp{spp}.npy")


def _save_crop(folder, spec, spp, crop):
    import io
    os.makedirs(folder, exist_ok=True)
    buf = io.BytesIO()
    np.save(buf, np.asarray(crop, np.float32), allow_pickle=False)
    atomic_write_bytes(_crop_path(folder, spec, spp), buf.getvalue())


def _load_crops(folder, specs, spp):
    out = []
    for spec in specs:
        p = _crop_path(folder, spec, spp)
        if os.path.exists(p):
            out.append((spec.label, np.load(p, allow_pickle=False)))
    return out


def aggregate(rows, level):
    """Per (sampler, randomize, spp) statistics over seeds from per-render rows."""
    groups = {}
    for r in rows:
        groups.setdefault((r["sampler"], r["randomize"], int(r["spp"])), []).append(r)
    out = []
    for (s, rnd, spp), rs in sorted(groups.items()):
        mse = np.array([float(r["rmse"]) ** 2 for r in rs])
        bias = np.array([float(r["bias"]) for r in rs])
        st = stats_row(bias, 0.0, level=level, squared_errors=mse)
        st["bias"] = float(np.mean(bias))
        row = {"sampler": s, "randomize": rnd, "spp": spp, "seconds": float(np.mean([float(r["seconds"]) for r in rs])),
               "relmse": float(np.mean([float(r["relmse"]) for r in rs])),
               "samples_per_s": float(np.mean([float(r["samples_per_s"]) for r in rs]))}
        row.update(st)
        if len(rs) > 1:
            row["log_rmse_se"] = float(np.std(mse, ddof=1) / (2 * math.sqrt(len(rs)) * np.mean(mse))) \
                if np.mean(mse) > 0 else float("nan")
        out.append(row)
    return out


def _summarize(table, specs, spps, seeds, level, ref_info, target_rmse, complete, crop, crop_spp, nthreads, opts):
    agg = aggregate(table.rows, level)
    ref_mse = ref_info.get("mse_estimate")
    fit_rows = [r for r in agg if not (ref_mse and r["rmse"] ** 2 < 4 * ref_mse)]
    summary = series_summary(fit_rows, xcol="spp", level=level, extra=("relmse", "samples_per_s", "replicates"))
    # Keep every spp in the table (also those left out of the fit) with their error band.
    full = series_summary(agg, xcol="spp", level=level, extra=("relmse", "samples_per_s", "replicates"))
    for label, entry in full.items():
        fitted = summary.get(label)
        if fitted is None:
            entry.update(slope=None, slope_ci=None, fit_note="every spp is below the reference's noise floor")
            summary[label] = entry
        else:
            kept = {p["spp"] for p in fitted["per_spp"]}
            fitted["fit_excluded"] = sorted(set(p["spp"] for p in entry["per_spp"]) - kept)
            fitted["per_spp"] = entry["per_spp"]
            fitted["efficiency"] = entry["efficiency"]
    rm = [r["rmse"] for r in agg if r["rmse"] > 0]
    target = target_rmse or (min(rm) / 2 if rm else None)
    if target:
        add_predictions(summary, xcol="spp", target=target)
    run = {"command": "study", "samplers": [s.label for s in specs], "spp": list(spps), "seeds": seeds,
           "level": level, "reference": ref_info, "complete": complete, "rows": len(table.rows),
           "threads": nthreads, "integrator": opts["integrator"], "mapping": opts["mapping"],
           "max_depth": opts["max_depth"], "same_pattern": opts["same_pattern"], "scene": opts["scene_id"],
           "crop": list(crop), "crop_spp": crop_spp,
           "target_rmse": target}
    out = {"run": run}
    out.update(summary)
    return out
