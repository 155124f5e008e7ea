"""The extension on real Blender versions: clean bpy venv, zip install, enable, F12, run.py, export.

Usage::

    python scripts/blender_matrix.py                     # the oldest supported 4.2 and the newest 5.x
    python scripts/blender_matrix.py 4.2.0 4.5.17 5.0.1 5.3.1 --jobs 2
    python scripts/blender_matrix.py --zip-dir dist      # use zips built earlier instead of building

Per bpy version, in parallel (``--jobs``, default 2):

1. a clean venv with only that ``bpy`` (scripts/bpy_venvs.py; cached in
   ``~/.cache/sampling-lab/bpy-venvs``, created on first use from PyPI);
2. the zip for its Python (``sampling_lab-<v>-<platform>-cp311.zip`` for
   Blender 4.2.0 up to 5.1.0, ``-cp313.zip`` from 5.1.0), built once with
   scripts/build_extension.py unless ``--zip-dir`` has it;
3. scripts/matrix_check.py in that venv with a temporary
   ``BLENDER_USER_RESOURCES``: the other Python's zip must be refused by its
   version range, the right one installs and enables without policy
   warnings and unpacks wheels of its own Python; every sample scene opens,
   renders with F12 (and the engine's EXR) and exports;
4. the installed copy of ``addon/run.py`` renders the Cornell box twice
   (overrides after ``--``, and Blender-style ``-E -o -F -f 1``); both must
   exit with status 0 (bpy 4.2.x would crash with SIGSEGV at shutdown without
   run.py's work-around).

Then it reads the EXRs and scene files back: finite, non-black images, F12's
file equal to the engine's EXR, and exported scenes with the triangles of the
committed scene files.  Prints one line per version (PASS/FAIL, timings) and
exits with status 1 if any version failed, 2 if one could not be set up.
"""
from __future__ import annotations

import argparse
import concurrent.futures
import json
import os
import pathlib
import platform as _platform
import subprocess
import sys
import tempfile
import time
import tomllib

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
import bpy_venvs  # noqa: E402
from wheel_matrix import BLENDER_RANGES, PACKAGES, python_tag  # noqa: E402

DEFAULT_VERSIONS = ("4.2.0", "5.3.1")      # oldest 4.2 and newest 5.x on PyPI (checked with pip index versions bpy)
SCENES = ("cornell", "outdoor", "glossy", "extremes")
SPP = 2
WIDTH = 48                                  # F12 renders at about this width (resolution percentage)
CHILD_TIMEOUT = 900


def host_platform() -> str:
    machine = _platform.machine().lower()
    if sys.platform.startswith("linux") and machine in ("x86_64", "amd64"):
        return "linux-x64"
    if sys.platform == "win32":
        return "windows-x64"
    if sys.platform == "darwin" and machine == "arm64":
        return "macos-arm64"
    raise SystemExit(f"error: no extension build for {sys.platform}/{machine}")


def addon_version() -> str:
    return tomllib.loads((ROOT / "blender_manifest.toml").read_text())["version"]


def zip_path(zip_dir: pathlib.Path, python: str, plat: str) -> pathlib.Path:
    return zip_dir / f"sampling_lab-{addon_version()}-{plat.replace('-', '_')}-{python_tag(python)}.zip"


def ensure_wheels(plat: str, pythons) -> None:
    have = {p.name.lower() for p in (ROOT / "wheels").glob("*.whl")} if (ROOT / "wheels").is_dir() else set()
    for py in pythons:
        tag = python_tag(py)
        if not all(any(h.startswith(f"{n.lower()}-{v}-{tag}-") for h in have) for n, v in PACKAGES.items()):
            subprocess.run([sys.executable, str(HERE / "download_wheels.py"), "--platform", plat, "--python", py],
                           check=True, stdout=subprocess.DEVNULL)


def build_zips(zip_dir: pathlib.Path, plat: str, pythons, blender_ext=None) -> None:
    ensure_wheels(plat, pythons)
    cmd = [sys.executable, str(HERE / "build_extension.py"), "--platform", plat, "--output-dir", str(zip_dir)]
    for py in pythons:
        cmd += ["--python", py]
    if blender_ext:
        cmd += ["--blender-ext", str(blender_ext)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"error: building the zips failed: {(proc.stdout + proc.stderr).strip()}")


def blender_ext_of(venv_exe: pathlib.Path) -> pathlib.Path | None:
    """blender_ext.py inside a venv's bpy (to build without bpy in this interpreter)."""
    site = venv_exe.parent.parent / "lib"
    hits = sorted(site.glob("python3.*/site-packages/bpy/*/scripts/addons_core/bl_pkg/cli/blender_ext.py"))
    return hits[-1] if hits else None


def clean_env(user: pathlib.Path) -> dict:
    """The environment of a new user: no Numba cache, Python path or cache folder of ours."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("NUMBA_CACHE_DIR", "SAMPLING_LAB_NUMBA_SOURCES", "PYTHONPATH", "SAMPLING_LAB_CACHE_DIR",
                        "PYTHONHOME", "VIRTUAL_ENV")}
    env["BLENDER_USER_RESOURCES"] = str(user)
    return env


def read_exr(path):
    """(H, W, 3) float32 and the header of an EXR (OpenEXR bindings, as tracer.read_exr)."""
    import numpy as np
    import OpenEXR
    with OpenEXR.File(str(path)) as f:
        header = dict(f.header())
        ch = f.channels()
        if "RGB" in ch:
            img = np.asarray(ch["RGB"].pixels, dtype=np.float32)
        elif "RGBA" in ch:
            img = np.asarray(ch["RGBA"].pixels, dtype=np.float32)[..., :3]
        else:
            img = np.stack([np.asarray(ch[k].pixels, dtype=np.float32) for k in "RGB"], axis=-1)
    return img, header


def scene_triangles(json_path: pathlib.Path) -> int:
    import numpy as np
    doc = json.loads(json_path.read_text())
    arrays = np.load(json_path.with_suffix(".npz"))
    return sum(int(arrays[m["triangles"]].shape[0]) for m in doc["meshes"])


def check_outputs(info: dict, out: pathlib.Path) -> list[str]:
    """Problems found in what one version wrote (empty: all good)."""
    import numpy as np
    problems = []
    for name in SCENES:
        s = info.get("scenes", {}).get(name)
        if s is None or "error" in s:
            problems.append(f"{name}: {s.get('error') if s else 'not rendered'}")
            continue
        if s["engine"] != "SAMPLING_LAB":
            problems.append(f"{name}: the file's engine is {s['engine']}")
        try:
            ours, header = read_exr(out / f"{name}_engine.exr")
            f12, _ = read_exr(out / f"{name}_f12.exr")
        except Exception as exc:
            problems.append(f"{name}: EXR missing or unreadable: {exc}")
            continue
        if not (np.isfinite(ours).all() and ours.mean() > 0):
            problems.append(f"{name}: engine image not finite or black (mean {ours.mean()})")
        if int(header.get("spp", -1)) != SPP:
            problems.append(f"{name}: engine EXR has spp {header.get('spp')}, asked {SPP}")
        if f12.shape != ours.shape or not np.allclose(f12, ours, rtol=2e-3, atol=1e-3):   # F12 file is half float
            problems.append(f"{name}: F12's EXR differs from the engine's image")
        if s["exported"] != ["FINISHED"]:
            problems.append(f"{name}: export {s['exported']}")
        else:
            got, want = scene_triangles(out / f"{name}.json"), scene_triangles(ROOT / "sample_scenes" / f"{name}.json")
            if got != want:
                problems.append(f"{name}: exported {got} triangles, the committed scene file has {want}")
    return problems


def refusal_message(python: str) -> str:
    """What Blender's extension code says when it refuses the zip for ``python`` by version range."""
    lo, hi = BLENDER_RANGES[python]
    return (f"minimum supported version ({lo})" if python == "3.13" else
            f"must be less than the maximum version ({hi})")


def run_version(version: str, zips: dict, plat: str, work: pathlib.Path) -> dict:
    """Everything for one bpy version; returns a result dict with ``problems``."""
    t0 = time.perf_counter()
    res = {"version": version, "python": bpy_venvs.python_for(version), "problems": []}
    try:
        exe = bpy_venvs.ensure_venv(version, log=lambda m: print(m, flush=True))
    except bpy_venvs.VenvError as exc:
        res["setup_error"] = str(exc)
        return res
    res["venv_seconds"] = time.perf_counter() - t0
    py = res["python"]
    other = next(p for p in zips if p != py) if len(zips) > 1 else None
    user, out = work / f"user-{version}", work / f"out-{version}"
    out.mkdir(parents=True)
    check = {"zip": str(zips[py]), "wrong_zip": str(zips[other]) if other else None, "out": str(out),
             "scenes": [str(ROOT / "sample_scenes" / f"{n}.blend") for n in SCENES], "spp": SPP, "width": WIDTH}
    (work / f"check-{version}.json").write_text(json.dumps(check))
    env = clean_env(user)
    t1 = time.perf_counter()
    proc = subprocess.run([str(exe), str(HERE / "matrix_check.py"), str(work / f"check-{version}.json")],
                          capture_output=True, text=True, env=env, cwd=work, timeout=CHILD_TIMEOUT)
    res["check_seconds"] = time.perf_counter() - t1
    log = proc.stdout + proc.stderr
    res["log"] = log[-4000:]
    lines = [ln for ln in log.splitlines() if ln.startswith("RESULT ")]
    if proc.returncode != 0 or not lines:
        res["problems"].append(f"matrix_check.py exited with status {proc.returncode}")
        return res
    info = json.loads(lines[-1][7:])
    res.update({k: info.get(k) for k in ("blender", "install", "wheels", "compile_seconds", "timings")})
    p = res["problems"]
    if info["blender"].split(" ")[0] != version:
        p.append(f"venv runs Blender {info['blender']}, not {version}")
    if other and (info["installed_after_wrong_zip"] or refusal_message(other) not in log):
        p.append(f"the {python_tag(other)} zip was not refused by its Blender version range")
    if info["install"][0] != "FINISHED" or not info["enabled"]:
        p.append(f"install/enable failed: {info['install']}")
    if info["addon_warnings"]:
        p.append(f"add-on warnings: {info['addon_warnings']}")
    if "Policy violation" in log:
        p.append("policy violation reported")
    want = f"{py.replace('.', '')}"
    if any(not suffix.startswith(want) for suffix in info["wheels"].values()) or len(info["wheels"]) < 2:
        p.append(f"unpacked wheels {info['wheels']} are not all for Python {py}")
    p += check_outputs(info, out)
    # addon/run.py of the installed extension, in new processes (kernels now cached in the user folder)
    run_py = user / "extensions" / "user_default" / "sampling_lab" / "addon" / "run.py"
    cornell = ROOT / "sample_scenes" / "cornell.blend"
    runs = {"overrides": [str(cornell), "--", "--sampler", "halton", "--randomize", "owen", "--spp", str(SPP),
                          "-o", str(out / "run.exr")],
            "blender-style": [str(cornell), "-E", "SAMPLING_LAB", "-o", str(out / "frame_"), "-F", "OPEN_EXR",
                              "-f", "1"]}
    res["run_py"] = {}
    for what, args in runs.items():
        t2 = time.perf_counter()
        proc = subprocess.run([str(exe), str(run_py), *args], capture_output=True, text=True, env=env, cwd=work,
                              timeout=CHILD_TIMEOUT)
        res["run_py"][what] = {"status": proc.returncode, "seconds": time.perf_counter() - t2}
        if proc.returncode != 0:
            p.append(f"addon/run.py ({what}) exited with status {proc.returncode}: "
                     f"{(proc.stdout + proc.stderr).strip()[-600:]}")
    try:
        img, header = read_exr(out / "run.exr")
        if (header.get("sampler"), header.get("randomize"), int(header.get("spp", -1))) != ("halton", "owen", SPP) \
                or not img.size or not (img == img).all():
            p.append(f"run.py overrides not applied: {header.get('sampler')}:{header.get('randomize')} "
                     f"at {header.get('spp')} spp")       # the sampler:randomize form of tracer/base/labels.py
        frame, _ = read_exr(out / "frame_0001.exr")
        if frame.shape[:2] != (256, 256):
            p.append(f"run.py -f 1 wrote a {frame.shape} image")
    except Exception as exc:
        p.append(f"run.py outputs missing or unreadable: {exc}")
    res["seconds"] = time.perf_counter() - t0
    return res


def run_matrix(versions, zip_dir=None, jobs=2, work=None) -> list[dict]:
    plat = host_platform()
    pythons = sorted({bpy_venvs.python_for(v) for v in versions} | {"3.11", "3.13"})
    own = tempfile.TemporaryDirectory(prefix="sampling_lab_matrix_") if work is None else None
    work = pathlib.Path(own.name if own else work)
    try:
        if zip_dir is None:
            zip_dir = work / "dist"
            ext = None
            try:
                import bpy  # noqa: F401  (only to find its blender_ext.py)
            except ImportError:
                ext = blender_ext_of(bpy_venvs.ensure_venv(versions[-1]))
            build_zips(zip_dir, plat, pythons, ext)
        zips = {py: zip_path(pathlib.Path(zip_dir), py, plat) for py in pythons}
        missing = [str(z) for z in zips.values() if not z.is_file()]
        if missing:
            raise SystemExit(f"error: {missing[0]} not found (build it with scripts/build_extension.py)")
        with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
            return list(pool.map(lambda v: run_version(v, zips, plat, work), versions))
    finally:
        if own:
            own.cleanup()


def summary_line(r: dict) -> str:
    if "setup_error" in r:
        return f"bpy {r['version']} (Python {r['python']}): SETUP FAILED: {r['setup_error']}"
    state = "PASS" if not r["problems"] else "FAIL"
    runs = ", ".join(f"{k} {v['seconds']:.1f} s" for k, v in r.get("run_py", {}).items())
    comp = r.get("compile_seconds")
    line = (f"bpy {r['version']} (Python {r['python']}): {state} in {r.get('seconds', 0):.0f} s "
            f"(venv {r.get('venv_seconds', 0):.0f} s, install+F12+export {r.get('check_seconds', 0):.0f} s"
            + (f" incl. first compile {comp:.1f} s" if comp else "") + f"; run.py: {runs})")
    for prob in r["problems"]:
        line += f"\n    - {prob}"
    return line


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("versions", nargs="*", default=list(DEFAULT_VERSIONS), help="bpy versions (PyPI)")
    ap.add_argument("--zip-dir", type=pathlib.Path, help="folder with the built zips (default: build them)")
    ap.add_argument("--jobs", type=int, default=2, help="versions checked at the same time")
    ap.add_argument("--verbose", action="store_true", help="print the log of failed versions")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    results = run_matrix(args.versions, args.zip_dir, args.jobs)
    for r in results:
        print(summary_line(r))
        if args.verbose and r["problems"]:
            print(r.get("log", ""))
    print(f"matrix: {time.perf_counter() - t0:.0f} s")
    if any("setup_error" in r for r in results):
        return 2
    return 1 if any(r["problems"] for r in results) else 0


if __name__ == "__main__":
    sys.exit(main())
