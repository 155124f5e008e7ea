"""Profile (not a test): the render kernel under Linux ``perf``, with Numba's
compiled functions named.

Usage::

    perf record -e cpu-clock -F 4000 -o perf.data \\
        .venv/bin/python scripts/perf_kernel.py [--size 256] [--spp 16] [--threads 1]
    perf report -i perf.data --no-children --sort dso,sym

Numba's machine code lives in anonymous memory, so ``perf`` shows bare
addresses.  This script renders the Cornell box once to compile the kernels
-- in a fresh cache folder, so that the object code is in memory (a kernel
loaded from Numba's cache keeps none) -- then writes ``/tmp/perf-PID.map``
(perf's format for JIT code: start, size, name per line; the sizes from the
object code's symbol table through ``nm``), then renders the timed passes.
Functions inlined into others (the steps of ``integrator.trace_path``) are
counted in their caller; libm calls (``sincos``, ``atan2``) appear under
their own names.

It reads Numba internals (``CodeLibrary._get_compiled_object``, the JIT
engine's ``get_function_address``) that are not a public API: checked with
numba 0.61-0.68.
"""
import argparse
import atexit
import os
import shutil
import subprocess
import sys
import tempfile
import time


def _symbols(lib):
    """(address, size, name) of the functions defined in one Numba code library."""
    try:
        data = lib._get_compiled_object()
    except RuntimeError:                 # loaded from the cache: no object code kept
        return []
    with tempfile.NamedTemporaryFile(suffix=".o", delete=False) as f:
        f.write(data)
    try:
        out = subprocess.run(["nm", "-S", "--defined-only", f.name], capture_output=True, text=True).stdout
    finally:
        os.unlink(f.name)
    found = []
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[2] in ("t", "T"):
            address = lib._codegen._engine.get_function_address(parts[3])
            if address:
                found.append((address, int(parts[1], 16), parts[3]))
    return found


def write_perf_map():
    """Write /tmp/perf-<pid>.map for every compiled overload; returns the symbols written."""
    import gc

    from numba.core.registry import CPUDispatcher
    seen, symbols = set(), set()
    for obj in gc.get_objects():
        if isinstance(obj, CPUDispatcher):
            for cres in obj.overloads.values():
                if id(cres.library) not in seen:
                    seen.add(id(cres.library))
                    symbols.update(_symbols(cres.library))
    path = f"/tmp/perf-{os.getpid()}.map"
    with open(path, "w") as fh:
        fh.writelines(f"{a:x} {s:x} {n}\n" for a, s, n in sorted(symbols))
    return sorted(symbols), path


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args(argv)
    # A fresh cache folder: compiled here, the object code stays in memory (see the module).
    cache = tempfile.mkdtemp(prefix="sampling-lab-perf-")
    atexit.register(shutil.rmtree, cache, True)
    os.environ["SAMPLING_LAB_CACHE_DIR"] = cache
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    import tracer
    from tracer.experiments.studies.study import small_scene
    scene = tracer.cornell_box(args.size, args.size)
    tracer.render(small_scene(scene, 8), spp=1, integrator="nee", threads=args.threads)
    symbols, path = write_perf_map()
    kernels = [n for _a, _s, n in symbols if "trace_path" in n]
    if not kernels:
        sys.exit("perf_kernel: no compiled trace_path found (was the kernel loaded from a cache?)")
    print(f"{len(symbols)} JIT symbols in {path}", flush=True)
    t0 = time.perf_counter()
    for _ in range(args.repeats):
        tracer.render(scene, spp=args.spp, integrator="nee", threads=args.threads)
    print(f"{args.repeats} renders of {args.size}^2 x {args.spp} spp, {args.threads} thread(s): "
          f"{time.perf_counter() - t0:.3f} s")


if __name__ == "__main__":
    main()
