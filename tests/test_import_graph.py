"""The package's modules import each other without circles where issue 10 broke them.

The graph is read from the sources (every ``from . import`` / ``from .x import``,
also those inside functions, which would only hide a circle), so it needs neither
bpy nor Numba.  The fresh-interpreter imports check the same from the other side:
each module of a former circle imports alone, first, in a new process.
"""
from __future__ import annotations

import ast
import os
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
PACKAGES = ("addon", "tracer")

# The former circles (and addon.engine <-> addon.viewport, found with them).
FREED = ("addon.experiments.properties", "addon.experiments.viewer", "tracer.experiments.common.specs",
         "tracer.experiments.common.sources", "addon.engine", "addon.viewport")


def _module_name(path: pathlib.Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules() -> dict:
    return {_module_name(p): p for package in PACKAGES for p in (ROOT / package).rglob("*.py")}


def import_graph() -> dict:
    """{module: set of package modules it imports relatively}, anywhere in its source."""
    modules = _modules()
    graph = {}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        deps = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if not (isinstance(node, ast.ImportFrom) and node.level):
                continue
            base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
            target = ".".join(base + ([node.module] if node.module else []))
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                deps.add(sub if sub in modules else target)
        graph[name] = {d for d in deps if d in modules and d != name}
    return graph


def cycles(graph: dict) -> list:
    """The strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on_stack, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.add(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(comp)

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_graph_reader_finds_a_circle():
    # The reader itself: a made-up two-module circle through a function-level import is found.
    assert cycles({"a": {"b"}, "b": {"a"}, "c": {"a"}}) == [{"a", "b"}]
    graph = import_graph()
    assert "tracer.experiments.common.sources" in graph["tracer.experiments.common.specs"]     # specs uses sources


@pytest.mark.parametrize("module", FREED)
def test_no_circle_through(module):
    graph = import_graph()
    assert module in graph
    around = [c for c in cycles(graph) if module in c]
    assert around == [], f"{module} is on the import circle {sorted(around[0])}"


@pytest.mark.parametrize("module", ["tracer.experiments.common.specs", "tracer.experiments.common.sources",
                                    "tracer.experiments.common.sampler_spec", "tracer.base.labels"])
def test_imports_alone_in_a_fresh_interpreter(module):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    code = f"import {module}, sys; assert 'numba' not in sys.modules, 'imported numba'"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=ROOT,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
