"""One Blender version of scripts/blender_matrix.py, run by that version's clean bpy venv.

Usage (BLENDER_USER_RESOURCES must point at an empty temporary folder)::

    <venv>/bin/python scripts/matrix_check.py CHECK.json

``CHECK.json`` holds ``zip`` (the zip for this Blender), ``wrong_zip`` (the zip
for the other Python, which Blender must refuse by its version range),
``scenes`` (sample .blend files), ``out`` (a folder) and ``spp``.  Steps: try
the wrong zip (must be refused), install and enable the right one, note the
wheels Blender unpacked, then per scene open it, render with F12
(``write_still``; the engine also writes its EXR) at a reduced resolution and
export the scene file.  Prints ``RESULT {json}`` and leaves with ``os._exit``
(bpy 4.2.x crashes at interpreter shutdown, see addon/run.py).  The caller
reads the EXRs and scene files back.
"""
from __future__ import annotations

import json
import os
import sys
import time
import traceback

import bpy  # noqa: E402  (BLENDER_USER_RESOURCES is read when bpy is imported)

MODULE = "bl_ext.user_default.sampling_lab"


def _install(path):
    """Blender's "Install from Disk"; returns ("FINISHED"|"CANCELLED"|"ERROR", message)."""
    try:
        res = bpy.ops.extensions.package_install_files(filepath=path, repo="user_default", enable_on_install=True)
        return sorted(res)[0], ""
    except RuntimeError as exc:         # an operator report of type ERROR
        return "ERROR", str(exc).strip().splitlines()[-1] if str(exc).strip() else "RuntimeError"


def _package_dir():
    return os.path.join(os.environ["BLENDER_USER_RESOURCES"], "extensions", "user_default", "sampling_lab")


def _installed_wheels():
    """{package: binary-module suffix} of numba/llvmlite/OpenEXR in extensions/.local."""
    site = os.path.join(os.environ["BLENDER_USER_RESOURCES"], "extensions", ".local")
    found = {}
    for folder, _dirs, files in os.walk(site):
        for f in files:
            for pkg in ("numba", "OpenEXR"):
                if f.endswith(".so") and ".cpython-" in f and (os.sep + pkg) in folder + os.sep + f:
                    found.setdefault(pkg, f.split(".cpython-")[1].split("-")[0])
    return found


def _render_scene(path, out, spp, width):
    bpy.ops.wm.open_mainfile(filepath=path, load_ui=False)
    scene = bpy.context.scene
    name = os.path.splitext(os.path.basename(path))[0]
    r = scene.render
    info = {"engine": r.engine, "resolution": [r.resolution_x, r.resolution_y]}
    r.resolution_percentage = max(1, min(100, 100 * width // r.resolution_x))
    s = scene.sampling_lab
    s.spp = spp
    s.exr_path = os.path.join(out, f"{name}_engine.exr")
    r.image_settings.file_format = "OPEN_EXR"
    r.filepath = os.path.join(out, f"{name}_f12.exr")
    t0 = time.perf_counter()
    bpy.ops.render.render(write_still=True)
    info["f12_seconds"] = time.perf_counter() - t0
    info["exported"] = sorted(bpy.ops.sampling_lab.export_scene(filepath=os.path.join(out, f"{name}.json")))
    return name, info


def main(check_path):
    with open(check_path) as f:
        check = json.load(f)
    import addon_utils
    info = {"blender": bpy.app.version_string, "python": "%d.%d" % sys.version_info[:2]}
    info["wrong_zip"] = _install(check["wrong_zip"]) if check.get("wrong_zip") else None
    # A refused package still reports FINISHED (the refusal is an ERROR line on stdout): look on disk.
    info["installed_after_wrong_zip"] = os.path.isdir(_package_dir()) or MODULE in bpy.context.preferences.addons
    info["install"] = _install(check["zip"])
    info["enabled"] = MODULE in bpy.context.preferences.addons
    warnings = addon_utils._extensions_warnings_get() if hasattr(addon_utils, "_extensions_warnings_get") else {}
    info["addon_warnings"] = {k: list(v) for k, v in warnings.items()}
    info["wheels"] = _installed_wheels()
    info["scenes"] = {}
    if info["enabled"]:
        for path in check["scenes"]:
            try:
                name, scene_info = _render_scene(path, check["out"], check["spp"], check["width"])
            except Exception as exc:        # recorded, the caller fails the version
                traceback.print_exc()
                name, scene_info = os.path.basename(path), {"error": f"{type(exc).__name__}: {exc}"}
            info["scenes"][name] = scene_info
        from importlib import import_module
        timings = import_module(MODULE + ".addon.output").LAST_TIMINGS
        info["compile_seconds"] = max((t["compile"] for t in timings.values()), default=None)
        info["timings"] = timings
    print("RESULT " + json.dumps(info), flush=True)


if __name__ == "__main__":
    try:
        main(sys.argv[1])
        code = 0
    except Exception:
        traceback.print_exc()
        code = 1
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)      # before bpy 4.2.x's SIGSEGV at interpreter shutdown (see addon/run.py)
