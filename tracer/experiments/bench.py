"""Benchmark of the experiments (not a test): ``python -m tracer.experiments.bench``.

Prints, against the issue's targets:

* drawing one projection of 2^16 points (numpy rasteriser and matplotlib) -- target < 0.5 s;
* a 16 x 16 pairs matrix of 4096 points with each pair's discrepancy -- target < 5 s;
* the study's own overhead (metrics, files, plots) relative to its render time -- target < 5 %;
* ``--cluster``: a 200-render study on ``local:2`` (two one-thread Dask workers) against the
  same study in-process with 2 threads -- target: the cluster run's wall time at most 10 % above.

Times are the best of ``--repeat`` runs after one warm-up, measured in this process.
"""
from __future__ import annotations

import argparse
import os
import tempfile

from ..base.timing import best_of


def bench_projection(repeat=3):
    from .viewer import projection, view
    from .common import sources
    spec = sources.resolve("sobol", "owen")
    n = 1 << 16
    out = {}
    out["points"] = best_of(lambda: projection.projection_points(spec, (0, 1), n), repeat)
    pts = projection.projection_points(spec, (0, 1), n)
    grid = projection.make_grid("sobol", (0, 1), n, "auto")
    out["raster draw"] = best_of(lambda: projection.draw_projection(pts, grid=grid), repeat)
    with tempfile.TemporaryDirectory() as d:
        data = view.ViewData(pts, "dimension 0", "dimension 1", "bench", grid)
        out["raster draw + PNG"] = best_of(lambda: view.write_view(data, os.path.join(d, "a.png"), backend="raster"),
                                         repeat)
        if view.matplotlib_available():
            out["matplotlib figure + PNG"] = best_of(
                lambda: view.write_view(data, os.path.join(d, "b.png"), backend="matplotlib"), repeat)
    return out


def bench_pairs(repeat=2):
    from .viewer import projection, view
    from .common import sources
    spec = sources.resolve("halton", "none")
    n, d = 4096, 16
    out = {}
    out["points"] = best_of(lambda: sources.points(spec, n, d), repeat)
    pts = sources.points(spec, n, d)
    out["120 pair discrepancies (L2-star)"] = best_of(lambda: projection.pair_heat(pts), repeat)
    heat, _ = projection.pair_heat(pts)
    out["raster matrix"] = best_of(lambda: projection.draw_pairs(pts, heat), repeat)
    with tempfile.TemporaryDirectory() as dd:
        data = view.pairs_view(spec, d - 1, n)
        out["total raster (points+heat+PNG)"] = best_of(
            lambda: view.write_view(view.pairs_view(spec, d - 1, n), os.path.join(dd, "a.png"), backend="raster"),
            repeat)
        if view.matplotlib_available():
            out["total matplotlib (points+heat+PNG)"] = best_of(
                lambda: view.write_view(view.pairs_view(spec, d - 1, n), os.path.join(dd, "b.png"),
                                        backend="matplotlib"), repeat)
        del data
    return out


def bench_study(width=256, spps=(1, 2, 4, 8, 16, 32, 64), seeds=2):
    from .. import cornell_box, render, write_exr
    from .common.specs import parse_sampler_specs
    from .studies.study import run_study, small_scene
    scene = small_scene(cornell_box(), width)
    specs = parse_sampler_specs("random,sobol:owen,halton:owen")
    with tempfile.TemporaryDirectory() as d:
        ref = render(scene, sampler="sobol", randomize="owen", spp=64, seed=99)
        ref_path = os.path.join(d, "ref.exr")
        write_exr(ref_path, ref.image, ref.params)
        summary = run_study(scene, specs, list(spps), seeds, os.path.join(d, "study"), reference=ref_path)
    return summary["run"]["timings"], summary["run"]["overhead_fraction"]


def bench_cluster(width=64, seeds=20, workers=2, repeat=1):
    """Wall seconds of the same 200-render study in-process (``workers`` threads) and on
    ``local:workers`` (one-thread workers), alternated ``repeat`` times:

    * "command line": ``python -m tracer study ... --threads 2`` against ``... --cluster local:2``,
      each a fresh process (Python start, imports, Numba cache load, LocalCluster start-up);
    * "warm": a further study in this warm process against one on an already warm LocalCluster.
    """
    import subprocess
    import sys
    import time
    from .. import cornell_box, render, save_scene, write_exr
    from .studies.cluster import open_client
    from .common.specs import parse_sampler_specs
    from .studies.study import run_study, small_scene
    scene = small_scene(cornell_box(), width)
    specs = parse_sampler_specs("random,sobol:owen")
    spps = [1, 2, 4, 8, 16]                     # 2 samplers x 5 spp x 20 seeds = 200 renders
    out = {"renders": len(specs) * len(spps) * seeds}
    with tempfile.TemporaryDirectory() as d:
        scene_path = str(save_scene(scene, os.path.join(d, "scene.json")))
        ref = render(scene, sampler="halton", randomize="owen", spp=256, seed=99)
        ref_path = os.path.join(d, "ref.exr")
        write_exr(ref_path, ref.image, ref.params)
        argv = [sys.executable, "-m", "tracer", "study", scene_path, "--samplers", "random,sobol:owen",
                "--spp", ",".join(map(str, spps)), "--seeds", str(seeds), "--reference", ref_path, "--no-plots",
                "-q"]

        def command(name, *extra):
            t0 = time.perf_counter()
            subprocess.run(argv + ["-o", os.path.join(d, name), *extra], check=True, capture_output=True)
            return time.perf_counter() - t0

        def study(name, **kw):
            t0 = time.perf_counter()
            run_study(scene, specs, spps, seeds, os.path.join(d, name), reference=ref_path, plots=False, **kw)
            return time.perf_counter() - t0

        command("warm", "--threads", str(workers))            # the Numba cache on disk is complete
        client, closers = open_client(f"local:{workers}")
        try:
            study("warm-cluster", client=client)
            study("warm-process", threads=workers)
            for k in range(repeat):
                out.setdefault("command line, in-process", []).append(
                    command(f"a{k}", "--threads", str(workers)))
                out.setdefault(f"command line, --cluster local:{workers}", []).append(
                    command(f"b{k}", "--cluster", f"local:{workers}"))
                out.setdefault("warm, in-process", []).append(study(f"c{k}", threads=workers))
                out.setdefault(f"warm, local:{workers} cluster", []).append(study(f"e{k}", client=client))
        finally:
            for close in closers:
                close()
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python -m tracer.experiments.bench", description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--study-width", type=int, default=256)
    ap.add_argument("--skip-study", action="store_true")
    ap.add_argument("--cluster", action="store_true", help="only the local:2 vs in-process study benchmark")
    ap.add_argument("--cluster-width", type=int, default=64)
    args = ap.parse_args(argv)
    if args.cluster:
        res = bench_cluster(args.cluster_width, repeat=args.repeat)
        print(f"{res.pop('renders')} renders, Cornell box {args.cluster_width} px "
              "(target: cluster <= 1.10 x in-process)")
        from statistics import median
        for k, v in res.items():
            base = res[k.split(",")[0] + ", in-process"]
            print(f"  {k:40s} median {median(v):7.2f} s ({100 * (median(v) / median(base) - 1):+5.1f} %)  "
                  f"best {min(v):7.2f} s ({100 * (min(v) / min(base) - 1):+5.1f} %)  runs: "
                  + ", ".join(f"{x:.2f}" for x in v))
        return 0
    import numba
    print(f"threads: {numba.get_num_threads()}")
    print("one projection, 2^16 points (target: drawing < 0.5 s)")
    for k, v in bench_projection(args.repeat).items():
        print(f"  {k:40s} {v:8.3f} s")
    print("pairs matrix 16 x 16, 4096 points (target < 5 s)")
    for k, v in bench_pairs(max(1, args.repeat - 1)).items():
        print(f"  {k:40s} {v:8.3f} s")
    if not args.skip_study:
        t, frac = bench_study(args.study_width)
        print(f"study overhead, Cornell box {args.study_width} px, 3 samplers x 7 spp (1..64) x 2 seeds (target < 5 %)")
        for k in ("render", "overhead", "plots", "warmup", "total"):
            print(f"  {k:40s} {t[k]:8.3f} s")
        print(f"  {'overhead / render time':40s} {100 * frac:8.2f} %")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
