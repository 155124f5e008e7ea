"""RMSE at equal spp and render time of the light-sampling strategies (issue 12, item 2).

    python scripts/light_sampling_bench.py SCENE.json REF_A.npy REF_B.npy MODE[,MODE...] SPP[,SPP...] [SEED]

MODE: ``old`` (whatever the imported tracer does by default; for a tracer without
tracer.kernel.scene_arrays.LIGHT_SAMPLING), ``area`` (area sampling, power pmf), ``sa``
(solid angle, power pmf), ``sel`` (area, per-point choice), ``both``; a suffix
``:S`` on ``sa`` or ``both`` sets ``SOLID_ANGLE_SPREAD_MIN`` (solid angle only where
the squared distances to the light spread by S or more; ``sa:0``: wherever the
solid angle is in range, the rule before the spread gate).  The
reference is the mean of two independent renders A and B of the same scene;
its own noise, mean((A - B)^2) / 4 per value, is subtracted from the squared
error (``rmse_corr``).  Rows go to stdout as CSV: scene, mode, spp, seed, rmse,
rmse_corr, render seconds, wall seconds, CPU seconds (user + system of the
process during the render: the cost on a shared machine), compile seconds.
"""
import resource
import sys
import time

import numpy as np

from tracer.render import render
from tracer.scene.scene_io import load_scene

MODES = {"area": (False, False), "sa": (True, False), "sel": (False, True), "both": (True, True)}
DEFAULT_SPREAD = {}      # the imported tracer's SOLID_ANGLE_SPREAD_MIN, kept for modes without a suffix


def main():
    scene_file, ref_a, ref_b, modes, spps = sys.argv[1:6]
    seed = int(sys.argv[6]) if len(sys.argv) > 6 else 0
    a, b = np.load(ref_a), np.load(ref_b)
    ref = 0.5 * (a + b)
    ref_var = np.mean((a - b) ** 2) / 4.0
    scene = load_scene(scene_file)
    for spp in [int(s) for s in spps.split(",")]:
        for mode in modes.split(","):
            if mode != "old":
                from tracer.kernel import scene_arrays
                name, _, spread = mode.partition(":")
                scene_arrays.LIGHT_SAMPLING["solid_angle"], scene_arrays.LIGHT_SAMPLING["local_selection"] = \
                    MODES[name]
                default_spread = DEFAULT_SPREAD.setdefault("v", scene_arrays.SOLID_ANGLE_SPREAD_MIN)
                scene_arrays.SOLID_ANGLE_SPREAD_MIN = float(spread) if spread else default_spread
            t0 = time.perf_counter()
            c0 = resource.getrusage(resource.RUSAGE_SELF)
            r = render(scene, sampler="sobol", randomize="owen", spp=spp, seed=seed, integrator="nee",
                       max_depth=16, threads=2)
            wall = time.perf_counter() - t0
            c1 = resource.getrusage(resource.RUSAGE_SELF)
            cpu = c1.ru_utime - c0.ru_utime + c1.ru_stime - c0.ru_stime
            mse = float(np.mean((r.image.astype(np.float64) - ref) ** 2))
            print(f"{scene_file},{mode},{spp},{seed},{mse ** 0.5:.6f},{max(mse - ref_var, 0.0) ** 0.5:.6f},"
                  f"{r.seconds:.2f},{wall:.2f},{cpu:.2f},{r.compile_seconds:.1f}", flush=True)


if __name__ == "__main__":
    main()
