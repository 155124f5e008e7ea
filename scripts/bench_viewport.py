"""Benchmark (not a test): start-up costs users feel, and the Rendered viewport's first image.

Usage::

    .venv/bin/python scripts/bench_viewport.py                 # bpy module of this interpreter
    .venv/bin/python scripts/bench_viewport.py --sizes 640x480 1280x720 --repeat 3

Every number comes from a new process (``python -c``), so imports, Numba's
cache load and compilation are counted as a user meets them:

* **first compile**: F12 of ``sample_scenes/cornell.blend`` (256x256, 16 spp)
  with an empty kernel cache -- the wall time of ``bpy.ops.render.render``
  and the engine's own compile figure;
* **cached F12**: the same in a new process with the cache filled;
* **viewport, first image**: the Cornell box in Rendered viewport shading at
  each size, through the engine's own ``view_update``/``view_draw`` (a
  stand-in context with the camera's view and projection matrices, a stand-in
  display: headless bpy cannot draw), from ``view_update`` to the first pass
  (1 spp) being ready -- (a) with the kernels already loaded in the process
  (what the background compilation after enabling gives), (b) in a new
  process with only the disk cache; the first image is the reduced-resolution
  preview for views over 320x240, so the first full-resolution pass is given
  too (and with ``--spp16`` the time to 16 spp).
"""
from __future__ import annotations

import argparse
import json
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile

ROOT = pathlib.Path(__file__).resolve().parents[1]

_PRELUDE = r"""
import importlib.util, json, os, sys, time
t_start = time.perf_counter()
import bpy
ROOT = {root!r}
spec = importlib.util.spec_from_file_location("sampling_lab_run", ROOT + "/addon/run.py")
run = importlib.util.module_from_spec(spec); spec.loader.exec_module(run)
pkg = run.ensure_addon()
bpy.ops.wm.open_mainfile(filepath=ROOT + "/sample_scenes/cornell.blend", load_ui=False)
scene = bpy.context.scene
scene.sampling_lab.exr_path = {exr!r}
out = {{"bpy_and_open": time.perf_counter() - t_start}}
"""

_F12 = r"""
scene.sampling_lab.spp = 16
t0 = time.perf_counter()
bpy.ops.render.render()
out["f12"] = time.perf_counter() - t0
t = sys.modules[pkg.__name__ + ".addon.output"].LAST_TIMINGS[scene.name]
out.update(compile=t["compile"], render=t["render"])
print("RESULT " + json.dumps(out), flush=True)
run.leave(0)
"""

_VIEWPORT = r"""
from types import SimpleNamespace
viewport = sys.modules.get(pkg.__name__ + ".addon.viewport") or importlib.import_module(pkg.__name__ + ".addon.viewport")
runtime = importlib.import_module(pkg.__name__ + ".addon.runtime")
Engine = importlib.import_module(pkg.__name__ + ".addon.engine").SamplingLabRenderEngine
class Display:
    def draw(self, *a): pass
class Fake:
    view_update = Engine.view_update
    view_draw = Engine.view_draw
    def update_stats(self, a, b): self.text = b
if {preload}:
    t0 = time.perf_counter(); runtime.warm_up(); out["warm_up"] = time.perf_counter() - t0
scene.sampling_lab.spp = 16
dg = bpy.context.evaluated_depsgraph_get()
res = {{}}
for (w, h) in {sizes}:
    cam = scene.camera
    ctx = SimpleNamespace(scene=scene, region=SimpleNamespace(width=w, height=h),
                          region_data=SimpleNamespace(view_matrix=cam.matrix_world.inverted(),
                                                      window_matrix=cam.calc_matrix_camera(dg, x=w, y=h),
                                                      view_perspective="CAMERA"))
    e = Fake()
    t0 = time.perf_counter()
    e.view_update(ctx, dg)
    s = viewport.session_of(e); s.display = Display()
    e.view_draw(ctx, dg)
    while s.frame is None and not s.error:
        time.sleep(0.002)
    first = time.perf_counter() - t0
    while not s.error and s.frame.preview > 1:
        time.sleep(0.002)
    first_full = time.perf_counter() - t0
    while {spp16} and not s.error and (s.frame.done < s.frame.total or not s.wait_idle(0.0)):
        time.sleep(0.002)
    full = time.perf_counter() - t0 if {spp16} else None
    res[f"{{w}}x{{h}}"] = {{"first": first, "first_full": first_full, "spp16": full, "error": s.error}}
    viewport.free(e)
out["viewport"] = res
print("RESULT " + json.dumps(out), flush=True)
run.leave(0)
"""


def child(code: str, cache: str) -> dict:
    sys.path.insert(0, str(ROOT))
    from tracer.base import jit_cache
    env = dict(os.environ, NUMBA_CACHE_DIR=cache, SAMPLING_LAB_NUMBA_SOURCES=jit_cache.source_fingerprint())
    env.pop("PYTHONPATH", None)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=900)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT ")]
    if proc.returncode != 0 or not lines:
        raise SystemExit(f"benchmark child failed ({proc.returncode}):\n{proc.stdout[-2000:]}{proc.stderr[-2000:]}")
    return json.loads(lines[-1][7:])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", nargs="+", default=["640x480", "1280x720", "1920x1080"])
    ap.add_argument("--repeat", type=int, default=2, help="cached runs per figure (median reported)")
    ap.add_argument("--skip-cold", action="store_true", help="skip the first-compile measurement")
    ap.add_argument("--viewport-only", action="store_true", help="only the viewport figures")
    ap.add_argument("--spp16", action="store_true", help="also wait for 16 spp (slow at large sizes)")
    args = ap.parse_args(argv)
    sizes = [tuple(int(v) for v in s.split("x")) for s in args.sizes]
    import bpy
    print(f"bpy {bpy.app.version_string}, Python {sys.version.split()[0]}, {os.cpu_count()} cores")
    with tempfile.TemporaryDirectory(prefix="sampling_lab_bench_") as tmp:
        cache = os.path.join(tmp, "numba")
        os.makedirs(cache)
        prelude = _PRELUDE.format(root=str(ROOT), exr=os.path.join(tmp, "f12.exr"))
        if args.viewport_only:
            child(prelude + _F12, cache)                       # fills the cache
        else:
            cold = child(prelude + _F12, cache)
            if not args.skip_cold:
                print(f"first compile (new process, empty cache): F12 {cold['f12']:.1f} s "
                      f"(engine: compile {cold['compile']:.1f} s, render {cold['render']:.2f} s); "
                      f"bpy import + register + open {cold['bpy_and_open']:.1f} s")
            warm = [child(prelude + _F12, cache) for _ in range(args.repeat)]
            print(f"cached F12 in a new process: {statistics.median(w['f12'] for w in warm):.2f} s "
                  f"(cache load {statistics.median(w['compile'] for w in warm):.2f} s, "
                  f"render {statistics.median(w['render'] for w in warm):.2f} s; runs: "
                  + ", ".join(f"{w['f12']:.2f}" for w in warm) + ")")
        for preload, label in ((True, "kernels loaded (background compile done)"),
                               (False, "new process, disk cache only")):
            for size in sizes:                                 # one process per size: nothing loaded before
                k = f"{size[0]}x{size[1]}"
                runs = [child(prelude + _VIEWPORT.format(preload=preload, sizes=[size], spp16=args.spp16), cache)
                        for _ in range(args.repeat)]
                med = {m: statistics.median(r["viewport"][k][m] for r in runs) for m in ("first", "first_full")}
                err = runs[0]["viewport"][k]["error"]
                line = (f"viewport {k}, {label}: first image {med['first']:.2f} s, first full-resolution pass "
                        f"{med['first_full']:.2f} s")
                if args.spp16:
                    line += f", 16 spp {statistics.median(r['viewport'][k]['spp16'] for r in runs):.2f} s"
                print(line + (f" ERROR {err}" if err else ""), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
