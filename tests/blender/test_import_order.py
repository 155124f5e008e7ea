"""Each add-on module of a former import circle imports alone, first, in a new interpreter
(tests/test_import_graph.py checks the graph itself, without bpy)."""
from __future__ import annotations

import pathlib
import subprocess
import sys

import pytest

# Where conftest.py links the checkout as the package ``sampling_lab``.
_LINK_DIR = pathlib.Path(__file__).resolve().parents[2] / ".pytest_cache" / "sampling_lab_pkg"


@pytest.mark.parametrize("module", ["addon.experiments.properties", "addon.experiments.viewer",
                                    "addon.engine", "addon.viewport"])
def test_imports_alone_in_a_fresh_interpreter(module):
    code = (f"import sys; sys.path.insert(0, {str(_LINK_DIR)!r}); import bpy; "
            f"import sampling_lab.{module}; "
            "assert 'numba' not in sys.modules, 'imported numba'; "
            "sys.stdout.flush(); import os; os._exit(0)")          # bpy 4.2's shutdown crash: see addon/run.py
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
