"""Build and validate the Sampling Lab extension zips with Blender's own extension tool.

Usage::

    python scripts/download_wheels.py                  # once: fetch the bundled wheels into wheels/
    python scripts/build_extension.py                  # every platform x Python, validated, into dist/
    python scripts/build_extension.py --platform linux-x64 --python 3.11   # one zip (CI)

One zip per platform and Python, each with only that Python's wheels and the
Blender versions that embed it (``scripts/wheel_matrix.py`` ``BLENDER_RANGES``)::

    dist/sampling_lab-<version>-<platform>-cp311.zip   Blender 4.2.0 <= version < 5.1.0 (Python 3.11)
    dist/sampling_lab-<version>-<platform>-cp313.zip   Blender >= 5.1.0                 (Python 3.13)

A zip holding both cp311 and cp313 wheels would break Blender 4.2.0, which
chooses wheels by platform only and installs the cp313 numba for its Python
3.11.  Each zip is staged (``__init__.py``, ``blender_manifest.toml``,
``addon/``, ``tracer/``, the wheels) in a temporary folder whose manifest gets
that zip's ``platforms``, ``wheels``, ``blender_version_min`` and
``blender_version_max``; then ``blender_ext.py build`` and ``blender_ext.py
validate`` run on it.  ``blender_ext.py`` is the copy inside the installed
``bpy`` package (no Blender binary needed); ``--blender-ext PATH`` or
``$BLENDER_EXT`` picks another one.
"""
from __future__ import annotations

import argparse
import importlib.util
import os
import pathlib
import re
import shutil
import subprocess
import sys
import tempfile
import tomllib

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from wheel_matrix import BLENDER_RANGES, PLATFORM_TAGS, PYTHONS, python_tag, wheel_platform, wheel_python  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGE_DIRS = ("addon", "tracer")
PACKAGE_FILES = ("__init__.py", "blender_manifest.toml", "LICENSE", "README.md")
IGNORE = shutil.ignore_patterns("__pycache__", "*.pyc", "*.nbi", "*.nbc", "*.exr", "*.png")


class BuildError(Exception):
    pass


def find_blender_ext() -> pathlib.Path:
    """``blender_ext.py`` of the installed bpy package (or $BLENDER_EXT)."""
    env = os.environ.get("BLENDER_EXT")
    if env:
        return pathlib.Path(env)
    spec = importlib.util.find_spec("bpy")
    if spec is None or not spec.submodule_search_locations:
        raise BuildError("the bpy module is not installed: pip install bpy==5.0.1, or pass --blender-ext")
    for base in spec.submodule_search_locations:
        hits = sorted(pathlib.Path(base).glob("*/scripts/addons_core/bl_pkg/cli/blender_ext.py"))
        if hits:
            return hits[-1]
    raise BuildError("blender_ext.py not found inside the bpy package; pass --blender-ext")


def select_wheels(manifest: dict, platforms: list[str], pythons: list[str]) -> list[str]:
    """The manifest's wheels for ``platforms`` x ``pythons``; every one must exist in wheels/."""
    chosen, missing = [], []
    for entry in manifest.get("wheels", []):
        name = pathlib.PurePosixPath(entry).name
        plat = wheel_platform(name)
        if plat != "any" and plat not in platforms:
            continue
        if wheel_python(name) not in pythons:
            continue
        if not (ROOT / entry).is_file():
            missing.append(entry)
        chosen.append(entry)
    if missing:
        raise BuildError(f"{len(missing)} wheel(s) listed in blender_manifest.toml are missing, e.g. "
                         f"{missing[0]}: run python scripts/download_wheels.py"
                         + "".join(f" --platform {p}" for p in platforms)
                         + "".join(f" --python {p}" for p in pythons))
    for plat in platforms:
        for py in pythons:
            have = {pathlib.PurePosixPath(w).name.split("-")[0].lower() for w in chosen
                    if wheel_platform(pathlib.PurePosixPath(w).name) in (plat, "any")
                    and wheel_python(pathlib.PurePosixPath(w).name) == py}
            if not {"numba", "llvmlite", "openexr"} <= have:
                raise BuildError(f"blender_manifest.toml lists no complete wheel set for {plat} / Python {py} "
                                 f"(have {sorted(have)})")
    return chosen


def _toml_list(values) -> str:
    return "[\n" + "".join(f'  "{v}",\n' for v in values) + "]"


def zip_name(version: str, platform: str, python: str) -> str:
    """``sampling_lab-0.1.0-linux_x64-cp311.zip``: distinct per platform and Python."""
    return f"sampling_lab-{version}-{platform.replace('-', '_')}-{python_tag(python)}.zip"


def staged_manifest(text: str, platform: str, python: str, wheels: list[str]) -> str:
    """The manifest text of one zip: its platform, wheels and Blender version range."""
    lo, hi = BLENDER_RANGES[python]
    text = re.sub(r"(?ms)^wheels = \[.*?^\]", lambda m: "wheels = " + _toml_list(wheels), text)
    text = re.sub(r"(?m)^platforms = \[.*?\]", f'platforms = ["{platform}"]', text)
    text = re.sub(r"(?m)^blender_version_max = .*\n", "", text)
    bounds = f'blender_version_min = "{lo}"\n' + (f'blender_version_max = "{hi}"\n' if hi else "")
    text, n = re.subn(r"(?m)^blender_version_min = .*\n", lambda m: bounds, text)
    if n != 1:
        raise BuildError("blender_manifest.toml: expected one blender_version_min line")
    return text


def stage(dest: pathlib.Path, platform: str, python: str) -> pathlib.Path:
    text = (ROOT / "blender_manifest.toml").read_text()
    manifest = tomllib.loads(text)
    wheels = select_wheels(manifest, [platform], [python])
    for d in PACKAGE_DIRS:
        shutil.copytree(ROOT / d, dest / d, ignore=IGNORE)
    for f in PACKAGE_FILES:
        if (ROOT / f).is_file():
            shutil.copy2(ROOT / f, dest / f)
    (dest / "wheels").mkdir()
    for w in wheels:
        src = ROOT / w
        try:
            os.link(src, dest / w)
        except OSError:
            shutil.copy2(src, dest / w)
    (dest / "blender_manifest.toml").write_text(staged_manifest(text, platform, python, wheels))
    return dest


def run_tool(tool: pathlib.Path, *args) -> str:
    proc = subprocess.run([sys.executable, str(tool), *args], capture_output=True, text=True)
    out = proc.stdout + proc.stderr
    if proc.returncode != 0:
        raise BuildError(f"blender_ext.py {args[0]} failed (exit {proc.returncode}):\n{out}")
    return out


def build(platforms, pythons, output_dir: pathlib.Path, tool: pathlib.Path, verbose=False) -> list[pathlib.Path]:
    """Build and validate one zip per platform x Python; return their paths."""
    output_dir.mkdir(parents=True, exist_ok=True)
    version = tomllib.loads((ROOT / "blender_manifest.toml").read_text())["version"]
    zips = []
    for platform in platforms:
        for python in pythons:
            out = output_dir / zip_name(version, platform, python)
            with tempfile.TemporaryDirectory(prefix="sampling_lab_stage_") as tmp:
                src = stage(pathlib.Path(tmp) / "sampling_lab", platform, python)
                built = pathlib.Path(tmp) / out.name
                log = run_tool(tool, "build", "--source-dir", str(src), "--output-filepath", str(built))
                if verbose:
                    print(log)
                run_tool(tool, "validate", str(built))
                part = output_dir / (out.name + ".part")      # never a half-written zip under its name
                shutil.copyfile(built, part)
                os.replace(part, out)
            lo, hi = BLENDER_RANGES[python]
            span = f"{lo} <= Blender < {hi}" if hi else f"Blender >= {lo}"
            print(f"[build] {out} ({out.stat().st_size / 1e6:.1f} MB, {span}) validated", flush=True)
            zips.append(out)
    return zips


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--platform", action="append", choices=sorted(PLATFORM_TAGS),
                    help="platform to build (repeatable; default: all platforms of the manifest)")
    ap.add_argument("--python", action="append", choices=PYTHONS,
                    help="bundle wheels for this Python only (repeatable; default: 3.11 and 3.13)")
    ap.add_argument("--output-dir", type=pathlib.Path, default=ROOT / "dist")
    ap.add_argument("--blender-ext", type=pathlib.Path, help="path of Blender's blender_ext.py")
    ap.add_argument("--verbose", action="store_true")
    args = ap.parse_args(argv)
    try:
        manifest = tomllib.loads((ROOT / "blender_manifest.toml").read_text())
        platforms = args.platform or list(manifest["platforms"])
        tool = args.blender_ext or find_blender_ext()
        build(platforms, args.python or list(PYTHONS), args.output_dir, tool, args.verbose)
    except BuildError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
