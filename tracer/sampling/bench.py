"""``python -m tracer bench samplers``: our samplers against scipy.stats.qmc, same process.

Generates 2^20 points in 32 dimensions with ``points`` (the renderer's
kernels, one value per call of ``sample_value``) and with scipy, and prints
wall-clock seconds and the ratio scipy / ours (> 1: we are faster).  Each
timing is the best of ``repeat`` runs after one warm-up (so Numba compilation
and scipy's first-call costs are excluded).
"""
from __future__ import annotations

import argparse

from ..base.timing import best_of


def run(args=None) -> int:
    """Run the benchmark; ``args`` is an argv list (or None for defaults)."""
    p = argparse.ArgumentParser(prog="python -m tracer bench samplers")
    p.add_argument("--log2n", type=int, default=20, help="log2 of the number of points (default 20)")
    p.add_argument("--dims", type=int, default=32, help="dimensions (default 32)")
    p.add_argument("--repeat", type=int, default=3, help="timed repetitions, best kept (default 3)")
    if isinstance(args, argparse.Namespace):
        ns = argparse.Namespace(log2n=getattr(args, "log2n", 20), dims=getattr(args, "dims", 32),
                                repeat=getattr(args, "repeat", 3))
    else:
        ns = p.parse_args(args)
    from scipy.stats import qmc
    from . import points
    n, d = 1 << ns.log2n, ns.dims
    cases = [
        ("sobol:none", lambda: points("sobol", n, d, randomize="none"),
         "Sobol(scramble=False)", lambda: qmc.Sobol(d, scramble=False).random_base2(ns.log2n)),
        ("sobol:owen", lambda: points("sobol", n, d, randomize="owen", seed=1),
         "Sobol(scramble=True) (LMS+shift)", lambda: qmc.Sobol(d, scramble=True, seed=1).random_base2(ns.log2n)),
        ("halton:none", lambda: points("halton", n, d, randomize="none"),
         "Halton(scramble=False)", lambda: qmc.Halton(d, scramble=False).random(n)),
        ("halton:permute-digits", lambda: points("halton", n, d, randomize="permute-digits", seed=1),
         "Halton(scramble=True)", lambda: qmc.Halton(d, scramble=True, seed=1).random(n)),
    ]
    import numba
    threads = numba.get_num_threads()
    print(f"{n} points x {d} dims, best of {ns.repeat} (after a warm-up run); scipy is single-threaded,")
    print(f"ours is timed on 1 thread and on all {threads} (points() splits rows over threads)")
    print(f"{'ours':24s} {'1 thread':>9s} {f'{threads} thr.':>9s}   {'scipy.stats.qmc':34s} {'s':>8s}"
          f"   scipy/ours (1 thr., {threads} thr.)")
    for name, ours, sname, theirs in cases:
        numba.set_num_threads(1)
        t_one = best_of(ours, ns.repeat)
        numba.set_num_threads(threads)
        t_all = best_of(ours, ns.repeat)
        t_scipy = best_of(theirs, ns.repeat)
        print(f"{name:24s} {t_one:9.3f} {t_all:9.3f}   {sname:34s} {t_scipy:8.3f}   "
              f"{t_scipy / t_one:6.2f}x {t_scipy / t_all:6.2f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(run())
