"""pytest configuration: make the repository, this folder and its test folders importable.

The folders mirror the package's (tests/sampling for tracer/sampling, ...); helpers
live here (tracer_scenes.py: scene builders; cli_runner.py, figure_checks.py,
figure_data.py) and a few tests import another's helpers (test_bsdf_chi2.ggx_albedo),
so every test folder is on sys.path; test file names are unique across folders.
"""
import sys
from pathlib import Path

TESTS = Path(__file__).resolve().parent
FOLDERS = sorted(p for p in TESTS.rglob("*") if p.is_dir() and p.name != "__pycache__"
                 and "blender" not in p.relative_to(TESTS).parts)
for p in FOLDERS + [TESTS, TESTS.parent]:          # the repository ends first on sys.path
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))
