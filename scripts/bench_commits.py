"""Throughput of two checkouts of the tracer on the Cornell box, interleaved in one run.

    python scripts/bench_commits.py OLD_DIR NEW_DIR [--size 128] [--spp 16] [--reps 5] [--sampler sobol:owen]

Each checkout runs in its own subprocess with its own Numba cache (warmed
first); renders alternate old/new so that machine load hits both alike.  Prints
the best render time of each (seconds of the render itself, start-up and
compilation excluded) and the ratio new/old; a ratio above 1.03 is a
regression beyond the 3 % the issue allows.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

CHILD = r"""
import json, sys, time
t0 = time.perf_counter()
import tracer
from tracer.scene.scenes import cornell_box
t_import = time.perf_counter() - t0
size, spp, sampler, rnd, threads = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3], sys.argv[4] or None, int(sys.argv[5])
scene = cornell_box(size, size)
t1 = time.perf_counter()
tracer.render(cornell_box(8, 8), sampler=sampler, randomize=rnd, spp=1, integrator="nee", threads=threads)
t_warm = time.perf_counter() - t1
res = tracer.render(scene, sampler=sampler, randomize=rnd, spp=spp, integrator="nee", max_depth=16, threads=threads)
print(json.dumps({"seconds": res.seconds, "samples_per_s": res.samples_per_second, "import_s": t_import,
                  "first_render_s": t_warm}))
"""


def run(src, cache, args):
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "SAMPLING_LAB_NUMBA_SOURCES")}
    env.update(PYTHONPATH=src, SAMPLING_LAB_CACHE_DIR=cache)
    sampler, _, rnd = args.sampler.partition(":")
    p = subprocess.run([sys.executable, "-c", CHILD, str(args.size), str(args.spp), sampler, rnd, str(args.threads)],
                       capture_output=True, text=True, env=env, cwd=src, timeout=3600)
    if p.returncode:
        raise SystemExit(f"{src}: {p.stderr.strip().splitlines()[-1]}")
    return json.loads(p.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--sampler", default="sobol:owen")
    args = ap.parse_args()
    caches = {k: os.path.join(tempfile.gettempdir(), f"bench-commits-{os.getuid()}-{k}") for k in ("old", "new")}
    for k, src in (("old", args.old), ("new", args.new)):
        run(src, caches[k], args)                        # compile / fill the cache
    best = {"old": [], "new": []}
    for _ in range(args.reps):
        for k, src in (("old", args.old), ("new", args.new)):
            best[k].append(run(src, caches[k], args))
    for k in ("old", "new"):
        r = min(best[k], key=lambda r: r["seconds"])
        print(f"{k}: best {r['seconds']:.3f} s ({r['samples_per_s'] / 1e6:.3f} M samples/s), cached start-up "
              f"{min(x['import_s'] + x['first_render_s'] for x in best[k]):.2f} s")
    ratio = min(r["seconds"] for r in best["new"]) / min(r["seconds"] for r in best["old"])
    print(f"time ratio new/old = {ratio:.3f} ({args.sampler}, {args.size}x{args.size}, {args.spp} spp, nee, "
          f"{args.threads} threads, best of {args.reps})")


if __name__ == "__main__":
    main()
