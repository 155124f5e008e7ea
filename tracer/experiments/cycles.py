"""Blender-side helpers for the study, run in a subprocess (the tracer never imports bpy).

``--reference cycles`` renders the reference with Cycles on the same .blend,
and a ``.blend`` SCENE is exported to the tracer's scene format first; both go
through ``addon/experiments/cycles_reference.py`` run by this Python (which
must have the ``bpy`` module, e.g. ``pip install bpy==5.0.1``).
"""
from __future__ import annotations

import importlib.util
import os
import pathlib
import subprocess
import sys

SCRIPT = pathlib.Path(__file__).resolve().parents[2] / "addon" / "experiments" / "cycles_reference.py"


def _run(args, what):
    if importlib.util.find_spec("bpy") is None:
        raise ValueError(f"{what} needs the bpy module in this Python (pip install bpy==5.0.1)")
    if not SCRIPT.exists():
        raise ValueError(f"{what} needs {SCRIPT} (the Sampling Lab add-on next to the tracer)")
    proc = subprocess.run([sys.executable, str(SCRIPT)] + [str(a) for a in args], capture_output=True, text=True)
    if proc.returncode != 0:
        lines = (proc.stderr or proc.stdout).strip().splitlines()
        raise ValueError(f"{what} failed: {lines[-1] if lines else 'exit status %d' % proc.returncode}")
    return proc


def export_blend_scene(blend, folder):
    """Export ``blend`` (its active scene) to ``folder/scene.json``; returns that path."""
    if not os.path.exists(blend):
        raise ValueError(f"{blend}: no such file")
    os.makedirs(folder, exist_ok=True)
    out = os.path.join(folder, "scene.json")
    _run([blend, "--export", out], f"exporting {blend}")
    return out


def render_cycles_reference(blend, exr, *, spp, max_depth=None, width=None):
    """Render ``blend`` with Cycles (CPU, box filter 1 px, no clamping/denoising, Standard view) to ``exr``."""
    args = [blend, "--spp", spp, "--exr", exr]
    if max_depth is not None:
        args += ["--max-depth", max_depth]
    if width:
        args += ["--width", width]
    _run(args, f"--reference cycles on {blend}")
    return exr
