"""The extension on the oldest supported Blender 4.2 and the newest 5.x (scripts/blender_matrix.py).

Each version gets a clean venv with only its bpy (cached in
``~/.cache/sampling-lab/bpy-venvs``; the first run creates them from PyPI, about
a minute), the zip for its Python, a temporary BLENDER_USER_RESOURCES, and must
refuse the other Python's zip by its version range, install and enable ours,
open, render (F12 and addon/run.py) and export every sample scene, and exit
with status 0.  ``SAMPLING_LAB_NO_BLENDER_MATRIX=1`` opts out (offline machines).
"""
from __future__ import annotations

import os
import pathlib
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts"))
import blender_matrix  # noqa: E402


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the matrix builds the linux-x64 zips")
@pytest.mark.skipif(os.environ.get("SAMPLING_LAB_NO_BLENDER_MATRIX") == "1",
                    reason="SAMPLING_LAB_NO_BLENDER_MATRIX=1 (no PyPI access for the bpy venvs)")
def test_oldest_and_newest_blender(tmp_path):
    versions = blender_matrix.DEFAULT_VERSIONS
    assert [blender_matrix.bpy_venvs.python_for(v) for v in versions] == ["3.11", "3.13"]
    results = blender_matrix.run_matrix(versions, jobs=2, work=tmp_path)
    report = "\n".join(blender_matrix.summary_line(r) for r in results)
    print(report)
    for r in results:
        assert "setup_error" not in r, report
        assert r["problems"] == [], report + "\n" + r.get("log", "")
        assert r["install"] == ["FINISHED", ""]
        assert all(v["status"] == 0 for v in r["run_py"].values()), report
