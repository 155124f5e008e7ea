"""`python -m tracer bench`: the Cornell box at 256x256 (by default max depth 16,
next-event estimation, sobol), with Blender Cycles in the same run for the ratio.

Both renderers render one .blend (``--blend``, default the bundled
``sample_scenes/cornell.blend``): Cycles the file itself through bpy (a warmed-up
server process, :class:`tracer.experiments.peers.cycles.PeerServer`, its first render
not timed), the tracer the add-on's export of it.  (Cycles used to render a
scene rebuilt from the tracer's data, which it renders about half as fast as
the Cornell box built in Blender.)  Prints numbers; never fails on speed."""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

from ..sampling.sampler_text import canonical_label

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


def _scene(args, tmp):
    """The scene both renderers render: the add-on's export of the .blend (bpy), else -- no bpy,
    default .blend -- the bundled export of it, ``sample_scenes/cornell.json``."""
    import importlib.util
    from .. import load_scene
    from ..experiments.peers.time_to_error import DEFAULT_BLEND
    blend = args.blend or DEFAULT_BLEND
    if not os.path.isfile(blend):
        raise ValueError(f"--blend {blend}: no such file")
    if importlib.util.find_spec("bpy") is None:
        if args.blend:
            raise ValueError(f"--blend {blend}: exporting it needs the bpy module (pip install bpy==5.0.1)")
        return load_scene(REPO / "sample_scenes" / "cornell.json"), None
    from ..experiments.peers.cycles import export_blend_scene
    return load_scene(export_blend_scene(blend, tmp)), blend


def _check_arguments(args):
    """Every argument checked before anything compiles (a fresh cache compiles for minutes)."""
    from ..experiments.common.sources import check_counts
    from ..experiments.common.specs import parse_sampler_spec
    from ..scene.render_settings import RenderSettings, check_int, checked
    check_int("--spp", args.spp, 1, 1 << 24)
    checked(RenderSettings(integrator=args.integrator, max_depth=args.max_depth, threads=args.threads),
            {"integrator": "--integrator", "max_depth": "--max-depth", "threads": "--threads"})
    spec = parse_sampler_spec(args.sampler, flag="--sampler", randomize=args.randomize)
    check_counts([spec], [args.spp], flag="--spp")


def run(args):
    from . import check_render_memory, fit_resolution, parse_resolution
    from .. import render          # the package's function (importing ..render first would rebind it)
    from ..experiments.studies.study import small_scene
    parsed = parse_resolution(args.resolution)
    spp, depth = args.spp, args.max_depth
    if depth < 1:
        raise ValueError(f"--max-depth must be >= 1 for the Cycles comparison (bounces = max depth - 1), got {depth}")
    _check_arguments(args)
    with tempfile.TemporaryDirectory() as tmp:
        scene, blend = _scene(args, tmp)
        w, h = fit_resolution(parsed, scene.camera.width, scene.camera.height)
        check_render_memory(w, h, "--resolution")
        scene = small_scene(scene, w, h)
        print(f"{Path(blend).name if blend else 'sample_scenes/cornell.json'} {w}x{h}, {spp} spp, max depth {depth} "
              f"(Cycles: {depth - 1} bounces), integrator {args.integrator}, "
              f"sampler {canonical_label(args.sampler, args.randomize)}")
        with tempfile.TemporaryDirectory() as cache:
            cold = _startup_seconds(cache)
            warm = _startup_seconds(cache)
        print(f"start-up (import + compile + 1 spp of 8x8): cold cache {cold:.2f} s, cached {warm:.2f} s")
        kw = dict(sampler=args.sampler, randomize=args.randomize, integrator=args.integrator, max_depth=depth,
                  threads=args.threads)
        render(scene, spp=1, **kw)                                                 # warm up
        r = render(scene, spp=spp, **kw)
        ours = r.samples_per_second
        print(f"sampling-lab: {ours / 1e6:.3f} M path samples/s, {r.rays_per_second / 1e6:.2f} M rays/s "
              f"({r.seconds:.2f} s, {r.params['threads']} threads), mean {r.image.mean(axis=(0, 1)).round(4).tolist()}")
        if args.no_cycles:
            return 0
        if blend is None:
            print("Cycles comparison unavailable (needs the bpy module: pip install bpy==5.0.1)")
            return 0
        from ..experiments.peers.cycles import cycles_server
        from ..base.imageio import read_exr
        threads = args.threads or os.cpu_count() or 1
        with cycles_server(blend, width=w, height=h, bounces=depth - 1, threads=threads,
                           pattern=args.cycles_pattern) as cyc:          # its warm-up render is not timed
            out = os.path.join(tmp, "cycles.exr")
            reply = cyc.render(spp, 0, out)
            img, _ = read_exr(out)
    cyc_rate = w * h * spp / reply["seconds"]
    print(f"Cycles CPU:   {cyc_rate / 1e6:.3f} M path samples/s ({reply['seconds']:.2f} s, {reply['threads']} threads, "
          f"{args.cycles_pattern}), mean {img.mean(axis=(0, 1)).round(4).tolist()}")
    print(f"ratio sampling-lab / Cycles: {ours / cyc_rate:.2f}x")
    return 0
