"""`python -m tracer bench`: the Cornell box at 256x256 (by default 16 bounces,
next-event estimation, sobol), with Blender Cycles on the same scene in the same
run for the ratio.  Prints numbers; never fails on speed."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from ..labels import sampler_label

REPO = Path(__file__).resolve().parents[2]


def _startup_seconds(cache_dir):
    """Wall time of a fresh process that imports the tracer and renders 1 spp of an 8x8 Cornell box."""
    code = ("import time; t=time.perf_counter(); import tracer; "
            "s=tracer.cornell_box(8, 8); r=tracer.render(s, spp=1, sampler='random'); "
            "print(time.perf_counter()-t)")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir))
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, env=env, capture_output=True, text=True,
                         check=True)
    return float(out.stdout.strip().splitlines()[-1])


def run(args):
    from ..cli import check_render_memory, fit_resolution, parse_resolution
    from .. import render          # the package's function (importing ..render first would rebind it)
    from ..scenes import cornell_box
    w, h = fit_resolution(parse_resolution(args.resolution), 1, 1)     # a bare width: square, as the box
    check_render_memory(w, h, "--resolution")
    spp, depth = args.spp, args.max_depth
    print(f"Cornell box {w}x{h}, {spp} spp, max depth {depth}, integrator {args.integrator}, "
          f"sampler {sampler_label(args.sampler, args.randomize or 'default')}")
    with tempfile.TemporaryDirectory() as cache:
        cold = _startup_seconds(cache)
        warm = _startup_seconds(cache)
    print(f"start-up (import + compile + 1 spp of 8x8): cold cache {cold:.2f} s, cached {warm:.2f} s")
    scene = cornell_box(w, h)
    render(scene, spp=1, sampler=args.sampler, randomize=args.randomize, integrator=args.integrator,
           max_depth=depth)                                                  # warm up
    r = render(scene, spp=spp, sampler=args.sampler, randomize=args.randomize, integrator=args.integrator,
               max_depth=depth)
    ours = r.samples_per_second
    print(f"sampling-lab: {ours / 1e6:.3f} M path samples/s, {r.rays_per_second / 1e6:.2f} M rays/s "
          f"({r.seconds:.2f} s, {r.params['threads']} threads), mean {r.image.mean(axis=(0, 1)).round(4).tolist()}")
    if args.no_cycles:
        return 0
    script = REPO / "benchmarks" / "cycles_cornell.py"
    with tempfile.TemporaryDirectory() as tmp:
        scene_path = Path(tmp) / "cornell.json"
        from ..scene_io import save_scene
        save_scene(scene, scene_path)
        proc = subprocess.run([sys.executable, str(script), str(scene_path), str(spp), str(depth)],
                              capture_output=True, text=True, cwd=REPO)
    line = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if proc.returncode != 0 or not line:
        print(f"Cycles comparison unavailable ({(proc.stderr or proc.stdout).strip().splitlines()[-1:]})")
        return 0
    cyc = json.loads(line[-1])
    print(f"Cycles CPU:   {cyc['samples_per_second'] / 1e6:.3f} M path samples/s ({cyc['seconds']:.2f} s, "
          f"{cyc['threads']} threads), mean {cyc['mean']}")
    print(f"ratio sampling-lab / Cycles: {ours / cyc['samples_per_second']:.2f}x")
    return 0
