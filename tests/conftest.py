"""pytest configuration: make the repository and this folder importable
(scene builders for the tracer tests live in tracer_scenes.py)."""
import sys
from pathlib import Path

TESTS = Path(__file__).resolve().parent
for p in (TESTS, TESTS.parent):
    if str(p) not in sys.path:
        sys.path.insert(0, str(p))
