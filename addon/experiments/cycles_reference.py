"""Cycles renders and scene export of a .blend, for ``python -m tracer study`` and ``bench``.

Run with a Python that has the bpy module (the tracer calls it in a subprocess)::

    python addon/experiments/cycles_reference.py SCENE.blend --spp 1024 --exr ref.exr [--max-depth D] [--width W]
    python addon/experiments/cycles_reference.py SCENE.blend --export scene.json
    python addon/experiments/cycles_reference.py SCENE.blend --serve [--width W --height H] [--bounces B]
        [--threads T] [--pattern tabulated-sobol]

``--serve`` keeps Blender and the scene loaded, renders one warm-up image and then answers one render per line on stdin, JSON
``{"spp": N, "seed": S, "exr": PATH}`` (optionally ``"pattern"``), with one line on stdout,
``@@sampling-lab {"seconds": ..., ...}`` (seconds: the wall time of the render
call alone, Cycles' per-render session set-up and scene sync included: with
``use_persistent_data`` a second render in bpy 5.0.1 returns the first image
unchanged); an empty line or end of input stops it.  The benchmarks time Cycles
this way without Blender's start-up and the first render's one-time costs.

Cycles settings follow the comparison protocol of the exporter tests
(tests/blender/cycles_compare.py): CPU, box pixel filter of 1 px, no adaptive
sampling, no clamping, no denoising, no light threshold, Standard view
transform, bounce limit = max depth - 1 (Blender counts bounces, the tracer
scattering events).  Next-event estimation with MIS is Cycles' own path
integrator.  Exit status 2 with one line on stderr on error.
"""
from __future__ import annotations

import argparse
import importlib.util
import json
import os
import pathlib
import sys
import tempfile
import time

PROTOCOL_PREFIX = "@@sampling-lab "
PATTERNS = {"automatic": "AUTOMATIC", "tabulated-sobol": "TABULATED_SOBOL", "blue-noise": "BLUE_NOISE"}


def _addon_run_module():
    path = pathlib.Path(__file__).resolve().parents[1] / "run.py"
    spec = importlib.util.spec_from_file_location("sampling_lab_run", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _read_exr_rgb(path):
    import numpy as np
    import OpenEXR
    chans = OpenEXR.File(path).channels()
    if "RGBA" in chans or "RGB" in chans:
        px = chans.get("RGBA", chans.get("RGB")).pixels
        return np.asarray(px, np.float32)[..., :3]
    names = {k.split(".")[-1]: k for k in chans}
    return np.stack([np.asarray(chans[names[c]].pixels, np.float32) for c in "RGB"], axis=-1)


def configure_cycles(scene, *, spp, bounces, seed=0, threads=None, pattern=None):
    """Cycles as the comparison renderer (see the module doc); ``threads`` None: all cores."""
    scene.render.engine = "CYCLES"
    c = scene.cycles
    c.device = "CPU"
    c.samples = spp
    c.seed = seed
    c.use_animated_seed = False
    c.use_adaptive_sampling = False
    c.use_denoising = False
    c.pixel_filter_type = "BOX"
    c.filter_width = 1.0
    c.sample_clamp_direct = 0.0
    c.sample_clamp_indirect = 0.0
    c.light_sampling_threshold = 0.0
    c.blur_glossy = 0.0
    c.caustics_reflective = True
    c.caustics_refractive = True
    for name in ("max_bounces", "diffuse_bounces", "glossy_bounces", "transmission_bounces",
                 "transparent_max_bounces"):
        setattr(c, name, bounces)
    c.volume_bounces = 0
    if pattern is not None:
        c.sampling_pattern = PATTERNS[pattern]
    scene.render.film_transparent = False
    scene.render.use_compositing = False
    scene.render.use_sequencer = False
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    scene.render.threads_mode = "FIXED" if threads else "AUTO"
    if threads:
        scene.render.threads = int(threads)
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"


def render_rgb(scene):
    """Render ``scene`` (bpy) and return (linear RGB (H, W, 3) float32, seconds of the render call)."""
    import bpy
    t0 = time.perf_counter()
    bpy.ops.render.render(write_still=False)
    seconds = time.perf_counter() - t0
    folder = tempfile.mkdtemp(prefix="sl_cycles_")
    tmp = os.path.join(folder, "cycles.exr")
    try:
        bpy.data.images["Render Result"].save_render(tmp, scene=scene)
        return _read_exr_rgb(tmp), seconds
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
        os.rmdir(folder)


def _set_resolution(scene, width, height):
    if width:
        aspect = scene.render.resolution_y / scene.render.resolution_x
        scene.render.resolution_x = width
        scene.render.resolution_y = height or max(1, round(width * aspect))
        scene.render.resolution_percentage = 100


def _bounces(args):
    if args.bounces is not None:
        return max(args.bounces, 0)
    return 1024 if args.max_depth is None else max(args.max_depth - 1, 0)


def _reply(obj):
    sys.stdout.write(PROTOCOL_PREFIX + json.dumps(obj) + "\n")
    sys.stdout.flush()


def serve(scene, imageio, args):
    """The ``--serve`` loop (module doc)."""
    import bpy
    scene.render.use_persistent_data = False
    configure_cycles(scene, spp=1, bounces=_bounces(args), threads=args.threads, pattern=args.pattern)
    render_rgb(scene)                                   # warm-up: kernels, scene sync, BVH
    c = scene.cycles
    _reply({"ready": True, "blender": bpy.app.version_string, "threads": scene.render.threads,
            "pattern": c.sampling_pattern, "bounces": c.max_bounces, "light_tree": bool(c.use_light_tree),
            "width": scene.render.resolution_x, "height": scene.render.resolution_y})
    for line in sys.stdin:
        line = line.strip()
        if not line:
            break
        job = json.loads(line)
        if job.get("pattern"):
            c.sampling_pattern = PATTERNS[job["pattern"]]
        c.samples = int(job["spp"])
        c.seed = int(job["seed"])
        rgb, seconds = render_rgb(scene)
        imageio.write_exr(job["exr"], rgb, {"renderer": "cycles", "spp": int(job["spp"]), "seed": int(job["seed"]),
                                            "seconds": seconds, "pattern": c.sampling_pattern,
                                            "bounces": c.max_bounces, "threads": scene.render.threads})
        _reply({"seconds": seconds, "spp": int(job["spp"]), "seed": int(job["seed"]),
                "threads": scene.render.threads})
    return 0


def main(argv=None):
    ap = argparse.ArgumentParser(prog="cycles_reference.py")
    ap.add_argument("blend")
    ap.add_argument("--spp", type=int)
    ap.add_argument("--exr")
    ap.add_argument("--export")
    ap.add_argument("--serve", action="store_true")
    ap.add_argument("--max-depth", type=int, default=None)
    ap.add_argument("--bounces", type=int, default=None, help="Cycles bounces (instead of --max-depth - 1)")
    ap.add_argument("--width", type=int, default=None)
    ap.add_argument("--height", type=int, default=None)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--pattern", default=None, choices=sorted(PATTERNS))
    args = ap.parse_args(argv)
    import bpy
    try:
        bpy.ops.wm.open_mainfile(filepath=os.path.abspath(args.blend))
    except RuntimeError as exc:
        print(f"error: cannot open {args.blend}: {str(exc).strip().splitlines()[-1]}", file=sys.stderr)
        return 2
    scene = bpy.context.scene
    _set_resolution(scene, args.width, args.height)
    pkg = _addon_run_module().ensure_addon()
    imageio = importlib.import_module(pkg.__name__ + ".tracer.base.imageio")
    if args.export:
        try:
            bpy.ops.sampling_lab.export_scene(filepath=os.path.abspath(args.export))
        except RuntimeError as exc:
            print(f"error: export failed: {str(exc).strip().splitlines()[-1]}", file=sys.stderr)
            return 2
    if args.serve:
        return serve(scene, imageio, args)
    if args.exr:
        if not args.spp or args.spp < 1:
            print("error: --spp must be >= 1", file=sys.stderr)
            return 2
        configure_cycles(scene, spp=args.spp, bounces=_bounces(args), seed=args.seed, threads=args.threads,
                         pattern=args.pattern)
        rgb, seconds = render_rgb(scene)
        imageio.write_exr(os.path.abspath(args.exr), rgb, {"renderer": "cycles", "spp": args.spp, "seed": args.seed,
                                                            "seconds": seconds,
                                                            "blend": os.path.abspath(args.blend)})
        print(f"wrote {args.exr}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
