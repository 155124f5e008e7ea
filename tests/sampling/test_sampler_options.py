"""One syntax for a sampler with options, ``name{key=value,...}:randomize`` (issue 26, item 9):
read by every command, the Python API and the Blender panel, written into every output.

The points tests check the options' mathematical effect independently: oa-bush of strength t
stratifies every t of its q + 1 dimensions on the q^t grid (counted exactly), and
faure-sequence{base=7} is Faure's sequence in base 7, computed here from its definition
(radical inverse of the index's digits multiplied by powers of the Pascal matrix mod 7).
"""
from __future__ import annotations

import csv
import itertools
import json
from fractions import Fraction
from math import comb

import numpy as np
import pytest

import tracer
from cli_runner import run_cli
from tracer.experiments.common.sampler_spec import SamplerSpec
from tracer.experiments.common.specs import parse_sampler_specs
from tracer.base.labels import (canonical_options, format_options, parse_sampler_text, sampler_label,
                                split_sampler_label, split_sampler_list)


# ----------------------------------------------------------------- the text form
@pytest.mark.parametrize("label", ["oa-bush{strength=3}:jitter", "faure-sequence{base=7,dimensions=3}:owen",
                                   "lattice{vector=fibonacci}:none", "halton:owen", "random:none"])
def test_label_spec_label_round_trip(label):
    spec = SamplerSpec.from_label(label)
    assert spec.label == label
    assert parse_sampler_specs(label) == [spec]
    assert parse_sampler_specs(spec.label)[0].label == label


def test_keys_are_sorted_and_values_typed():
    spec = parse_sampler_specs("faure-sequence{dimensions=3, base=7}:none")[0]
    assert spec.label == "faure-sequence{base=7,dimensions=3}:none"
    assert spec.options == (("base", 7), ("dimensions", 3)) and spec.options_text == "base=7,dimensions=3"
    assert parse_sampler_text("x{a=3,b=0.5,c=true,d=False,e=fibonacci,f=-2,g=1e-3}") == (
        "x", (("a", 3), ("b", 0.5), ("c", True), ("d", False), ("e", "fibonacci"), ("f", -2), ("g", 0.001)), None)
    assert type(dict(parse_sampler_text("x{a=3}")[1])["a"]) is int
    # dicts, pairs and text give one canonical form; a string "3" is read as the text form reads it
    assert canonical_options({"strength": "3"}) == canonical_options("strength=3") == (("strength", 3),)
    assert SamplerSpec("oa-bush", "jitter", {"strength": 3}) == SamplerSpec("oa-bush", "jitter", "strength=3")
    assert hash(SamplerSpec("oa-bush", "jitter", {"strength": 3})) == hash(SamplerSpec.from_label(
        "oa-bush{strength=3}:jitter"))
    assert sampler_label("sobol", "owen", {}) == "sobol:owen"        # no braces without options
    assert format_options({"b": 2.0, "a": True}) == "a=true,b=2.0"


def test_commas_inside_braces_do_not_split_the_list():
    assert split_sampler_list("a,b{x=1,y=2},c") == ["a", "b{x=1,y=2}", "c"]
    specs = parse_sampler_specs("random,faure-sequence{base=7,dimensions=3}:owen,oa-bush{strength=3}")
    assert [s.label for s in specs] == ["random:none", "faure-sequence{base=7,dimensions=3}:owen",
                                        "oa-bush{strength=3}:correlated-multi-jitter"]
    # the same sampler with other options is another spec; the same options twice are refused
    assert len(parse_sampler_specs("oa-bush{strength=2},oa-bush{strength=3}")) == 2
    with pytest.raises(ValueError, match="listed twice"):
        parse_sampler_specs("oa-bush{strength=3},oa-bush{strength=3}:correlated-multi-jitter")


def test_old_syntax_unchanged():
    specs = parse_sampler_specs("random,halton:owen,sobol")
    assert [s.label for s in specs] == ["random:none", "halton:owen", "sobol:owen"]
    assert all(s.options == () and s.options_text == "" for s in specs)
    assert split_sampler_label(" halton : owen ") == ("halton", "owen")
    assert SamplerSpec("sobol", "owen").file_stem == "sobol_owen"            # the study's old file names


@pytest.mark.parametrize("text, message", [
    ("oa-bush{strenght=3}", "oa-bush has no option 'strenght'; valid: strength"),
    ("faure-sequence{bas=7}", "faure-sequence has no option 'bas'; valid: dimensions, base"),
    ("halton{strength=3}", "halton has no option 'strength'; it takes no options"),
    ("oa-bush{strength=3", "'{' without '}'"),
    ("oa-bush}strength=3", "'}' without '{'"),
    ("oa-bush{strength}", "expected key=value, got 'strength'"),
    ("oa-bush{strength=}", "expected key=value"),
    ("oa-bush{strength=3,strength=2}", "strength is given twice"),
    ("oa-bush:jitter{strength=3}", "the options {...} go right after the sampler's name"),
    ("oa-bush{strength=3}jitter", "only ':randomize' may follow"),
    ("oa-bush{a=1}{b=2}", "one pair of braces"),
    ("oa-bush:strength=3", "has no randomization 'strength=3'; valid: correlated-multi-jitter, multi-jitter, "
                           "jitter, cranley-patterson, none (options go in braces: oa-bush{strength=3})"),
])
def test_malformed_or_unknown_options_are_refused_at_parse_time(text, message):
    with pytest.raises(ValueError) as err:
        parse_sampler_specs(text)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_api_text_form_merges_with_keywords_and_refuses_conflicts():
    with pytest.raises(ValueError, match=r"gives strength=3 and the keyword option strength=2"):
        tracer.points("oa-bush{strength=3}", 27, 2, strength=2)
    with pytest.raises(ValueError, match=r"names the randomization 'jitter' and randomize='none'"):
        tracer.points("oa-bush{strength=3}:jitter", 27, 2, randomize="none")
    with pytest.raises(ValueError, match="oa-bush has no option 'strenght'; valid: strength"):
        tracer.points("oa-bush{strenght=3}", 27, 2)
    # the same value both ways is no conflict; the options still act (strength 4 on 81 = 3^4 points,
    # whose default is strength 2): every 4 of the q + 1 = 4 dimensions stratified on the 3^4 grid
    x = tracer.points("oa-bush{strength=4}:none", 81, 4, strength=4, randomize="none")
    assert _stratified(x, 3, 4)
    assert not _stratified(tracer.points("oa-bush:none", 81, 4), 3, 4)


def _stratified(x, q, t):
    """Every t-subset of the columns has exactly one point in each of the q^t cells."""
    cells = np.floor(x * q).astype(int)
    return all(len({tuple(r) for r in cells[:, list(c)]}) == q ** t for c in itertools.combinations(range(x.shape[1]), t))


# ----------------------------------------------------------------- the commands
def test_samples_oa_bush_strength_3_is_stratified_on_the_cube_grid(tmp_path):
    out = tmp_path / "oa.npy"
    rc, stdout, err = run_cli(["samples", "oa-bush{strength=3}:jitter", "-n", "27", "--dims", "4", "--seed", "5",
                               "-o", str(out)])
    assert rc == 0, err
    assert "points of oa-bush{strength=3}:jitter" in stdout
    x = np.load(out)
    assert x.shape == (27, 4) and np.all((0 <= x) & (x < 1))
    assert _stratified(x, 3, 3)                       # all four 3-D projections of q + 1 = 4 dimensions


def _faure_point(i, j, b=7, digits=24):
    """Coordinate j of Faure's point i in base b: y = C^j a (C[r, k] = binom(k, r) mod b, so
    C^j[r, k] = binom(k, r) j^(k - r) mod b), x = sum y_r b^-(r+1), in exact arithmetic."""
    a = []
    while i:
        i, d = divmod(i, b)
        a.append(d)
    a += [0] * (digits - len(a))
    y = [sum(comb(k, r) * j ** (k - r) * a[k] for k in range(r, digits)) % b for r in range(digits)]
    return float(sum(Fraction(d, b ** (r + 1)) for r, d in enumerate(y)))


def test_samples_faure_sequence_base_7_is_faures_definition(tmp_path):
    out = tmp_path / "faure.csv"
    rc, stdout, err = run_cli(["samples", "faure-sequence{base=7}:none", "-n", "400", "--dims", "7", "-o", str(out)])
    assert rc == 0, err
    x = np.loadtxt(out, delimiter=",", skiprows=1)
    for i in (1, 2, 6, 7, 8, 48, 49, 50, 342, 343, 399):
        for j in range(7):
            assert x[i, j] == pytest.approx(_faure_point(i, j), abs=1e-15), (i, j)
    assert x[1, 0] == pytest.approx(1 / 7)               # not the default base 5 (1/5)


def test_render_records_the_options_in_the_exr_header(tmp_path):
    out = tmp_path / "oa.exr"
    rc, stdout, err = run_cli(["render", "--sampler", "oa-bush{strength=3}:jitter", "--spp", "27",
                               "--resolution", "8", "-q", "-o", str(out)])
    assert rc == 0, err
    assert "27 spp · oa-bush{strength=3}:jitter ·" in stdout
    _, header = tracer.read_exr(out)
    assert header["sampler"] == "oa-bush" and header["randomize"] == "jitter"
    assert header["sampler_options"] == "strength=3"
    assert header["sampler_label"] == "oa-bush{strength=3}:jitter"
    # a conflict between the label and --randomize is one line, exit status 2
    rc, _, err = run_cli(["render", "--sampler", "oa-bush{strength=3}:jitter", "--randomize", "none", "--spp", "27",
                          "--resolution", "8", "-q", "-o", str(out)])
    assert rc == 2 and err.count("\n") == 1 and "'jitter'" in err and "'none'" in err
    rc, _, err = run_cli(["render", "--sampler", "oa-bush{strenght=3}", "-o", str(out)])
    assert rc == 2 and err == "error: oa-bush has no option 'strenght'; valid: strength\n"


def test_render_api_takes_the_text_form(tmp_path):
    from tracer.experiments.studies.study import small_scene
    res = tracer.render(small_scene(tracer.cornell_box(), 4), sampler="faure-sequence{base=7}", spp=2)
    assert res.params["sampler_options"] == "base=7"
    assert res.params["sampler_label"] == "faure-sequence{base=7}:owen"
    plain = tracer.render(small_scene(tracer.cornell_box(), 4), sampler="sobol", spp=1)
    assert plain.params["sampler_options"] == "" and plain.params["sampler_label"] == "sobol:owen"


def _integrate(out, samplers, ns="8,27"):
    return run_cli(["integrate", "--integrand", "genz-gaussian", "--dims", "2", "--samplers", samplers,
                    "--n", ns, "--randomizations", "3", "--no-plots", "-q", "-o", str(out)])


def test_integrate_writes_the_label_in_summary_and_the_options_column(tmp_path):
    out = tmp_path / "int"
    rc, stdout, err = _integrate(out, "oa-bush{strength=3},halton:owen")
    assert rc == 0, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["run"]["samplers"] == ["oa-bush{strength=3}:correlated-multi-jitter", "halton:owen"]
    assert summary["oa-bush{strength=3}:correlated-multi-jitter"]["options"] == "strength=3"
    assert summary["halton:owen"]["options"] == ""
    with open(out / "results.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert {(r["sampler"], r["options"]) for r in rows} == {("oa-bush", "strength=3"), ("halton", "")}
    assert "oa-bush{strength=3}:correlated-multi-jitter" in stdout


def test_old_results_without_options_column_still_resume(tmp_path):
    out = tmp_path / "old"
    rc, _, err = _integrate(out, "halton:owen")
    assert rc == 0, err
    for name in ("results.csv", "koksma_hlawka.csv"):         # as an older version wrote them
        with open(out / name, newline="") as fh:
            rows = list(csv.DictReader(fh))
        with open(out / name, "w", newline="") as fh:
            w = csv.DictWriter(fh, [c for c in rows[0] if c != "options"], extrasaction="ignore")
            w.writeheader()
            w.writerows(rows)
    old_rmse = [r["rmse"] for r in csv.DictReader(open(out / "results.csv", newline=""))]
    rc, stdout, err = _integrate(out, "halton:owen", ns="8,27,64")        # one more n: the file is rewritten
    assert rc == 0, err
    rows = list(csv.DictReader(open(out / "results.csv", newline="")))
    assert [r["n"] for r in rows] == ["8", "27", "64"] and all(r["options"] == "" for r in rows)
    assert [r["rmse"] for r in rows[:2]] == old_rmse                    # the old rows kept, not redone
    summary = json.loads((out / "summary.json").read_text())
    assert [p["n"] for p in summary["halton:owen"]["per_n"]] == [8, 27, 64]


def test_study_keeps_specs_that_differ_only_in_options_apart(tmp_path):
    out = tmp_path / "study"
    rc, stdout, err = run_cli(["study", "cornell", "--resolution", "8", "--samplers",
                               "oa-bush{strength=3},oa-bush{strength=2}", "--spp", "64", "--seeds", "2",
                               "--reference-spp", "64", "--no-plots", "-q", "-o", str(out)])
    assert rc == 0, err
    summary = json.loads((out / "summary.json").read_text())
    keys = {"oa-bush{strength=3}:correlated-multi-jitter", "oa-bush{strength=2}:correlated-multi-jitter"}
    assert keys <= set(summary) and all(summary[k]["per_spp"][0]["replicates"] == 2 for k in keys)
    rows = list(csv.DictReader(open(out / "results.csv", newline="")))
    assert sorted(r["options"] for r in rows) == ["strength=2"] * 2 + ["strength=3"] * 2
    # the two strengths are different point sets, so their renders differ
    rmse = {r["options"]: float(r["rmse"]) for r in rows if r["seed"] == "0"}
    assert rmse["strength=2"] != rmse["strength=3"]


def test_spectrum_and_view_name_the_label(tmp_path):
    rc, _, err = run_cli(["spectrum", "faure-sequence{base=7}:owen", "-n", "49", "--realizations", "2",
                          "--no-plots", "-o", str(tmp_path / "spec")])
    assert rc == 0, err
    info = json.loads((tmp_path / "spec" / "spectrum.json").read_text())
    assert info["label"] == "faure-sequence{base=7}:owen" and info["options"] == "base=7"
    assert info["title"].startswith("faure-sequence{base=7}:owen")
    png = tmp_path / "v.png"
    rc, _, err = run_cli(["view", "faure-sequence{base=7}:none", "--dims", "0,1", "-n", "49", "--grid", "auto",
                          "--backend", "raster", "-o", str(png)])
    assert rc == 0, err
    from tracer.experiments.viewer import view
    data = view.single_view(SamplerSpec("faure-sequence", "none", {"base": 7}), (0, 1), 49, grid="auto")
    assert data.title.startswith("faure-sequence{base=7}:none")
    assert (data.grid.base_x, data.grid.base_y, data.grid.cells_x * data.grid.cells_y) == (7, 7, 49)   # its base
    rc, _, err = run_cli(["view", "oa-bush{strenght=3}", "--dims", "0,1", "-n", "9", "-o", str(png)])
    assert rc == 2 and "valid: strength" in err


def test_run_py_takes_the_label_and_exports_the_options(tmp_path):
    # addon/run.py --sampler LABEL sets Sampler, Sampler Options and Randomization; the exported
    # scene file's render block carries them for `python -m tracer render` (no render, no kernels)
    import os
    import subprocess
    import sys
    from tracer_scenes import REPO
    out = tmp_path / "box.json"
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "SAMPLING_LAB_NUMBA_SOURCES")}
    p = subprocess.run([sys.executable, str(REPO / "addon" / "run.py"), str(REPO / "sample_scenes" / "cornell.blend"),
                        "--", "--sampler", "oa-bush{strength=3}:jitter", "--spp", "27", "--export", str(out),
                        "--no-render"], capture_output=True, text=True, timeout=600, env=env, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    render = json.loads(out.read_text())["render"]
    assert (render["sampler"], render["randomize"], render["sampler_options"]) == ("oa-bush", "jitter", {"strength": 3})
    p = subprocess.run([sys.executable, str(REPO / "addon" / "run.py"), str(REPO / "sample_scenes" / "cornell.blend"),
                        "--", "--sampler", "oa-bush{strenght=3}", "--export", str(out), "--no-render"],
                       capture_output=True, text=True, timeout=600, env=env, cwd=tmp_path)
    assert p.returncode == 2 and "Sampler Options: oa-bush has no option 'strenght'; valid: strength" in p.stderr
