"""Cycles reference render and scene export of a .blend, for ``python -m tracer study``.

Run with a Python that has the bpy module (the tracer calls it in a subprocess)::

    python addon/experiments/cycles_reference.py SCENE.blend --spp 1024 --exr ref.exr [--max-depth D] [--width W]
    python addon/experiments/cycles_reference.py SCENE.blend --export scene.json

Cycles settings follow the comparison protocol of the exporter tests: CPU,
box pixel filter of 1 px, no adaptive sampling, no clamping, no denoising,
Standard view transform, bounce limit = max depth - 1 (Blender counts bounces,
the tracer scattering events).  Exit status 2 with one line on stderr on error.
"""
from __future__ import annotations

import argparse
import importlib.util
import os
import pathlib
import sys
import tempfile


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


def main(argv=None):
    ap = argparse.ArgumentParser(prog="cycles_reference.py")
    ap.add_argument("blend")
    ap.add_argument("--spp", type=int)
    ap.add_argument("--exr")
    ap.add_argument("--export")
    ap.add_argument("--max-depth", type=int, default=None)
    ap.add_argument("--width", type=int, default=None)
    args = ap.parse_args(argv)
    import bpy
    try:
        bpy.ops.wm.open_mainfile(filepath=os.path.abspath(args.blend))
    except RuntimeError as exc:
        print(f"error: cannot open {args.blend}: {str(exc).strip().splitlines()[-1]}", file=sys.stderr)
        return 2
    scene = bpy.context.scene
    if args.width:
        aspect = scene.render.resolution_y / scene.render.resolution_x
        scene.render.resolution_x = args.width
        scene.render.resolution_y = max(1, round(args.width * aspect))
        scene.render.resolution_percentage = 100
    pkg = _addon_run_module().ensure_addon()
    if args.export:
        try:
            bpy.ops.sampling_lab.export_scene(filepath=os.path.abspath(args.export))
        except RuntimeError as exc:
            print(f"error: export failed: {str(exc).strip().splitlines()[-1]}", file=sys.stderr)
            return 2
    if args.exr:
        if not args.spp or args.spp < 1:
            print("error: --spp must be >= 1", file=sys.stderr)
            return 2
        scene.render.engine = "CYCLES"
        c = scene.cycles
        c.device = "CPU"
        c.samples = args.spp
        c.use_adaptive_sampling = False
        c.use_denoising = False
        c.pixel_filter_type = "BOX"
        c.filter_width = 1.0
        c.sample_clamp_direct = 0.0
        c.sample_clamp_indirect = 0.0
        bounces = 1024 if args.max_depth is None else max(args.max_depth - 1, 0)
        for name in ("max_bounces", "diffuse_bounces", "glossy_bounces", "transmission_bounces",
                     "transparent_max_bounces"):
            setattr(c, name, bounces)
        scene.view_settings.view_transform = "Standard"
        scene.render.image_settings.file_format = "OPEN_EXR"
        scene.render.image_settings.color_depth = "32"
        bpy.ops.render.render(write_still=False)
        tmp = os.path.join(tempfile.mkdtemp(prefix="sl_cycles_"), "cycles.exr")
        bpy.data.images["Render Result"].save_render(tmp, scene=scene)
        rgb = _read_exr_rgb(tmp)
        imageio = importlib.import_module(pkg.__name__ + ".tracer.imageio")
        imageio.write_exr(os.path.abspath(args.exr), rgb, {"renderer": "cycles", "spp": args.spp,
                                                            "blend": os.path.abspath(args.blend)})
        print(f"wrote {args.exr}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
