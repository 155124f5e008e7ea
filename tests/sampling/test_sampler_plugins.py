"""Plug-in samplers (issue 10): the R2 example everywhere the built-ins go,
registration errors, the Numba-free catalogue, entry points, the compile cache."""
import json
import os
import pickle
import subprocess
import sys
import textwrap
from decimal import Decimal, getcontext
from pathlib import Path

import numpy as np
import pytest

import tracer
from tracer.sampling import catalogue, plugins

from cli_runner import run_cli

REPO = Path(__file__).resolve().parents[2]
R2 = REPO / "docs" / "examples" / "r2_sampler.py"


@pytest.fixture(scope="module")
def r2():
    name = tracer.register_sampler(str(R2))
    yield name
    plugins.unregister_sampler(name)


def _plastic_r2(n):
    """frac(i/g), frac(i/g^2) at 50 digits, g the real root of x^3 = x + 1 (Newton)."""
    getcontext().prec = 50
    g = Decimal("1.3")
    for _ in range(60):
        g = g - (g ** 3 - g - 1) / (3 * g ** 2 - 1)
    a1, a2 = 1 / g, 1 / (g * g)
    out = np.empty((n, 2))
    for i in range(n):
        out[i] = [float((i * a1) % 1), float((i * a2) % 1)]
    return out


def test_r2_is_listed_and_equals_the_plastic_number_recurrence(r2):
    row = {s["name"]: s for s in tracer.samplers()}[r2]
    assert row["plugin"] and row["kind"] == "sequence" and row["default_randomization"] == "cranley-patterson"
    assert row["sid"] >= catalogue.PLUGIN_SID_BASE
    x = tracer.points(r2, 2000, 4, randomize="none")
    ref = _plastic_r2(2000)
    # 64-bit fixed point truncated to 53 bits: within 2^-52 of the exact fraction (or wrapped at 1)
    d = np.abs(x[:, :2] - ref)
    assert np.all(np.minimum(d, 1 - d) <= 2.0 ** -50), d.max()
    np.testing.assert_array_equal(x[:, 2:], x[:, :2])         # every pair is R2 without randomization


def test_r2_randomized_pairs_are_uniform_and_decorrelated(r2):
    # Cranley-Patterson: each value uniform over seeds (mean 1/2, SE sqrt(1/12 / R)).
    R = 4000
    v = np.array([tracer.points(r2, 1, 4, seed=s, start=7)[0] for s in range(R)])
    se = np.sqrt(1 / 12 / R)
    assert np.all(np.abs(v.mean(axis=0) - 0.5) < 4 * se), v.mean(axis=0)
    r = np.corrcoef(v[:, 0], v[:, 2])[0, 1]                   # pairs get independent shifts
    assert abs(r) < 4 / np.sqrt(R), r


def test_r2_renders_and_points_match_the_values_the_renderer_consumed(r2):
    from tracer.scene.scenes import cornell_box
    scene = cornell_box(12, 10)
    res = tracer.render(scene, sampler=r2, spp=8, seed=5, integrator="nee", max_depth=3,
                        record_pixel=(4, 3), threads=1)
    img = np.asarray(res.image)
    assert np.all(np.isfinite(img)) and img.mean() > 0.01
    rec = np.asarray(res.recorded)
    dims = min(rec.shape[1], 8)
    pts = tracer.points(r2, 8, dims, seed=5, pixel=(4, 3), width=12, height=10)
    used = [d for d in range(dims) if not res.dimension_names[d].endswith(".pad")]   # no path consumes a pad
    np.testing.assert_array_equal(rec[:, used], pts[:, used])
    # the same expected image as an independent-random render: image means within 4 standard errors
    # (each from the per-pixel sample variance of its own render)
    def mean_and_se(sampler):
        r = tracer.render(scene, sampler=sampler, spp=64, seed=2, integrator="nee", max_depth=3, threads=1,
                          moments=True)
        m = r.moments
        s1, s2 = np.asarray(m["sum"], np.float64), np.asarray(m["sum_sq"], np.float64)
        var = (s2 - s1 * s1 / 64) / 63
        return s1.mean() / 64, np.sqrt(var.sum() / 64) / var.size
    (ma, sa), (mb, sb) = mean_and_se(r2), mean_and_se("random")
    assert abs(ma - mb) < 4 * np.hypot(sa, sb), (ma, mb, sa, sb)


def test_context_pickles_by_configuration(r2):
    from tracer.sampling import make_context
    from tracer.sampling.points import _fill_values
    for name, kw in ((r2, {}), ("sobol", {"mapping": "global", "width": 8, "height": 8, "n": 4}),
                     ("pmj02", {"n": 16})):
        ctx = make_context(name, seed=3, **kw)
        back = pickle.loads(pickle.dumps(ctx))
        a, b = np.empty((4, 3)), np.empty((4, 3))
        _fill_values(ctx.ip, ctx.tu, ctx.tf, np.int64(1), np.int64(2), np.uint64(0), a)
        _fill_values(back.ip, back.tu, back.tf, np.int64(1), np.int64(2), np.uint64(0), b)
        np.testing.assert_array_equal(a, b)
        assert (back.name, back.randomize, back.mapping, back.n) == (ctx.name, ctx.randomize, ctx.mapping, ctx.n)


def test_r2_in_the_viewer_and_a_study_through_the_cli(r2, tmp_path):
    png = tmp_path / "r2.png"
    rc, out, err = run_cli(["view", "r2", "--dims", "0,1", "-n", "64", "--randomize", "none",
                            "--sampler-module", str(R2), "-o", str(png), "--backend", "raster"])
    assert rc == 0, err
    assert png.stat().st_size > 1000
    rc, out, err = run_cli(["study", "cornell", "--samplers", "r2,random", "--spp", "1..2", "--seeds", "2",
                            "--resolution", "8", "--reference-spp", "16", "--max-depth", "2", "-o",
                            str(tmp_path / "study"), "--no-plots", "-q", "--sampler-module", str(R2)])
    assert rc == 0, err
    import csv
    with open(tmp_path / "study" / "results.csv") as f:
        rows = list(csv.DictReader(f))
    got = {(r["sampler"], int(r["spp"])) for r in rows}
    assert {("r2", 1), ("r2", 2), ("random", 1), ("random", 2)} <= got
    assert all(np.isfinite(float(r["rmse"])) and float(r["rmse"]) > 0 for r in rows)


def _plugin(tmp_path, body, name="bad.py"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(body))
    return str(p)


HEADER = """
import numpy as np
from numba import njit
INFO = dict(name="{name}", kind="sequence", randomizations=("none",), default="none", max_dims=4)
"""


@pytest.mark.parametrize("body,message", [
    (HEADER.format(name="outside") + "@njit\ndef value(ip, tu, tf, px, py, index, dim, key):\n    return 1.5\n",
     r"returned 1.5 at pixel \(0, 0\), index 0, dimension 0: values must be in \[0, 1\)"),
    (HEADER.format(name="f32") + "@njit\ndef value(ip, tu, tf, px, py, index, dim, key):\n"
                                 "    return 0.99999999\n", r"values must be in \[0, 1\) \(also in float32\)"),
    (HEADER.format(name="nan") + "@njit\ndef value(ip, tu, tf, px, py, index, dim, key):\n"
                                 "    return np.nan\n", r"returned nan"),
    (HEADER.format(name="sig") + "@njit\ndef value(index, dim):\n    return 0.5\n",
     r"'value' takes 2 arguments; the contract is value\(ip, tu, tf, px, py, index, dim, key\)"),
    (HEADER.format(name="plain") + "def value(ip, tu, tf, px, py, index, dim, key):\n    return 0.5\n",
     r"'value' must be compiled with @numba.njit"),
    (HEADER.format(name="sobol") + "@njit\ndef value(ip, tu, tf, px, py, index, dim, key):\n    return 0.5\n",
     r"sampler name 'sobol' is a built-in sampler's"),
    (HEADER.format(name="novalue"), r"defines no 'value' function"),
    ("INFO = dict(name='x', kind='sequence', default='none')\n", r"INFO lacks the field\(s\) randomizations"),
    ("INFO = dict(name='x', kind='stream', randomizations=('none',), default='none', max_dims=2)\n",
     r"kind must be 'sequence' or 'set', got 'stream'"),
    ("INFO = dict(name='x', kind='set', randomizations=('wobble',), default='wobble', max_dims=2)\n",
     r"unknown randomization\(s\) 'wobble'"),
    ("N = 3\nINFO = dict(name='x', kind='set', randomizations=('none',), default='none', max_dims=N)\n",
     r"field max_dims: catalogue entries must be literals"),
    (HEADER.format(name="typo") + "@njit\ndef value(ip, tu, tf, px, py, index, dim, key):\n"
                                  "    return undefined_name + 0.5\n", r"could not be compiled"),
])
def test_registration_errors_name_the_file_and_the_problem(tmp_path, body, message):
    path = _plugin(tmp_path, body)
    with pytest.raises(ValueError, match=message) as e:
        tracer.register_sampler(path)
    assert path in str(e.value) and "\n" not in str(e.value)
    assert all(not s["plugin"] or s["name"] == "r2" for s in tracer.samplers())   # nothing left behind


def test_cli_reports_a_bad_module_in_one_line(tmp_path):
    rc, out, err = run_cli(["samples", "sobol", "-n", "4", "--dims", "2", "-o", str(tmp_path / "p.npy"),
                            "--sampler-module", str(tmp_path / "missing.py")])
    assert rc == 2 and err.strip().count("\n") == 0 and "missing.py: no such file" in err, err


def _python(code, env_extra=None, cwd=None):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO)] + ([env_extra.pop("PYTHONPATH")]
                                                                      if env_extra and "PYTHONPATH" in env_extra
                                                                      else [])))
    env.update(env_extra or {})
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=cwd, timeout=300)
    assert p.returncode == 0, p.stderr
    return p.stdout


def test_catalogue_is_read_without_numba():
    out = _python("import sys, json; from tracer.sampling import catalogue; "
                  "e = catalogue.entries(); print(json.dumps([len(e), 'numba' in sys.modules]))")
    count, numba_loaded = json.loads(out)
    assert count >= 14 and numba_loaded is False


def test_entry_point_group_lists_an_installed_sampler_without_importing_it(tmp_path):
    site = tmp_path / "site"
    (site / "r2_pkg").mkdir(parents=True)
    (site / "r2_pkg" / "__init__.py").write_text("")
    (site / "r2_pkg" / "sampler.py").write_text(R2.read_text().replace('name="r2"', 'name="r2-installed"'))
    dist = site / "r2_pkg-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: r2-pkg\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text("[sampling_lab.samplers]\nr2 = r2_pkg.sampler\n")
    out = _python("import sys, json, tracer; names = [s['name'] for s in tracer.samplers()]; "
                  "loaded = 'r2_pkg.sampler' in sys.modules; "
                  "x = tracer.points('r2-installed', 3, 2, randomize='none'); "
                  "print(json.dumps([names[-1], loaded, x[1].tolist()]))",
                  env_extra={"PYTHONPATH": str(site)})
    last, loaded, x1 = json.loads(out)
    assert last == "r2-installed" and loaded is False
    np.testing.assert_allclose(x1, _plastic_r2(2)[1], atol=2.0 ** -50)


def test_first_compile_is_announced_then_loaded_from_the_cache(tmp_path):
    cache = tmp_path / "cache"
    env = {"SAMPLING_LAB_CACHE_DIR": str(cache)}
    argv = [sys.executable, "-m", "tracer", "samples", "r2", "-n", "4", "--dims", "2",
            "--sampler-module", str(R2), "-o", str(tmp_path / "p.npy")]
    full = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "SAMPLING_LAB_NUMBA_SOURCES")}
    full.update(PYTHONPATH=str(REPO), **env)
    first = subprocess.run(argv, capture_output=True, text=True, env=full, cwd=tmp_path, timeout=600)
    second = subprocess.run(argv, capture_output=True, text=True, env=full, cwd=tmp_path, timeout=600)
    assert first.returncode == 0 and second.returncode == 0, (first.stderr, second.stderr)
    assert "compiling sampler 'r2'" in first.stderr
    assert "compiling" not in second.stderr
    # an edited file (other content) is compiled again
    edited = tmp_path / "r2_edited.py"
    edited.write_text(R2.read_text() + "\n# edited\n")
    argv[argv.index(str(R2))] = str(edited)
    third = subprocess.run(argv, capture_output=True, text=True, env=full, cwd=tmp_path, timeout=600)
    assert third.returncode == 0 and "compiling sampler 'r2'" in third.stderr, third.stderr


# ---------------------------------------------------------------- the contract as docs/samplers-api.md states it (issue 32)

_VALUE = ("@njit(cache=True, nogil=True)\ndef value(ip, tu, tf, px, py, index, dim, key):\n"
          "    return ((index * 0.6180339887498949 + dim * 0.7548776662466927) % 1.0) * 0.999\n")


def _write(tmp_path, name, text):
    path = tmp_path / f"{name}.py"
    path.write_text(textwrap.dedent(text))
    return path


def test_a_samplerinfo_entry_without_sid_registers_and_one_with_sid_is_refused(tmp_path):
    """The docs offer INFO = SamplerInfo(...) and say plug-ins leave sid out: both hold."""
    path = _write(tmp_path, "infoclass", "import numpy as np\nfrom numba import njit\n"
                  "from tracer.sampling.catalogue import SamplerInfo\n"
                  "INFO = SamplerInfo(name='infoclass', kind='sequence', randomizations=('none',), default='none', "
                  "max_dims=4)\n" + _VALUE)
    name = tracer.register_sampler(str(path))
    try:
        row = {s["name"]: s for s in tracer.samplers()}[name]
        assert row["sid"] >= catalogue.PLUGIN_SID_BASE
        x = tracer.points(name, 3, 2, randomize="none")
        np.testing.assert_allclose(x[:, 0], [(i * 0.6180339887498949) % 1.0 * 0.999 for i in range(3)])
    finally:
        plugins.unregister_sampler(name)
    path = _write(tmp_path, "withsid", "import numpy as np\nfrom numba import njit\n"
                  "INFO = dict(name='withsid', sid=1234, kind='sequence', randomizations=('none',), default='none', "
                  "max_dims=4)\n" + _VALUE)
    with pytest.raises(ValueError, match=r"withsid\.py:\d+: INFO gives sid=1234; plug-ins leave sid out"):
        tracer.register_sampler(str(path))


def test_an_entry_without_max_dims_is_refused_naming_the_required_fields(tmp_path):
    path = _write(tmp_path, "nodims", "import numpy as np\nfrom numba import njit\n"
                  "INFO = dict(name='nodims', kind='sequence', randomizations=('none',), default='none')\n" + _VALUE)
    with pytest.raises(ValueError, match=r"nodims\.py:\d+: INFO lacks the field\(s\) max_dims \(required: name, kind, "
                                         r"randomizations, default, max_dims\)"):
        tracer.register_sampler(str(path))


def test_max_index_is_an_exclusive_bound_the_renderer_and_points_enforce(tmp_path):
    path = _write(tmp_path, "short", "import numpy as np\nfrom numba import njit\n"
                  "INFO = dict(name='short', kind='sequence', randomizations=('none',), default='none', "
                  "max_dims=64, max_index=16)\n" + _VALUE)
    name = tracer.register_sampler(str(path))
    try:
        scene = tracer.cornell_box(4, 4)
        assert tracer.render(scene, sampler=name, spp=16).spp == 16            # indices 0..15: allowed
        with pytest.raises(ValueError, match=r"sampler 'short' \(.*short\.py\) supports sample indices below 16 "
                                             r"\(its max_index\): spp = 17 needs index 16"):
            tracer.render(scene, sampler=name, spp=17)
        assert tracer.points(name, 16, 2).shape == (16, 2)
        with pytest.raises(ValueError, match=r"start \+ n = 17 needs index 16"):
            tracer.points(name, 1, 2, start=16)
    finally:
        plugins.unregister_sampler(name)
    # a built-in set: N = max_index is allowed (indices 0..N-1), N = max_index + 1 is not
    assert tracer.points("pmj02", 4, 2, set_size=65536).shape == (4, 2)
    with pytest.raises(ValueError, match=r"pmj02"):
        tracer.points("pmj02", 4, 2, set_size=65537)


def test_an_index_limit_set_by_build_is_refused_naming_the_sampler_and_file(tmp_path):
    """Slot 21 is the index limit (not the sampler's own): a build that sets it bounds the
    samples per pixel, and a render beyond it says which sampler and file."""
    path = _write(tmp_path, "limited", "import numpy as np\nfrom numba import njit\n"
                  "INFO = dict(name='limited', kind='sequence', randomizations=('none',), default='none', "
                  "max_dims=64)\n"
                  "def build(cfg, tables):\n    tables.ip[21] = 3\n    tables.custom_index = False\n" + _VALUE)
    name = tracer.register_sampler(str(path))
    try:
        scene = tracer.cornell_box(4, 4)
        assert tracer.render(scene, sampler=name, spp=3).spp == 3
        with pytest.raises(ValueError, match=r"sampler 'limited' \(.*limited\.py\): this configuration has 3 samples "
                                             r"per pixel at most \(the index limit its build set, ip\[21\]\); "
                                             r"spp = 4 needs index 3"):
            tracer.render(scene, sampler=name, spp=4)
    finally:
        plugins.unregister_sampler(name)


def test_the_docs_name_files_that_exist_and_the_slots_the_code_reserves():
    from tracer.sampling import context as C
    text = " ".join((REPO / "docs" / "samplers-api.md").read_text().split())
    assert "slots 9..20 and 27..31" in text and f"Slot {C.IP_J_LIMIT} is the index limit" in text
    own = set(range(9, 21)) | set(range(27, 32))
    reserved = {C.IP_J_LIMIT, C.IP_RANDOM_DIMS_LEN, C.IP_TU_RANDOM_DIMS, C.IP_FN_VALUE, C.IP_FN_BLOCK, C.IP_FN_INDEX}
    assert not own & reserved and C.IP_SIZE == 32
    import re
    doc = plugins.register_sampler.__doc__
    for rel in re.findall(r"docs/examples/\w+\.py", doc + text):
        assert (REPO / rel).exists(), rel
