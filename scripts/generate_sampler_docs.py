"""Rewrite the sampler tables of tracer/sampling/SAMPLERS.md and docs/samplers.md from the catalogue.

Run from the repository root: ``python scripts/generate_sampler_docs.py``.
The tables and the files that hold them are :mod:`tracer.sampling.sampler_docs`'s
(``targets``); ``tests/sampling/test_sampler_catalogue.py`` fails when a file
drifts from them.
"""
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from tracer.sampling import sampler_docs  # noqa: E402

if __name__ == "__main__":
    changed = sampler_docs.update_files()
    print("updated: " + ", ".join(changed) if changed else "sampler tables up to date")
