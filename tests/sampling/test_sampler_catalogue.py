"""The sampler catalogue (issue 10): stable ids, one module per sampler, the
generated tables in tracer/sampling/SAMPLERS.md and docs/samplers.md (README.md's
until issue 31)."""
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import tracer
from tracer.sampling import catalogue, sampler_docs

REPO = Path(__file__).resolve().parents[2]


# The ids .blend files store (addon/properties.py before the catalogue existed): never renumbered.
HISTORICAL_SAMPLER_IDS = {"random": 0, "xorshift": 1, "mt19937": 2, "rand15": 3, "stratified": 4,
                          "latin-hypercube": 5, "halton": 6, "hammersley": 7, "sobol": 8, "lattice": 9,
                          "cmj": 10, "pmj02": 11, "padded": 12, "zsobol": 13}
HISTORICAL_RANDOMIZATION_IDS = {"none": 0, "cranley-patterson": 1, "digit-shift": 2, "permute-digits": 3,
                                "faure": 4, "owen": 5, "jitter": 6, "owen-exact": 7}


def test_ids_stored_in_blend_files_never_change():
    ids = {e.name: e.sid for e in catalogue.builtin_entries().values()}
    assert {k: ids[k] for k in HISTORICAL_SAMPLER_IDS} == HISTORICAL_SAMPLER_IDS
    assert len(set(ids.values())) == len(ids) and max(ids.values()) < catalogue.PLUGIN_SID_BASE
    rid = catalogue.RANDOMIZATION_IDS
    assert {k: rid[k] for k in HISTORICAL_RANDOMIZATION_IDS} == HISTORICAL_RANDOMIZATION_IDS
    assert len(set(rid.values())) == len(rid)


def test_one_module_per_sampler():
    folder = REPO / "tracer" / "sampling" / "samplers"
    files = sorted(p.stem for p in folder.glob("*.py") if not p.name.startswith("_"))
    entries = catalogue.builtin_entries()
    assert sorted(e.module.rsplit(".", 1)[1] for e in entries.values()) == files
    for e in entries.values():
        assert e.module.rsplit(".", 1)[1] == e.name.replace("-", "_"), e.name
        assert e.reference and e.summary and e.padding, e.name


def test_no_sampler_is_named_outside_its_module():
    """The one-dispatch rule: no sampler is chosen by name or id outside its module
    (the catalogue, the registry and the docs generator read the entries)."""
    names = [e.name for e in catalogue.builtin_entries().values()]
    pattern = re.compile(r"""(?:==|!=|\bin\b)\s*\(?\s*["'](%s)["']""" % "|".join(map(re.escape, names)))
    offenders = []
    for path in (REPO / "tracer").rglob("*.py"):
        rel = path.relative_to(REPO).as_posix()
        if rel.startswith("tracer/sampling/samplers/"):
            continue
        for k, line in enumerate(path.read_text().splitlines(), 1):
            if pattern.search(line):
                offenders.append(f"{rel}:{k}: {line.strip()}")
    assert offenders == []


def test_samplers_lists_the_catalogue_with_its_fields():
    rows = [s for s in tracer.samplers() if not s["plugin"]]
    assert [r["name"] for r in rows] == list(catalogue.builtin_entries())
    for r in rows:
        assert r["default_randomization"] in r["randomizations"]
        x = tracer.points(r["name"], 4, min(3, r["max_dims"]), seed=1)
        assert x.shape == (4, min(3, r["max_dims"])) and np.all((x >= 0) & (x.astype(np.float32) < 1))


def test_generated_sampler_tables_have_not_drifted():
    expected = sampler_docs.expected_files()
    assert sorted(Path(p).resolve() for p in expected) == sorted(
        [REPO / "tracer" / "sampling" / "SAMPLERS.md", REPO / "docs" / "samplers.md"])
    for path, text in expected.items():
        with open(path, encoding="utf-8") as f:
            assert f.read() == text, f"{path} is out of date: run python scripts/generate_sampler_docs.py"


def test_a_drifted_table_is_seen_and_rewritten(tmp_path, monkeypatch):
    gen = sampler_docs
    doc = tmp_path / "samplers.md"
    doc.write_text((REPO / "docs" / "samplers.md").read_text().replace("| `halton` | sequence |", "| `halton` | set |"))
    monkeypatch.setattr(gen, "targets", lambda: [(str(doc), sampler_docs.short_table())])
    assert gen.expected_files()[str(doc)] != doc.read_text()
    assert gen.update_files() == [str(doc)] and gen.update_files() == []
    assert doc.read_text() == (REPO / "docs" / "samplers.md").read_text()


def test_samplers_doc_table_names_every_sampler_with_its_default():
    doc = (REPO / "docs" / "samplers.md").read_text()
    for e in catalogue.builtin_entries().values():
        assert re.search(rf"\| `{re.escape(e.name)}` \| {e.kind} \|[^\n]*\*\*`{re.escape(e.default)}`\*\*", doc)


def test_readme_points_to_the_samplers_doc():
    assert "(docs/samplers.md)" in (REPO / "README.md").read_text()


@pytest.mark.parametrize("field,value,message", [
    ("name", "a b", "name must be a non-empty string"),
    ("default", "owen", "default 'owen' is not one of its randomizations"),
    ("mappings", ("tiled",), "mappings must be a tuple of per-pixel, global"),
    ("max_dims", 0, "max_dims must be an integer >= 1"),
])
def test_invalid_entries_are_refused(field, value, message):
    base = dict(name="x", sid=1, kind="set", randomizations=("none",), default="none", max_dims=2)
    base[field] = value
    with pytest.raises(ValueError, match=re.escape(message)):
        catalogue.SamplerInfo(**base)


def test_cached_start_up_lists_samplers_quickly_without_numba():
    # Listing samplers (what the add-on and `--help` need) imports no Numba.
    code = "import sys, tracer; tracer.samplers(); print('numba' in sys.modules)"
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                       env=dict(os.environ, PYTHONPATH=str(REPO)))
    assert p.returncode == 0 and p.stdout.strip() == "False", p.stderr
