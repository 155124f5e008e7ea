"""Benchmark of the analysis tools (not a test): ``python -m tracer.experiments.analysis_bench``.

Prints, against issue 14's targets:

* the spectrum of 4096 points on a 257^2 frequency grid -- target < 1 s;
* a study's cost of the error estimates and error spectra (per render, tables,
  plots) relative to its render time -- target < 10 %;
* ``dimensions`` on the Cornell box 64^2 at 64 spp, 8 seeds, 2 threads -- target < 2 minutes
  (``--skip-dimensions`` leaves it out).
"""
from __future__ import annotations

import argparse
import json
import os
import tempfile
import time

import numpy as np

from ..base.timing import best_of


def bench_spectrum(repeat=3):
    from .analysis.spectrum import periodogram
    pts = np.random.default_rng(0).random((4096, 2))
    periodogram(pts, 128)
    return best_of(lambda: periodogram(pts, 128), repeat)


def bench_study_estimates(threads=2):
    from .. import cornell_box
    from .common.specs import parse_sampler_specs
    from .studies.study import run_study, small_scene
    scene = small_scene(cornell_box(), 64)
    with tempfile.TemporaryDirectory() as d:
        s = run_study(scene, parse_sampler_specs("random,sobol:owen"), [16, 32, 64], 4, d, reference_spp=256,
                      threads=threads)
        e = json.load(open(os.path.join(d, "estimates.json")))
    render = s["run"]["timings"]["render"]
    return {"render seconds": render, "estimates seconds": e["seconds"],
            "per render": e["seconds_per_render"], "tables": e["seconds_tables"], "plots": e["seconds_plots"],
            "fraction": e["seconds"] / render}


def bench_dimensions(threads=2):
    from .. import cornell_box
    from .analysis.dimensions import run_dimensions
    from .common.sources import resolve
    from .studies.study import small_scene
    scene = small_scene(cornell_box(), 64)
    t0 = time.perf_counter()
    res = run_dimensions(scene, resolve("sobol", "owen"), 64, 8, threads=threads)
    return time.perf_counter() - t0, len(res["rows"])


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m tracer.experiments.analysis_bench")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--skip-dimensions", action="store_true")
    args = ap.parse_args(argv)
    t = bench_spectrum()
    print(f"spectrum, 4096 points, 257^2 grid: {t:.3f} s (target < 1 s)")
    e = bench_study_estimates(args.threads)
    print(f"study estimates: {e['estimates seconds']:.2f} s of {e['render seconds']:.1f} s render time "
          f"= {100 * e['fraction']:.1f} % (target < 10 %); per render {1000 * e['per render']:.1f} ms, "
          f"tables {e['tables']:.2f} s, plots {e['plots']:.2f} s")
    if not args.skip_dimensions:
        sec, groups = bench_dimensions(args.threads)
        print(f"dimensions, Cornell 64^2, 64 spp, 8 seeds, {groups} groups, {args.threads} threads: {sec:.1f} s "
              f"(target < 120 s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
