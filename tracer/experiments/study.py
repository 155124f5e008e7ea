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
independent renders whose spread estimates the reference's own MSE, each kept
in DIR/reference_splits as soon as it is finished so that an interrupted run
resumes it, reused by later runs; rows are scored against the stored float32
image), or ``cycles`` (rendered by Blender Cycles through bpy, needs a
``.blend`` SCENE; Cycles then also renders the .blend at every spp for every
seed, timed in a warmed-up server process, into ``DIR/cycles.csv`` and
``summary["peers"]``, and the error plots show its curve next to the
samplers').  Points where the measured MSE is below 4x the reference's
estimated MSE are left out of the slope fit (they measure the reference's noise).

``client=`` (a ``distributed.Client``) or ``cluster=`` (``tcp://host:port``,
``local:N``) runs every render and reference split as a Dask task
(:mod:`.cluster`); without them everything runs in this process.
"""
from __future__ import annotations

import dataclasses
import math
import os
import shutil
import socket
import time

import numpy as np

from . import sources
from .error_estimates import StudyEstimates, estimate_arrays
from .metrics import image_errors
from .runner import Cancelled, add_predictions, series_summary, stats_row, stop_check
from .store import ResultTable, atomic_write_bytes, check_run_config, read_json, write_json

RESULT_COLUMNS = ["sampler", "randomize", "options", "spp", "seed", "seconds", "rmse", "relmse", "bias",
                  "samples_per_s", "threads", "mapping", "integrator", "dimensions", "worker"]
REFERENCE_SPLITS = 4
REFERENCE_SEED = 7919
# Reference candidates by family, tried in order: the first whose family the study does not use.
_REFERENCE_CANDIDATES = (("halton", "owen", "halton"), ("sobol", "owen", "sobol"), ("random", None, "random"),
                         ("lattice", "cranley-patterson", "lattice"))
def family(sampler):
    """The sampler's construction family (its catalogue entry's ``family``)."""
    try:
        return sources.sampler_info(sampler).get("family") or sampler
    except ValueError:
        return sampler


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
    options = dict(spec.options_dict, **({"decorrelate": False} if opts.get("same_pattern") else {}))
    extra = {"sampler_options": options} if options else {}
    return render(scene, sampler=spec.sampler, randomize=spec.randomize, spp=int(spp), seed=int(seed),
                  integrator=opts["integrator"], max_depth=opts["max_depth"], mapping=opts["mapping"],
                  threads=opts["threads"], cancel=None if cancel is None else _CancelFlag(stop_check(cancel)),
                  moments=True, **extra)


def render_row(scene, spec, spp, seed, opts, ref_image, crop_box=None, cancel=None):
    """One study render scored against ``ref_image``: {"row": ..., "crop": ...}, or None when cancelled.

    The same function runs in-process and on a Dask worker (``cluster``), so a
    row's numbers do not depend on where it was rendered (only ``seconds``,
    ``samples_per_s``, ``threads`` and ``worker`` do).
    """
    res = _render(scene, spec, spp, seed, opts, cancel=cancel)
    if getattr(res, "cancelled", False):
        return None                   # a render cut short is not a valid row
    image = np.asarray(res.image, np.float64)
    err = image_errors(image, ref_image)
    row = {"sampler": spec.sampler, "randomize": spec.randomize, "options": spec.options_text, "spp": int(spp),
           "seed": int(seed),
           "seconds": float(res.seconds), "rmse": err["rmse"], "relmse": err["relmse"], "bias": err["bias"],
           "samples_per_s": float(res.samples_per_second), "threads": _thread_count(opts["threads"]),
           "mapping": opts["mapping"], "integrator": opts["integrator"],
           "dimensions": int(getattr(res, "dims_used", 0)), "worker": socket.gethostname()}
    crop = None
    if crop_box is not None:
        cx, cy, cw, ch = crop_box
        crop = np.asarray(image[cy:cy + ch, cx:cx + cw], np.float32)
    return {"row": row, "crop": crop, "estimates": estimate_arrays(res)}


def warm_up(scene, spec, spp, opts):
    """A tiny render that compiles (or loads from the Numba cache) the kernels of ``spec``."""
    _render(small_scene(scene, 8), spec, spp, 0, opts)


class LocalExecutor:
    """Runs the study's renders in this process, one after the other (no ``--cluster``)."""

    workers = 1
    remote = False

    def __init__(self, scene, opts, cancel=None):
        self.scene, self.opts, self.cancel = scene, opts, cancel
        self.stop = stop_check(cancel)

    def reference_splits(self, spec, per, splits):
        for k in splits:
            if self.stop():
                raise Cancelled
            yield k, reference_split(self.scene, spec, per, k, self.opts)

    def warm(self, specs, spp, progress=None):
        for k, spec in enumerate(specs):
            if progress:
                progress(k, len(specs), f"warming up sampler {spec.label} (compiling on first use)")
            warm_up(self.scene, spec, spp, self.opts)

    def share_reference(self, image):
        self.ref_image = image

    def renders(self, items, crop_for):
        """Yield ((spec, spp, seed), result of :func:`render_row`) for each item."""
        for spec, spp, seed in items:
            if self.stop():
                raise Cancelled
            out = render_row(self.scene, spec, spp, seed, self.opts, self.ref_image, crop_for(spec, spp, seed),
                             cancel=self.cancel)
            if out is None or self.stop():
                raise Cancelled
            yield (spec, spp, seed), out

    def close(self):
        pass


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


def _split_path(folder, k):
    return os.path.join(folder, f"split{k}.npz")


def _save_split(folder, k, image, seconds):
    import io
    buf = io.BytesIO()
    np.savez(buf, image=np.asarray(image, np.float64), seconds=np.float64(seconds))
    atomic_write_bytes(_split_path(folder, k), buf.getvalue())


def _load_split(folder, k):
    with np.load(_split_path(folder, k), allow_pickle=False) as z:
        return np.asarray(z["image"], np.float64), float(z["seconds"])


def _split_folder(outdir, want):
    """DIR/reference_splits holding the finished splits of the reference ``want`` (others removed)."""
    folder = os.path.join(outdir, "reference_splits")
    meta = os.path.join(folder, "splits.json")
    if os.path.isdir(folder) and not (os.path.exists(meta) and read_json(meta) == want):
        shutil.rmtree(folder)           # splits of another reference (scene, spp, size...)
    if not os.path.exists(meta):
        os.makedirs(folder, exist_ok=True)
        write_json(meta, want)
    return folder


def reference_split(scene, spec, per, k, opts):
    """Split ``k`` of an automatic reference: (float64 image, render seconds)."""
    res = _render(scene, spec, per, REFERENCE_SEED + k, dict(opts, same_pattern=False))   # decorrelated
    return np.asarray(res.image, np.float64), float(res.seconds)


def auto_reference(scene, specs, outdir, spp, opts, progress=None, cancel=None, executor=None):
    """Render (or reuse) DIR/reference.exr; return (image, info).

    The K splits are independent renders (seeds 7919 + k); each finished one is
    kept in ``DIR/reference_splits`` (atomically), so an interrupted run resumes
    with the splits still missing.  The image returned is the one read back
    from reference.exr (float32): a fresh run and a resumed run score against
    exactly the same stored values.
    """
    from .. import write_exr
    executor = executor or LocalExecutor(scene, opts, cancel)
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
    folder = _split_folder(outdir, want)
    per = max(1, int(math.ceil(spp / REFERENCE_SPLITS)))
    missing = [k for k in range(REFERENCE_SPLITS) if not os.path.exists(_split_path(folder, k))]
    have = REFERENCE_SPLITS - len(missing)
    text = f"reference {spec.label} {per} spp x {REFERENCE_SPLITS}"
    if progress:
        progress(have, REFERENCE_SPLITS, text + (f" ({have} kept)" if have else ""))
    for k, (image, secs) in executor.reference_splits(spec, per, missing):
        _save_split(folder, k, image, secs)
        have += 1
        if progress:
            progress(have, REFERENCE_SPLITS, f"{text} (split {k + 1} done)")
    splits = [_load_split(folder, k) for k in range(REFERENCE_SPLITS)]
    stack = np.stack([im for im, _ in splits])
    secs = float(sum(t for _, t in splits))
    image = stack.mean(axis=0)
    # Variance of the mean of K independent renders, per pixel/channel, averaged: the reference's MSE.
    mse_est = float(np.mean(stack.var(axis=0, ddof=1)) / REFERENCE_SPLITS)
    meta = dict(want, spp=int(spp), rendered_spp=per * REFERENCE_SPLITS, seconds=secs, mse_estimate=mse_est)
    write_exr(path, image.astype(np.float32), {"sampler": spec.sampler, "randomize": spec.randomize,
                                               "spp": per * REFERENCE_SPLITS, "seed": REFERENCE_SEED,
                                               "integrator": opts["integrator"], "seconds": secs})
    write_json(meta_path, meta)
    shutil.rmtree(folder, ignore_errors=True)
    stored, _ = load_reference_exr(path, scene)      # score against exactly what is stored
    return stored, meta


def cycles_reference(scene_path, outdir, spp, opts, width):
    from .cycles import render_cycles_reference
    path = os.path.join(outdir, "reference.exr")
    # its own seed: the timed Cycles renders (seeds 0..R-1) are independent of it
    render_cycles_reference(scene_path, path, spp=spp, max_depth=opts["max_depth"], width=width, seed=REFERENCE_SEED)
    return path


CYCLES_COLUMNS = ["renderer", "sampler", "randomize", "spp", "seed", "seconds", "rmse", "relmse", "bias",
                  "samples_per_s", "threads"]


def cycles_timings(scene_path, scene, spps, seeds, outdir, opts, ref_image, nthreads, cancel=None, progress=None):
    """Cycles' own error-vs-seconds curve for ``--reference cycles``: Cycles renders the .blend at
    every spp for seeds 0..R-1 in a warmed-up server (its first render not timed; ``seconds`` is
    the render call), each scored against the reference like our rows; ``DIR/cycles.csv``
    (resumed like results.csv).  Returns the table's rows."""
    from .cycles import cycles_server
    from .. import read_exr
    table = ResultTable(os.path.join(outdir, "cycles.csv"), CYCLES_COLUMNS, ["spp", "seed"],
                        types={"renderer": str, "sampler": str, "randomize": str, "spp": int, "seed": int,
                               "threads": int})
    todo = [(spp, seed) for spp in spps for seed in range(seeds) if not table.has(spp=spp, seed=seed)]
    if not todo:
        return table.rows
    stop = stop_check(cancel)
    bounces = 1024 if opts["max_depth"] is None else max(int(opts["max_depth"]) - 1, 0)
    w, h = scene.camera.width, scene.camera.height
    with cycles_server(scene_path, width=w, height=h, bounces=bounces, threads=nthreads) as cyc:
        pattern = str(cyc.info.get("pattern", "")).lower()
        for i, (spp, seed) in enumerate(todo):
            if stop():
                raise Cancelled
            out = os.path.join(outdir, "cycles_timing.exr")
            reply = cyc.render(spp, seed, out)
            image, _ = read_exr(out)
            os.unlink(out)
            err = image_errors(np.asarray(image, np.float64), ref_image)
            table.add({"renderer": "cycles", "sampler": "cycles", "randomize": pattern, "spp": spp, "seed": seed,
                       "seconds": float(reply["seconds"]), "rmse": err["rmse"], "relmse": err["relmse"],
                       "bias": err["bias"], "samples_per_s": w * h * spp / float(reply["seconds"]),
                       "threads": int(reply["threads"])})
            if progress:
                progress(i + 1, len(todo), f"cycles spp={spp} seed={seed}")
    return table.rows


def default_crop(scene, size=64):
    w, h = scene.camera.width, scene.camera.height
    s = min(size, w, h)
    return ((w - s) // 2, (h - s) // 2, s, s)


def _open_study_folder(outdir, overwrite, scene, scene_id, opts, reference):
    """Create/check DIR (run.json) and open its results table."""
    os.makedirs(outdir, exist_ok=True)
    if overwrite:
        for name in ("results.csv", "run.json", "summary.json"):
            p = os.path.join(outdir, name)
            if os.path.exists(p):
                os.unlink(p)
    check_run_config(outdir, {"command": "study",
                              "fixed": {"scene": scene_id, "width": scene.camera.width,
                                        "height": scene.camera.height, "integrator": opts["integrator"],
                                        "max_depth": opts["max_depth"], "mapping": opts["mapping"],
                                        "same_pattern": opts["same_pattern"],
                                        "reference": reference if reference in ("auto", "cycles")
                                        else os.path.abspath(reference)}})
    return ResultTable(os.path.join(outdir, "results.csv"), RESULT_COLUMNS,
                       ["sampler", "randomize", "options", "spp", "seed"],
                       types={"sampler": str, "randomize": str, "options": str, "spp": int, "seed": int,
                              "threads": int, "mapping": str, "integrator": str, "dimensions": int, "worker": str},
                       defaults={"worker": "", "options": ""})


def _executor(scene, opts, cancel, client, cluster, progress):
    if client is None and cluster is None:
        return LocalExecutor(scene, opts, cancel)
    from .cluster import StudyCluster
    return StudyCluster(scene, opts, cancel=cancel, client=client, address=cluster, progress=progress)


def run_study(scene, specs, spps, seeds, outdir, *, reference="auto", reference_spp=None, scene_path=None,
              integrator="path", max_depth=None, mapping="per-pixel", same_pattern=False, threads=None, crop=None,
              crop_spp=None,
              target_rmse=None, level=0.95, plots=True, progress=None, cancel=None, overwrite=False, warmup=True,
              client=None, cluster=None):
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
    client : distributed.Client, optional
        Run every render (and the reference's splits) as a task on this Dask
        cluster; rows are written here as results arrive (see ``cluster``).
    cluster : str, optional
        ``tcp://host:port`` of a running scheduler or ``local:N`` (a local
        cluster of N one-thread workers, started and stopped for this run).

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
    if cluster is not None or client is not None:
        from .cluster import check_cluster_args
        check_cluster_args(cluster, client)
    scene_id = os.path.abspath(scene_path) if scene_path else scene.source
    opts = {"integrator": integrator, "max_depth": max_depth, "mapping": mapping, "threads": threads,
            "scene_id": scene_id, "same_pattern": bool(same_pattern)}
    # A cluster is reached and its workers checked before DIR is touched (a refused run leaves no state).
    executor = _executor(scene, opts, cancel, client, cluster, progress)
    try:
        table = _open_study_folder(outdir, overwrite, scene, scene_id, opts, reference)
    except BaseException:
        executor.close()
        raise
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
    peer_rows = []
    try:
        t0 = time.perf_counter()
        if reference == "auto":
            rspp = reference_spp or max(16 * max(spps), 256)
            ref_image, ref_info = auto_reference(scene, specs, outdir, rspp, opts, progress, cancel, executor)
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
        pending = [(s, p, r) for s, p, r in todo
                   if not table.has(sampler=s.sampler, randomize=s.randomize, options=s.options_text, spp=p, seed=r)]
        done = total - len(pending)
        if warmup and pending:
            t0 = time.perf_counter()
            executor.warm([s for s in specs if any(s == q for q, _, _ in pending)], min(spps), progress)
            timings["warmup"] = time.perf_counter() - t0
        executor.share_reference(ref_image)
        if progress:
            progress(done, total, f"{len(pending)} renders to go" + (f" on {executor.workers} workers"
                                                                     if executor.remote else ""))

        def crop_for(spec, spp, seed):
            return crop if seed == 0 and spp == crop_spp else None

        for (spec, spp, seed), out in executor.renders(pending, crop_for):
            t_over = time.perf_counter()
            row = out["row"]
            if table.has(sampler=spec.sampler, randomize=spec.randomize, options=spec.options_text, spp=spp,
                         seed=seed):
                continue              # a task a scheduler ran twice: the first row stays
            # the row last: a study killed in between re-renders it on resume, so no finished
            # row ever lacks its estimate file or its crop
            estimates.add(spec, spp, seed, out["estimates"])
            if out["crop"] is not None:
                _save_crop(crops_dir, spec, spp, out["crop"])
            table.add(row)
            timings["render"] += float(row["seconds"])
            timings["overhead"] += time.perf_counter() - t_over
            done += 1
            if progress:
                where = f" on {row['worker']}" if executor.remote else ""
                progress(done, total, f"{spec.label} spp={spp} seed={seed}{where}")
        if progress:
            progress(done, total, "done")
        if reference == "cycles":
            peer_rows = cycles_timings(scene_path, scene, spps, seeds, outdir, opts, ref_image, nthreads,
                                       cancel=cancel, progress=progress)
        complete = True
    except Cancelled:
        pass
    finally:
        executor.close()
        t_over = time.perf_counter()
        summary = _summarize(table, specs, spps, seeds, level, ref_info, target_rmse, complete, crop, crop_spp,
                             nthreads, opts, peer_rows)
        summary["run"]["cluster"] = ({"address": cluster or "client", "workers": executor.workers}
                                     if executor.remote else None)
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
    return os.path.join(folder, f"{spec.file_stem}_spp{spp}.npy")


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
        groups.setdefault((r["sampler"], r["randomize"], r.get("options", ""), int(r["spp"])), []).append(r)
    out = []
    for (s, rnd, options, spp), rs in sorted(groups.items()):
        mse = np.array([float(r["rmse"]) ** 2 for r in rs])
        bias = np.array([float(r["bias"]) for r in rs])
        st = stats_row(bias, 0.0, level=level, squared_errors=mse)
        st["bias"] = float(np.mean(bias))
        row = {"sampler": s, "randomize": rnd, "options": options, "spp": spp,
               "seconds": float(np.mean([float(r["seconds"]) for r in rs])),
               "relmse": float(np.mean([float(r["relmse"]) for r in rs])),
               "samples_per_s": float(np.mean([float(r["samples_per_s"]) for r in rs]))}
        row.update(st)
        if len(rs) > 1:
            row["log_rmse_se"] = float(np.std(mse, ddof=1) / (2 * math.sqrt(len(rs)) * np.mean(mse))) \
                if np.mean(mse) > 0 else float("nan")
        out.append(row)
    return out


def _summarize(table, specs, spps, seeds, level, ref_info, target_rmse, complete, crop, crop_spp, nthreads, opts,
               peer_rows=()):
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
    if peer_rows:
        # Cycles' curve (--reference cycles): under "peers", not a "sampler:randomize" entry
        out["peers"] = series_summary(aggregate(peer_rows, level), xcol="spp", level=level,
                                      extra=("relmse", "samples_per_s", "replicates"))
    return out


study = run_study         # ``study(scene, specs, spps, seeds, outdir, client=...)`` from Python
