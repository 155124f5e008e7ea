"""Rewrite the sampler tables of tracer/sampling/SAMPLERS.md and docs/samplers.md from the catalogue.

Run from the repository root: ``python scripts/generate_sampler_docs.py``.

The tables themselves come from ``tracer.sampling.sampler_docs`` (the full one
for SAMPLERS.md, the short one, ``readme_table``, for docs/samplers.md); this
script decides where they go.  The short table lived in README.md until issue
31 moved it to docs/samplers.md, so the files are named here rather than by
``sampler_docs.expected_files()``, which still names README.md.
``tests/sampling/test_sampler_catalogue.py`` calls :func:`expected_files` and
fails when a file drifts from it.
"""
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from tracer.sampling import sampler_docs  # noqa: E402

SAMPLERS_DOC = os.path.join(ROOT, "docs", "samplers.md")


def targets():
    """[(path, table)] of the generated blocks."""
    return [(sampler_docs.SAMPLERS_MD, sampler_docs.samplers_md_table()),
            (SAMPLERS_DOC, sampler_docs.readme_table())]


def expected_files() -> dict:
    """{path: expected content} of the generated files."""
    out = {}
    for path, table in targets():
        with open(path, encoding="utf-8") as f:
            out[path] = sampler_docs.replace_block(f.read(), table, path)
    return out


def update_files() -> list:
    """Rewrite the generated blocks; returns the paths that changed."""
    changed = []
    for path, text in expected_files().items():
        with open(path, encoding="utf-8") as f:
            if f.read() == text:
                continue
        with open(path, "w", encoding="utf-8") as f:
            f.write(text)
        changed.append(path)
    return changed


if __name__ == "__main__":
    changed = update_files()
    print("updated: " + ", ".join(changed) if changed else "sampler tables up to date")
