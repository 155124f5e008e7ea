"""Benchmark (not a test): RMSE, seconds and RMSE^2 x seconds of the Russian
roulette threshold (``render(rr_threshold=)``) and start depth, against a
reference image -- how the default threshold was chosen (issue 12).

    python scripts/roulette_bench.py out/time-to-error/scene/scene.json REFERENCE.exr \\
        --resolution 128 --thresholds 1,0.7,0.5,0.35,0.25,0.1 --start-depths 1

The scene is a tracer scene file (``bench time-to-error`` writes the add-on's
export of the .blend to ``OUTPUT/scene/scene.json``), the reference an EXR of the
same size (its Cycles reference is cached in ``~/.cache/sampling-lab/references``).
Lower RMSE^2 x seconds is better: the time to a given error is proportional to it.
"""
import argparse
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import tracer  # noqa: E402
from tracer.experiments.studies.study import small_scene  # noqa: E402
from tracer.base.imageio import read_exr  # noqa: E402


def _numbers(text, kind):
    return [kind(v) for v in text.split(",") if v.strip()]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scene")
    ap.add_argument("reference")
    ap.add_argument("--resolution", type=int, default=128)
    ap.add_argument("--spp", type=int, default=256)
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--bounces", type=int, default=16, help="Cycles bounces (our max depth = bounces + 1)")
    ap.add_argument("--sampler", default="sobol")
    ap.add_argument("--thresholds", default="1,0.7,0.5,0.35,0.25,0.1")
    ap.add_argument("--start-depths", default="1")
    a = ap.parse_args(argv)
    ref = np.asarray(read_exr(a.reference)[0], np.float64)[..., :3]
    scene = tracer.load_scene(a.scene)
    scene = small_scene(scene, a.resolution, ref.shape[0] * a.resolution // ref.shape[1])
    if ref.shape[:2] != (scene.camera.height, scene.camera.width):
        raise SystemExit(f"{a.reference}: {ref.shape[1]}x{ref.shape[0]}, the render is "
                         f"{scene.camera.width}x{scene.camera.height}; give --resolution {ref.shape[1]}")
    kw = dict(sampler=a.sampler, integrator="nee", max_depth=a.bounces + 1)
    tracer.render(small_scene(scene, 8), spp=1, **kw)             # compile / load the kernels
    print(f"{'start':>5s} {'threshold':>9s} {'RMSE':>9s} {'seconds':>8s} {'RMSE^2 s':>10s}")
    for start in _numbers(a.start_depths, int):
        for tau in _numbers(a.thresholds, float):
            mse, secs = [], []
            for seed in range(a.seeds):
                r = tracer.render(scene, spp=a.spp, seed=seed, rr_start_depth=start, rr_threshold=tau, **kw)
                mse.append(np.mean((np.asarray(r.image, np.float64)[..., :3] - ref) ** 2))
                secs.append(r.seconds)
            rmse, t = float(np.sqrt(np.mean(mse))), float(np.mean(secs))
            print(f"{start:5d} {tau:9.3g} {rmse:9.5f} {t:8.2f} {rmse * rmse * t:10.3e}", flush=True)


if __name__ == "__main__":
    main()
