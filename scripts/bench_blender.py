"""Benchmark (not a test): the add-on's export speed and its overhead per F12.

Usage::

    .venv/bin/python scripts/bench_blender.py            # bpy module
    .venv/bin/python scripts/bench_blender.py --triangles 200000

Prints, for a subdivided grid of about 1M triangles (smooth shaded) and for
the Cornell box:

* export time (depsgraph -> tracer Scene) and the scene validation the tracer
  does before rendering, against Blender's own C++ OBJ exporter on the same
  mesh, run in the same process (the peer);
* per-F12 overhead = F12 wall time minus the tracer's rendering, kernel
  compilation and BVH build (export + hand-off to the worker thread + copying
  the result into the Render Result + EXR), against Cycles' F12 wall time at
  1 sample on the same scene.

Targets (issue 4): overhead under 1 s for the Cornell box, under 5 s for 1M triangles.
"""
from __future__ import annotations

import argparse
import importlib.util
import math
import pathlib
import sys
import tempfile
import time

import bpy

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))


def _load_addon():
    spec = importlib.util.spec_from_file_location("sampling_lab_run", ROOT / "addon" / "run.py")
    run = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(run)
    return run.ensure_addon()


def best_of(fn, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def f12(scene, engine, tmp):
    scene.render.engine = engine
    scene.render.filepath = str(pathlib.Path(tmp) / f"{engine}.exr")
    t0 = time.perf_counter()
    bpy.ops.render.render(write_still=False)
    return time.perf_counter() - t0


def bench_scene(label, scene, tmp, repeat):
    from sampling_lab.addon import output
    from sampling_lab.addon.export import export_depsgraph
    from sampling_lab.tracer.scene.scene_io import validate_scene
    dg = bpy.context.evaluated_depsgraph_get()
    export_s = best_of(lambda: export_depsgraph(dg, scene=scene), repeat)
    exported = export_depsgraph(dg, scene=scene)
    validate_s = best_of(lambda: validate_scene(export_depsgraph(dg, scene=scene).scene), 1) - export_s
    s = scene.sampling_lab
    s.sampler, s.randomize, s.spp, s.integrator, s.max_depth = "random", "none", 1, "nee", 4
    s.exr_path = str(pathlib.Path(tmp) / f"{label}.exr")
    scene.render.resolution_percentage = 100
    f12(scene, "SAMPLING_LAB", tmp)               # warm-up: kernels compiled / loaded
    overheads, walls = [], []
    for _ in range(repeat):
        walls.append(f12(scene, "SAMPLING_LAB", tmp))
        t = output.LAST_TIMINGS[scene.name]
        # export + hand-off + thread start/join + result copy + EXR; the tracer's
        # prepare (validation, BVH) and rendering excluded (compile: warm-up above)
        overheads.append(t["before_handoff"] + t["after_render"] + max(0.0, t["job"] - t["render"] - t["prepare"]))
    t = output.LAST_TIMINGS[scene.name]
    scene.cycles.samples = 1
    scene.cycles.use_denoising = False
    scene.cycles.device = "CPU"
    f12(scene, "CYCLES", tmp)
    cycles = min(f12(scene, "CYCLES", tmp) for _ in range(repeat))
    tris = exported.triangles
    print(f"[{label}] {tris} triangles, {scene.render.resolution_x}x{scene.render.resolution_y} px")
    print(f"  export              {export_s:8.3f} s   ({tris / export_s / 1e6:.2f} M triangles/s)")
    print(f"  tracer validation   {max(validate_s, 0.0):8.3f} s   (inside render(), counted in 'prepare')")
    print(f"  F12 wall (1 spp)    {min(walls):8.3f} s   (tracer prepare: validation + BVH {t['prepare']:.3f} s, "
          f"render {t['render']:.3f} s)")
    print(f"  add-on overhead     {min(overheads):8.3f} s   (export {t['export']:.3f} s, hand-off "
          f"{t['before_handoff'] - t['export']:.3f} s, result + EXR {t['after_render']:.3f} s); "
          f"with the tracer's prepare {min(overheads) + t['prepare']:.3f} s")
    print(f"  Cycles F12 (1 spp)  {cycles:8.3f} s   -> overhead / Cycles F12 = {min(overheads) / cycles:.2f}")
    return export_s, min(overheads)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--triangles", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    _load_addon()
    import make_sample_scenes as samples
    with tempfile.TemporaryDirectory() as tmp:
        samples.reset()
        scene = samples.build_cornell(resolution=256)
        bench_scene("cornell box", scene, tmp, args.repeat)

        samples.reset()
        n = int(math.sqrt(args.triangles / 2)) + 1
        bpy.ops.mesh.primitive_grid_add(x_subdivisions=n, y_subdivisions=n, size=4.0)
        grid = bpy.context.active_object
        bpy.ops.object.shade_smooth()
        import scene_builders as sb
        grid.data.materials.append(sb.new_material("Grey"))
        sb.add_camera(location=(0, -6, 3), rotation=(math.radians(60), 0, 0))
        sb.add_light("Sun", "SUN", 3.0, (0, 0, 5), angle=0.05)
        sb.set_resolution(64, 48)
        scene = bpy.context.scene
        scene.render.engine = "SAMPLING_LAB"
        export_s, overhead = bench_scene(f"grid {len(grid.data.polygons) * 2 // 1000}k", scene, tmp, args.repeat)
        path = pathlib.Path(tmp) / "grid.obj"
        obj = best_of(lambda: bpy.ops.wm.obj_export(filepath=str(path), export_selected_objects=False,
                                                    export_materials=False, export_uv=False), 1)
        print(f"  Blender OBJ export  {obj:8.3f} s   -> Sampling Lab export / OBJ export = {export_s / obj:.2f}")


if __name__ == "__main__":
    main()
