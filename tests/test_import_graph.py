"""The import contract of the package layout (issue 27; docs/architecture.md).

The graph is read from the sources (every ``from . import`` / ``from .x import``
and absolute ``tracer.``/``addon.`` import, also those inside functions, which
would only hide a circle), so it needs neither bpy nor Numba.  The contract:

* no import circles anywhere in ``tracer/`` and ``addon/``;
* the layers below, bottom to top: a module imports only modules of its own
  layer or of layers below; layers named in one tier (``geometry | scene |
  sampling``) are independent: neither imports the other;
* the same inside ``tracer.experiments`` and inside ``tracer.sampling``;
* every module belongs to exactly one layer (a new folder must be placed).

The checker is tested on made-up graphs too: it must catch an upward import, an
import between independent siblings, a module of no layer and a circle.
The fresh-interpreter imports check the layering from the other side: the
pure-Python modules that the add-on's UI imports do not import Numba.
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

# Bottom to top.  Each tier is a tuple of independent layers; each layer a list of module prefixes
# ("tracer" alone is the package's API module, tracer/__init__.py, not everything under it).
LAYERS = (
    (("base", ["tracer.base"]),),
    (("geometry", ["tracer.geometry"]), ("scene", ["tracer.scene"]), ("sampling", ["tracer.sampling"])),
    (("kernel", ["tracer.kernel"]),),
    (("render", ["tracer.render", "tracer.render_limits"]),),
    (("api", ["=tracer"]),),
    (("experiments", ["tracer.experiments"]),),
    (("cli", ["tracer.cli", "tracer.__main__"]),),
    (("addon", ["addon"]),),
)
EXPERIMENT_LAYERS = (
    (("common", ["tracer.experiments.common"]),),
    (("analysis", ["tracer.experiments.analysis"]), ("peers", ["tracer.experiments.peers"])),
    (("viewer", ["tracer.experiments.viewer"]),),
    (("studies", ["tracer.experiments.studies"]),),
    (("benchmarks", ["=tracer.experiments", "tracer.experiments.bench", "tracer.experiments.analysis_bench"]),),
)
_S = "tracer.sampling."
SAMPLING_LAYERS = (
    # the contract shared by the kernels and the configuration: catalogue entries, slots, tables, labels
    (("contract", [_S + m for m in ("catalogue", "context", "tables", "sampler_text", "entries", "dispatch",
                                    "hashing")]),),
    # Numba constructions, the sampling kernel, the built-in samplers: every other module of the package
    (("constructions", ["*tracer.sampling"]),),
    # configured samplers: module lookup, make_context, points(), plug-in registration and checks
    (("configuration", [_S + m for m in ("sampler_modules", "registry", "points", "plugins")]),),
    (("tools", ["=tracer.sampling", _S + "bench", _S + "sampler_docs"]),),
)
CONTRACTS = {"tracer and addon": (LAYERS, ("tracer", "addon")),
             "tracer.experiments": (EXPERIMENT_LAYERS, ("tracer.experiments",)),
             "tracer.sampling": (SAMPLING_LAYERS, ("tracer.sampling",))}

# The circles broken so far: issue 10's (and addon.engine <-> addon.viewport), issue 27's.
FREED = ("addon.experiments.properties", "addon.experiments.viewer", "tracer.experiments.common.specs",
         "tracer.experiments.common.sources", "addon.engine", "addon.viewport",
         "tracer.sampling.block", "tracer.sampling.context", "tracer.sampling.kernel", "tracer.sampling.plugins",
         "tracer.sampling.points", "tracer.sampling.registry", "tracer.sampling.tables",
         "tracer.experiments.studies.cluster", "tracer.experiments.studies.study",
         "tracer.experiments.studies.integrate", "tracer.cli.experiments_cmd", "tracer.cli.analysis_cmd",
         "tracer.render", "tracer")


def _module_name(path: pathlib.Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules() -> dict:
    return {_module_name(p): p for package in PACKAGES for p in (ROOT / package).rglob("*.py")}


def import_graph() -> dict:
    """{module: set of package modules it imports}, anywhere in its source."""
    modules = _modules()
    graph = {}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        deps = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                deps.update(a.name for a in node.names)
                continue
            if not isinstance(node, ast.ImportFrom):
                continue
            if node.level:
                base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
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
        for w in graph.get(v, ()):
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


def _matches(module, prefix):
    """``=name``: that module only; ``*name``: everything under the package ``name`` (a fallback
    that loses to every other prefix); ``name``: that module and everything under it."""
    if prefix.startswith("="):
        return module == prefix[1:]
    prefix = prefix.lstrip("*")
    return module == prefix or module.startswith(prefix + ".")


def layer_of(module, layers):
    """(tier index, layer name) of ``module``, or None: the most specific prefix wins."""
    best = None
    for tier, group in enumerate(layers):
        for name, prefixes in group:
            for p in prefixes:
                if _matches(module, p):
                    rank = -1 if p.startswith("*") else len(p.lstrip("=*")) + (1 if p.startswith("=") else 0)
                    if best is None or rank > best[0]:
                        best = (rank, tier, name)
    return None if best is None else best[1:]


def unplaced(graph, layers, domain):
    """Modules of ``domain`` (package prefixes) that no layer names."""
    return sorted(m for m in graph if any(_matches(m, d) for d in domain) and layer_of(m, layers) is None)


def violations(graph, layers, domain):
    """Imports, both ends inside ``domain``, from a layer to a higher one or to an independent
    sibling layer: ``["a -> b (lower -> higher)", ...]``."""
    out = []
    for a in sorted(graph):
        if not any(_matches(a, d) for d in domain):
            continue
        la = layer_of(a, layers)
        for b in sorted(graph[a]):
            if not any(_matches(b, d) for d in domain):
                continue
            lb = layer_of(b, layers)
            if la is None or lb is None or la[1] == lb[1]:
                continue
            if lb[0] > la[0]:
                out.append(f"{a} -> {b} (upward: {la[1]} imports {lb[1]})")
            elif lb[0] == la[0]:
                out.append(f"{a} -> {b} (independent layers {la[1]} and {lb[1]})")
    return out


@pytest.fixture(scope="module")
def graph():
    return import_graph()


def test_no_import_circles(graph):
    found = [sorted(c) for c in cycles(graph)]
    assert found == [], f"import circles: {found}"


@pytest.mark.parametrize("contract", sorted(CONTRACTS))
def test_no_upward_imports(graph, contract):
    layers, domain = CONTRACTS[contract]
    assert violations(graph, layers, domain) == []


@pytest.mark.parametrize("contract", sorted(CONTRACTS))
def test_every_module_has_a_layer(graph, contract):
    layers, domain = CONTRACTS[contract]
    assert unplaced(graph, layers, domain) == []


def test_the_checker_catches_made_up_violations():
    # Circles, also through a function-level import and over three modules.
    assert cycles({"a": {"b"}, "b": {"a"}, "c": {"a"}}) == [{"a", "b"}]
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}) == [{"a", "b", "c"}]
    made_up = {
        "tracer.base.labels": {"tracer.kernel.bsdf"},                # base imports the kernel: upward
        "tracer.geometry.bvh": {"tracer.scene.model"},              # geometry and scene are independent
        "tracer.kernel.bsdf": {"tracer.base.labels", "tracer.geometry.bvh"},    # downward: allowed
        "tracer.render": {"tracer"},                                # the render API imports the package API
        "tracer.experiments.common.store": {"tracer.cli"},          # an experiment imports the CLI
        "tracer.cli": {"tracer.experiments.common.store", "tracer"},            # downward: allowed
        "tracer.scene.model": set(), "tracer": set(),
        "tracer.newfolder.thing": set(),                            # a module of no layer
    }
    found = violations(made_up, LAYERS, ("tracer", "addon"))
    assert found == ["tracer.base.labels -> tracer.kernel.bsdf (upward: base imports kernel)",
                     "tracer.experiments.common.store -> tracer.cli (upward: experiments imports cli)",
                     "tracer.geometry.bvh -> tracer.scene.model (independent layers geometry and scene)",
                     "tracer.render -> tracer (upward: render imports api)"]
    assert unplaced(made_up, LAYERS, ("tracer",)) == ["tracer.newfolder.thing"]
    inner = {"tracer.experiments.analysis.spectrum": {"tracer.experiments.peers.cycles"},
             "tracer.experiments.viewer.plots": {"tracer.experiments.studies.study"},
             "tracer.experiments.studies.study": {"tracer.experiments.viewer.plots"}}
    assert violations(inner, EXPERIMENT_LAYERS, ("tracer.experiments",)) == [
        "tracer.experiments.analysis.spectrum -> tracer.experiments.peers.cycles "
        "(independent layers analysis and peers)",
        "tracer.experiments.viewer.plots -> tracer.experiments.studies.study (upward: viewer imports studies)"]
    # The sampling package's fallback layer loses to the named ones.
    assert layer_of("tracer.sampling.samplers.sobol", SAMPLING_LAYERS) == (1, "constructions")
    assert layer_of("tracer.sampling.registry", SAMPLING_LAYERS) == (2, "configuration")
    assert layer_of("tracer.sampling", SAMPLING_LAYERS) == (3, "tools")


def test_the_graph_reader_reads_the_sources(graph):
    assert "tracer.experiments.common.sources" in graph["tracer.experiments.common.specs"]   # specs uses sources
    # a function-level import (registry imports entries inside make_context)
    assert "tracer.sampling.entries" in graph["tracer.sampling.registry"]
    # an add-on module's relative import of the tracer (addon/runtime.py: from ..tracer import render)
    assert "tracer.render" in graph["addon.runtime"]


@pytest.mark.parametrize("module", FREED)
def test_no_circle_through(graph, module):
    assert module in graph
    around = [c for c in cycles(graph) if module in c]
    assert around == [], f"{module} is on the import circle {sorted(around[0])}"


@pytest.mark.parametrize("module", ["tracer.experiments.common.specs", "tracer.experiments.common.sources",
                                    "tracer.experiments.common.sampler_spec", "tracer.base.labels",
                                    "tracer.scene.render_settings", "tracer.sampling.registry",
                                    "tracer.sampling.plugins", "tracer.cli"])
def test_imports_alone_in_a_fresh_interpreter(module):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    code = f"import {module}, sys; assert 'numba' not in sys.modules, 'imported numba'"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=ROOT,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
