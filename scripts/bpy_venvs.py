"""Clean, cached virtual environments holding one ``bpy`` version each (for scripts/blender_matrix.py).

Usage::

    python scripts/bpy_venvs.py 4.2.0 5.3.1        # create (or reuse) and print the interpreters

A venv lives in ``$SAMPLING_LAB_BPY_VENVS`` (default
``~/.cache/sampling-lab/bpy-venvs``), outside the repository, as
``bpy-<version>-py<python>``.  It holds only ``bpy`` and what ``bpy`` itself
requires, with numpy pinned to the series Blender embeds (numpy < 2 for Blender
4.2-5.0; ``pip install bpy==4.2.0`` alone pulls numpy 2, which Blender 4.2 never
shipped).  A venv is complete once the file ``.complete`` exists; an interrupted
creation is removed and redone.
"""
from __future__ import annotations

import os
import pathlib
import shutil
import subprocess
import sys
import time


class VenvError(Exception):
    pass


def venv_root() -> pathlib.Path:
    env = os.environ.get("SAMPLING_LAB_BPY_VENVS")
    if env:
        return pathlib.Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return pathlib.Path(xdg) / "sampling-lab" / "bpy-venvs"


def version_tuple(version: str) -> tuple:
    return tuple(int(p) for p in version.split("."))


def python_for(bpy_version: str) -> str:
    """The Python a bpy version is built for: 3.11 up to Blender 5.0, 3.13 from 5.1."""
    return "3.13" if version_tuple(bpy_version) >= (5, 1, 0) else "3.11"


def numpy_pin(bpy_version: str) -> str | None:
    """numpy series the Blender release embeds (None: bpy's own requirement is right)."""
    return "numpy<2" if version_tuple(bpy_version) < (5, 1, 0) else None


def find_python(python: str) -> str:
    """An interpreter for ``python`` ("3.13"): $SAMPLING_LAB_PYTHON3_13, the running
    one, ``python3.13`` on PATH, or a pyenv install."""
    candidates = [os.environ.get(f"SAMPLING_LAB_PYTHON{python.replace('.', '_')}")]
    if f"{sys.version_info.major}.{sys.version_info.minor}" == python:
        candidates.append(getattr(sys, "_base_executable", None) or sys.executable)
    candidates.append(shutil.which(f"python{python}"))
    pyenv = pathlib.Path(os.environ.get("PYENV_ROOT", pathlib.Path.home() / ".pyenv")) / "versions"
    if pyenv.is_dir():
        candidates += [str(p / "bin" / f"python{python}") for p in sorted(pyenv.glob(f"{python}.*"), reverse=True)]
    for exe in candidates:
        if not exe or not os.path.exists(exe):
            continue
        try:                        # a pyenv shim exists but may not be activated
            out = subprocess.run([exe, "-c", "import sys; print('%d.%d' % sys.version_info[:2])"],
                                 capture_output=True, text=True, timeout=60)
        except (OSError, subprocess.TimeoutExpired):
            continue
        if out.returncode == 0 and out.stdout.strip() == python:
            return exe
    raise VenvError(f"no Python {python} interpreter found (tried $SAMPLING_LAB_PYTHON{python.replace('.', '_')}, "
                    f"python{python} on PATH, pyenv); bpy for this Blender needs Python {python}")


def venv_python(venv: pathlib.Path) -> pathlib.Path:
    return venv / ("Scripts/python.exe" if os.name == "nt" else "bin/python")


def ensure_venv(bpy_version: str, log=print) -> pathlib.Path:
    """The interpreter of a complete venv with ``bpy==bpy_version`` (created if needed)."""
    python = python_for(bpy_version)
    venv = venv_root() / f"bpy-{bpy_version}-py{python}"
    exe = venv_python(venv)
    if (venv / ".complete").is_file() and exe.exists():
        return exe
    if venv.exists():
        shutil.rmtree(venv)
    base = find_python(python)
    t0 = time.perf_counter()
    log(f"[venv] creating {venv} (bpy {bpy_version}, Python {python}: {base})")
    venv.parent.mkdir(parents=True, exist_ok=True)
    _run([base, "-m", "venv", str(venv)], f"python{python} -m venv")
    reqs = [f"bpy=={bpy_version}"] + ([numpy_pin(bpy_version)] if numpy_pin(bpy_version) else [])
    _run([str(exe), "-m", "pip", "install", "-q", "--disable-pip-version-check", *reqs],
         f"pip install {' '.join(reqs)}")
    _run([str(exe), "-c", "import bpy; print(bpy.app.version_string)"], f"import bpy ({bpy_version})")
    (venv / ".complete").write_text(f"bpy=={bpy_version}\n")
    log(f"[venv] {venv} ready in {time.perf_counter() - t0:.0f} s")
    return exe


def _run(cmd, what):
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        tail = (proc.stdout + proc.stderr).strip().splitlines()[-5:]
        raise VenvError(f"{what} failed (exit {proc.returncode}): " + " | ".join(tail))


def main(argv=None) -> int:
    versions = list(sys.argv[1:] if argv is None else argv)
    if not versions:
        print(__doc__)
        return 2
    status = 0
    for v in versions:
        try:
            print(f"{v}: {ensure_venv(v)}", flush=True)
        except VenvError as exc:
            print(f"error: bpy {v}: {exc}", file=sys.stderr)
            status = 2
    return status


if __name__ == "__main__":
    sys.exit(main())
