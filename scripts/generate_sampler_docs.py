"""Rewrite the sampler tables of tracer/sampling/SAMPLERS.md and README.md from the catalogue.

Run from the repository root: ``python scripts/generate_sampler_docs.py``.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from tracer.sampling.sampler_docs import update_files  # noqa: E402

if __name__ == "__main__":
    changed = update_files()
    print("updated: " + ", ".join(changed) if changed else "sampler tables up to date")
