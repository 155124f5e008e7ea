"""The worker side of a study on a Dask cluster (:mod:`.cluster` is the client side).

Each task function here runs in a worker process: :func:`.cluster._remote` ships
a closure that imports this module there by name and calls ``task_<kind>``,
which checks the worker's tracer sources against the client's fingerprint,
loads the scene once per worker and renders (``study``) or integrates
(``integrate``) one task at a time.  This module sits above :mod:`.study` and
:mod:`.integrate`, which use :mod:`.cluster` to submit their tasks.
"""
from __future__ import annotations

import os
import socket
import tempfile
import threading
import time

from .cluster import _tracer_root

# --------------------------------------------------------------- worker side
_WORKER = {"scenes": {}, "warm": set(), "integrands": {}, "fingerprint": None}
_RENDER_LOCK = threading.Lock()      # one render at a time per worker process
_KERNELS_LOCK = threading.Lock()     # the client's kernels are written once per worker process


def _check_version(expected):
    if _WORKER["fingerprint"] is None:
        from ...base.jit_cache import source_fingerprint
        _WORKER["fingerprint"] = source_fingerprint()
    if _WORKER["fingerprint"] != expected:
        raise RuntimeError(f"worker {socket.gethostname()} runs other tracer sources (fingerprint "
                           f"{_WORKER['fingerprint']} in {_tracer_root()}, the client {expected}); refused")


def _scene(payload):
    scene = _WORKER["scenes"].get(payload["digest"])
    if scene is None:
        from ... import load_scene
        with tempfile.TemporaryDirectory(prefix="sampling-lab-scene-") as d:
            for name, data in payload["files"].items():
                with open(os.path.join(d, name), "wb") as fh:
                    fh.write(data)
            scene = load_scene(os.path.join(d, payload["json"]))
        _WORKER["scenes"] = {payload["digest"]: scene}      # keep only the current scene
    return scene


def _worker_threads():
    try:
        from distributed import get_worker
        w = get_worker()
        n = getattr(w, "nthreads", None) or w.state.nthreads
    except (ImportError, ValueError, AttributeError):
        n = 1
    import numba
    return max(1, min(int(n), int(numba.config.NUMBA_NUM_THREADS)))


def _opts(opts):
    """The render options on this worker: threads = the worker's thread count unless given
    (and never more than this worker's Numba allows)."""
    import numba
    render = opts["render"]
    threads = min(int(render.get("threads") or _worker_threads()), int(numba.config.NUMBA_NUM_THREADS))
    return dict(opts, render=dict(render, threads=threads))


def _spec(task):
    """The study curve (study.Series) of a task's plain values."""
    from .study import Series
    return Series.from_task(task)


def _sampler_spec(fields):
    """The SamplerSpec of an ``integrate`` task's plain values (:func:`_fields`)."""
    from ..common.sampler_spec import SamplerSpec
    return SamplerSpec(*fields)


def _warm(scene, series, spp, opts):
    from . import study
    key = (series, tuple(sorted(opts["render"].items())), bool(opts["same_pattern"]))
    if key not in _WORKER["warm"]:
        study.warm_up(scene, series, spp, opts)
        _WORKER["warm"].add(key)


def _receive_kernels(bundle):
    """Write the client's compiled kernels into this worker's cache, once per process, in
    its first task (a reference split or the warm-up); returns how many files were new here
    then (the same number on later calls)."""
    with _KERNELS_LOCK:
        if bundle is not None and "kernel_files_received" not in _WORKER:
            from ...base import jit_cache, kernel_bundle
            _WORKER["kernel_files_received"] = kernel_bundle.unpack(bundle, jit_cache.configure())
        return _WORKER.get("kernel_files_received", 0)


def _render_kernel_compiles():
    from ...kernel.integrator import render_rows
    return int(sum(render_rows.stats.cache_misses.values()))


def task_warm(expected, payload, pairs, spp, opts, kernels=None):
    _check_version(expected)
    t0 = time.perf_counter()
    with _RENDER_LOCK:
        received = _receive_kernels(kernels)
        scene, opts = _scene(payload), _opts(opts)
        for pair in pairs:
            _warm(scene, _spec(pair), spp, opts)
        compiled = _render_kernel_compiles()
    return {"worker": socket.gethostname(), "seconds": time.perf_counter() - t0,
            "kernel_files_received": received, "render_kernel_compiled": compiled > 0}


def task_reference(expected, payload, pair, per, k, opts, kernels=None):
    from . import study
    _check_version(expected)
    scene, opts = _scene(payload), _opts(opts)
    with _RENDER_LOCK:
        _receive_kernels(kernels)
        return study.reference_split(scene, _spec(pair), per, k, opts)


def task_render(expected, payload, pair, spp, seed, opts, ref_image, crop_box, kernels=None):
    from . import study
    _check_version(expected)
    scene, opts, spec = _scene(payload), _opts(opts), _spec(pair)
    with _RENDER_LOCK:
        _receive_kernels(kernels)          # a worker that joined (or restarted) after the warm-up
        _warm(scene, spec, spp, opts)
        return study.render_row(scene, spec, spp, seed, opts, ref_image, crop_box)


def task_replicate(expected, integrand_args, pair, n, seed, construction_seed=None, kernels=None):
    from . import integrate
    _check_version(expected)
    _receive_kernels(kernels)
    f = _WORKER["integrands"].get(integrand_args)
    if f is None:
        from .integrands import integrand
        name, dims, a, u = integrand_args
        f = integrand(name, dims, a=a, u=u)
        _WORKER["integrands"] = {integrand_args: f}
    return integrate.replicate(f, _sampler_spec(pair), n, seed, construction_seed=construction_seed)
