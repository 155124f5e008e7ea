"""The sampler tables of ``tracer/sampling/SAMPLERS.md`` and ``docs/samplers.md``, generated from the catalogue.

``python scripts/generate_sampler_docs.py`` rewrites the text between the
``<!-- samplers:begin -->`` and ``<!-- samplers:end -->`` markers of both
files; ``tests/sampling/test_sampler_catalogue.py`` fails when they drift from
the catalogue.  Numba-free.
"""
from __future__ import annotations

import os

from . import catalogue

BEGIN = "<!-- samplers:begin (generated from the catalogue by scripts/generate_sampler_docs.py) -->"
END = "<!-- samplers:end -->"
HERE = os.path.dirname(os.path.abspath(__file__))
SAMPLERS_MD = os.path.join(HERE, "SAMPLERS.md")
SAMPLERS_DOC = os.path.join(os.path.dirname(os.path.dirname(HERE)), "docs", "samplers.md")


def _cell(text):
    return str(text).replace("|", "\\|").replace("\n", " ")


def _rands(e):
    return ", ".join(f"**`{r}`**" if r == e.default else f"`{r}`" for r in e.randomizations)


def samplers_md_table(entries=None) -> str:
    """The full table of SAMPLERS.md (every built-in sampler)."""
    entries = list((entries or catalogue.builtin_entries()).values())
    rows = ["| sampler | id | kind | randomizations (default in bold) | mappings | max dims | construction | "
            "dimensions beyond the construction | reference |",
            "|---|---|---|---|---|---|---|---|---|"]
    for e in entries:
        rows.append(f"| `{e.name}` | {e.sid} | {e.kind} | {_rands(e)} | {', '.join(e.mappings)} | {e.max_dims} | "
                    f"{_cell(e.summary)} | {_cell(e.padding)} | {_cell(e.reference)} |")
    return "\n".join(rows)


def short_table(entries=None) -> str:
    """The short table of docs/samplers.md."""
    entries = list((entries or catalogue.builtin_entries()).values())
    rows = ["| sampler | kind | randomizations (default in bold) | max dims | reference |",
            "| --- | --- | --- | --- | --- |"]
    for e in entries:
        rows.append(f"| `{e.name}` | {e.kind} | {_rands(e)} | {e.max_dims} | {_cell(e.reference)} |")
    return "\n".join(rows)


def replace_block(text: str, table: str, path: str) -> str:
    """``text`` with the block between the markers replaced by ``table``."""
    if text.count(BEGIN) != 1 or text.count(END) != 1 or text.index(BEGIN) > text.index(END):
        raise ValueError(f"{path}: expected one '{BEGIN}' ... '{END}' block")
    head, rest = text.split(BEGIN, 1)
    _old, tail = rest.split(END, 1)
    return f"{head}{BEGIN}\n{table}\n{END}{tail}"


def targets() -> list:
    """[(path, table)]: the files that hold a generated table, and the table."""
    return [(SAMPLERS_MD, samplers_md_table()), (SAMPLERS_DOC, short_table())]


def expected_files() -> dict:
    """{path: expected content} of the generated files."""
    out = {}
    for path, table in targets():
        with open(path, encoding="utf-8") as f:
            out[path] = replace_block(f.read(), table, path)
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
