"""Saying so when the renderer's kernels are compiled (the first run in a new cache).

A cold compile of the render kernel takes minutes (Numba compiles it once per
version of the sources, :mod:`tracer.base.jit_cache`); without a word the first run
looks hung.  Before the first render of a process, :func:`starting` checks
whether Numba's cache holds the render kernel (its index file with an entry for
these sources) and, if not, tells :data:`announce` at once how long that takes
on this machine; :func:`finished` then says how long it took and records it in
the cache base folder, so the next compile's estimate is this machine's own.

The CLI sets :data:`announce` to a line on stderr; library use stays silent
(Blender shows its own "compiling kernels" status).  Numba-free at import.
"""
from __future__ import annotations

import json
import math
import os
import time

announce = None          # callable(line) told before and after a cold compile, or None
RECORD = "compile-seconds.json"      # in the cache base folder: the last cold compile's seconds
# Measured on a 2-core AMD EPYC: a cold compile of the renderer (render kernel, sampler entries,
# the first sampler) takes about 160 s of CPU (163 s; 313 s of wall time with a load average of
# 4.5 on the 2 cores).  Numba compiles on one core, so the wall time is the CPU time times the
# number of processes sharing a core (the load average per core, when above 1): 160 s x 2.25 =
# 360 s predicted those 313 s.  A core's own speed is not known in advance (a short Python speed
# probe varied 3x between runs on the same shared machine), hence a range around the estimate.
REFERENCE_COMPILE_SECONDS = 160.0
RANGE = (0.75, 1.5)       # the range stated around the estimate: other cores are slower or faster


def _sharing():
    """How many runnable processes share each core now (1 when idle or unknown)."""
    try:
        return max(1.0, os.getloadavg()[0] / (os.cpu_count() or 1))
    except (AttributeError, OSError):
        return 1.0


def kernel_cached(dispatcher):
    """True when Numba's cache holds ``dispatcher`` (an index file with entries valid for its
    source), False when the next call compiles it, None when that cannot be told."""
    try:
        return bool(dispatcher._cache._cache_file._load_index())
    except Exception:             # noqa: BLE001 -- Numba internals: unknown rather than wrong
        return None


def _record_path():
    """The record file: in the cache base (the folder above the keyed folder), else the cache folder."""
    folder = os.environ.get("NUMBA_CACHE_DIR")
    if not folder:
        return None
    from .jit_cache import _is_fingerprint
    name = os.path.basename(os.path.normpath(folder))
    return os.path.join(os.path.dirname(os.path.normpath(folder)) if _is_fingerprint(name) else folder, RECORD)


def last_seconds():
    """Seconds of the last cold compile recorded on this machine, or None."""
    path = _record_path()
    try:
        with open(path, encoding="utf-8") as fh:
            value = float(json.load(fh)["seconds"])
        return value if value > 0 else None
    except (TypeError, OSError, ValueError, KeyError):
        return None


def _duration(seconds):
    if seconds < 90:
        return f"{seconds:.0f} s"
    return f"{seconds / 60:.0f} minutes" if seconds >= 150 else f"{seconds / 60:.1f} minutes"


def _span(lo, hi):
    """``"2-4 minutes"``, ``"40-80 s"``."""
    if hi < 90:
        return f"{lo:.0f}-{hi:.0f} s"
    return f"{max(1, math.floor(lo / 60))}-{math.ceil(hi / 60)} minutes"


def estimate():
    """How long a cold compile takes here: this machine's last one where recorded, else the
    reference compile's CPU time times :func:`_sharing`, as a range (:data:`RANGE`)."""
    last = last_seconds()
    if last is not None:
        return f"about {_duration(last)} on this machine, as its last compile took"
    seconds = REFERENCE_COMPILE_SECONDS * _sharing()
    return f"about {_span(seconds * RANGE[0], seconds * RANGE[1])} on this machine"


def starting(dispatcher):
    """Before the first render of a process: announce a cold compile of ``dispatcher``
    (the render kernel) and return the start time, or None when it is cached (or silent)."""
    if announce is None or kernel_cached(dispatcher) is not False:
        return None
    announce(f"compiling the renderer's kernels (first run with this version; {estimate()}, once)")
    return time.perf_counter()


def finished(t0):
    """After the compile that :func:`starting` announced: say how long it took and record it."""
    if t0 is None:
        return
    seconds = time.perf_counter() - t0
    if announce is not None:
        announce(f"compiled the renderer's kernels in {_duration(seconds)} (later runs load them from the cache)")
    path = _record_path()
    if path:
        tmp = f"{path}.{os.getpid()}.tmp"
        try:
            with open(tmp, "w", encoding="utf-8") as fh:
                json.dump({"seconds": round(seconds, 1)}, fh)
            os.replace(tmp, path)          # atomic: a concurrent reader sees the old or the new record
        except OSError:
            pass
