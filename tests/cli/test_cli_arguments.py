"""Arguments at the edges: one clear line and exit status 2, never a traceback or a hang;
one ``--resolution`` syntax (WxH or a width) for every command; an explicit ``--sampler``
gets its own default randomization."""
import csv
import json
import os
import shutil
import subprocess
import sys
import threading
import tracemalloc

import numpy as np
import pytest
from cli_runner import run_cli

import tracer
from tracer.cli import CLIError, MAX_SIDE, parse_resolution
from tracer_scenes import REPO

CORNELL = str(REPO / "sample_scenes" / "cornell.json")
CATALOGUE = {s["name"]: s for s in tracer.samplers()}


def _one_line(rc, stderr):
    lines = stderr.strip().splitlines()
    assert rc == 2, (rc, stderr)
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in stderr, stderr
    return lines[0]


def _subprocess(*args, cwd):
    p = subprocess.run([sys.executable, "-m", "tracer", *args], cwd=cwd, capture_output=True, text=True,
                       env=dict(os.environ, PYTHONPATH=str(REPO)), timeout=120)
    return p.returncode, p.stderr


# ----------------------------------------------------------------- scene files
@pytest.fixture
def cornell_copy(tmp_path):
    shutil.copy(CORNELL, tmp_path / "box.json")
    shutil.copy(REPO / "sample_scenes" / "cornell.npz", tmp_path / "cornell.npz")
    return tmp_path / "box.json"


def test_corrupt_npz_is_one_line_naming_it(cornell_copy):
    npz = cornell_copy.parent / "cornell.npz"
    data = npz.read_bytes()
    corrupt = bytearray(data)
    corrupt[60:400] = bytes(b ^ 0x55 for b in corrupt[60:400])       # a zip whose member is damaged
    for content, why in [(data[: len(data) // 2], "not a .npz (zip) archive"),   # truncated: before, a traceback
                         (b"garbage", "not a .npz (zip) archive"),
                         (bytes(corrupt), "corrupt archive")]:
        npz.write_bytes(content)
        rc, _, err = run_cli(["render", str(cornell_copy), "-o", str(cornell_copy.parent / "x.exr")])
        line = _one_line(rc, err)
        assert f"{npz}: cannot read arrays: {why}" in line, line


def test_non_utf8_scene_names_the_file(cornell_copy):
    doc = json.loads(cornell_copy.read_text())
    doc["meta"] = {"name": "caf\u00e9"}
    cornell_copy.write_bytes(json.dumps(doc, ensure_ascii=False).encode("latin-1"))   # é is byte 0xe9
    rc, _, err = run_cli(["render", str(cornell_copy), "-o", str(cornell_copy.parent / "x.exr")])
    line = _one_line(rc, err)
    offset = json.dumps(doc, ensure_ascii=False).index("\u00e9")
    assert line == f"error: {cornell_copy}: not a UTF-8 text file (byte 0xe9 at offset {offset}); scene files " \
                   "are UTF-8 JSON"


# ------------------------------------------------------------------ --resolution
@pytest.mark.parametrize("text,expect", [("128x96", (128, 96)), ("128X96", (128, 96)), (" 7 ", (7, None)),
                                         ("1x1", (1, 1)), (f"{MAX_SIDE}", (MAX_SIDE, None))])
def test_parse_resolution(text, expect):
    assert parse_resolution(text) == expect


@pytest.mark.parametrize("text", ["0", "-5", "0x4", "4x0", "x4", "4x", "1x2x3", "big", "4.5", f"{MAX_SIDE + 1}x1"])
def test_parse_resolution_refuses(text):
    with pytest.raises(CLIError, match="--resolution"):
        parse_resolution(text)


def test_render_resolution_wxh_or_width(tmp_path):
    scene = tracer.cornell_box(64, 32)
    tracer.save_scene(scene, tmp_path / "wide.json")
    for flag, shape in (("12x10", (10, 12, 3)), ("16", (8, 16, 3))):        # a width keeps the 2:1 film
        out = tmp_path / f"r{flag}.exr"
        rc, _, err = run_cli(["render", str(tmp_path / "wide.json"), "-o", str(out), "--spp", "1", "--quiet",
                              "--sampler", "random", "--resolution", flag])
        assert rc == 0, err
        assert tracer.read_exr(out)[0].shape == shape


def test_huge_resolution_refused_with_the_memory_it_needs(tmp_path):
    """65536x65536: before, numpy's 96 GiB allocation error as a traceback (exit 1)."""
    rc, err = _subprocess("render", "-o", "x.exr", "--resolution", "65536x65536", cwd=tmp_path)
    line = _one_line(rc, err)
    # At least the float64 RGB accumulator: 24 bytes per pixel = 96 GiB.
    need = float(line.split("needs about ")[1].split(" GiB")[0])
    assert line.startswith("error: --resolution 65536x65536: the render needs about") and need >= 96.0, line
    assert os.listdir(tmp_path) == []


def test_memory_estimate_bounds_the_measured_allocations(tmp_path):
    """The estimate covers what a render with a cancel event and its EXR write allocate
    (numpy allocations traced by tracemalloc) without overstating it twice over."""
    from tracer.render import memory_estimate
    render = tracer.render
    render(tracer.cornell_box(4, 4), spp=1, sampler="random")             # compiled before tracing
    tracemalloc.start()
    try:
        r = render(tracer.cornell_box(256, 256), spp=2, sampler="random", cancel=threading.Event(),
                   progress=lambda p: None)
        tracer.write_exr(tmp_path / "m.exr", r.image, r.params)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    est = memory_estimate(256, 256)
    assert 0.5 * est <= peak <= est + (1 << 20), (peak, est)


@pytest.mark.parametrize("value,message", [("0", "--resolution 0: width and height must be in [1, 65536]"),
                                           ("-5", "--resolution -5: width and height must be in [1, 65536]"),
                                           ("8y8", "--resolution: expected WxH or a width")])
def test_study_resolution_refused(tmp_path, value, message):
    """Before: 0 was ignored (a full 256x256 study started), -5 complained about --crop."""
    out = tmp_path / "st"
    rc, _, err = run_cli(["study", "cornell", "--samplers", "random", "--spp", "1", "--seeds", "1", "-o", str(out),
                          "--resolution", value, "-q", "--no-plots"])
    assert message in _one_line(rc, err)
    assert not out.exists()


def test_study_accepts_wxh_and_a_width(tmp_path):
    for flag, (w, h) in (("8x6", (8, 6)), ("6", (6, 6))):
        out = tmp_path / flag
        rc, _, err = run_cli(["study", "cornell", "--samplers", "random", "--spp", "1,2", "--seeds", "2",
                              "--reference-spp", "8", "--resolution", flag, "-o", str(out), "-q", "--no-plots"])
        assert rc == 0, err
        img, _ = tracer.read_exr(out / "reference.exr")
        assert img.shape == (h, w, 3)
        with open(out / "results.csv", newline="") as fh:
            assert len(list(csv.DictReader(fh))) == 4


def test_bench_resolution_uses_the_same_parser():
    rc, _, err = run_cli(["bench", "--resolution", "0", "--no-cycles"])
    assert "--resolution 0: width and height must be in [1, 65536]" in _one_line(rc, err)


@pytest.mark.parametrize("value", ["0", "-5", "8y8"])
def test_dimensions_resolution_uses_the_same_parser(value):
    rc, _, err = run_cli(["dimensions", CORNELL, "--spp", "1", "--seeds", "3", "--resolution", value, "-q"])
    assert _one_line(rc, err).startswith("error: --resolution")


# ----------------------------------------------------------- integrate / view
def test_integrate_dims_beyond_the_sampler(tmp_path):
    out = tmp_path / "i"
    rc, _, err = run_cli(["integrate", "--integrand", "genz-product-peak", "--dims", "100000", "--samplers",
                          "sobol,random", "--n", "16", "--randomizations", "2", "-o", str(out)])
    line = _one_line(rc, err)           # no progress bar first: refused before the run starts
    assert f"--dims 100000: sampler 'sobol' has at most {CATALOGUE['sobol']['max_dims']} dimensions" in line
    assert not out.exists()
    rc, _, err = run_cli(["integrate", "--integrand", "genz-product-peak", "--dims", "60000", "--samplers",
                          "random", "--n", "16..1048576", "--randomizations", "2", "-o", str(out)])
    # 60000 x 2^20 float64 coordinates alone are 469 GiB.
    assert "--dims 60000 with --n up to 1048576: the point sets need about" in _one_line(rc, err)


@pytest.mark.parametrize("size", ["0", "100000", "-3"])
def test_view_size_out_of_range(tmp_path, size):
    """Before: --size 0 ended in 'cannot convert float NaN to integer', 100000 in a std::bad_alloc traceback."""
    rc, _, err = run_cli(["view", "random", "--dims", "0,1", "-n", "16", "--size", size,
                          "-o", str(tmp_path / "v.png")])
    assert f"--size must be in [64, 8192] pixels, got {size}" in _one_line(rc, err)
    assert not (tmp_path / "v.png").exists()


# ------------------------------------------------ explicit sampler, its default
@pytest.mark.parametrize("sampler", ["random", "halton", "stratified"])
def test_explicit_sampler_gets_its_default_randomization(tmp_path, sampler):
    """cornell.json stores sobol/owen; before, `--sampler random` failed ("randomization 'owen'
    is not valid for sampler 'random'") and `--sampler halton` rendered halton/owen."""
    assert tracer.load_scene(CORNELL).render["randomize"] == "owen"
    out = tmp_path / "s.exr"
    rc, _, err = run_cli(["render", CORNELL, "--sampler", sampler, "-o", str(out), "--spp", "1",
                          "--resolution", "8x8", "--quiet"])
    assert rc == 0, err
    header = tracer.read_exr(out)[1]
    assert (header["sampler"], header["randomize"]) == (sampler, CATALOGUE[sampler]["default_randomization"])


def test_scene_sampler_keeps_the_scene_randomization(tmp_path):
    out = tmp_path / "s.exr"
    rc, _, err = run_cli(["render", CORNELL, "-o", str(out), "--spp", "1", "--resolution", "8x8", "--quiet"])
    assert rc == 0, err
    header = tracer.read_exr(out)[1]
    assert (header["sampler"], header["randomize"]) == ("sobol", "owen")
    rc, _, err = run_cli(["render", CORNELL, "--sampler", "random", "--randomize", "owen", "-o", str(out)])
    assert "randomization 'owen' is not valid for sampler 'random'" in _one_line(rc, err)


def test_python_render_explicit_sampler_ignores_the_scene_defaults():
    from tracer.experiments.studies.study import small_scene
    scene = small_scene(tracer.load_scene(CORNELL), 8)
    r = tracer.render(scene, sampler="random", spp=1)
    assert r.params["randomize"] == CATALOGUE["random"]["default_randomization"]
    r = tracer.render(scene, sampler="halton", spp=1)
    assert r.params["randomize"] == CATALOGUE["halton"]["default_randomization"]
    assert np.all(np.isfinite(r.image))


def test_samples_written_whole_and_huge_sets_refused(tmp_path):
    out = tmp_path / "p.npy"
    rc, _, err = run_cli(["samples", "sobol", "-n", "8", "--dims", "3", "--randomize", "none", "-o", str(out)])
    assert rc == 0, err
    assert os.listdir(tmp_path) == ["p.npy"]
    # Unscrambled Sobol' (Joe-Kuo): the first points of dimension 0 are the van der Corput sequence.
    np.testing.assert_array_equal(np.load(out)[:4, 0], [0.0, 0.5, 0.75, 0.25])
    rc, _, err = run_cli(["samples", "random", "-n", "100000000", "--dims", "60000", "-o", str(tmp_path / "q.npy")])
    # 10^8 x 60000 float64 = 44703.5 GiB, more than any machine here.
    assert "samples: -n 100000000 --dims 60000 needs 44703.5 GiB of memory" in _one_line(rc, err)
    assert os.listdir(tmp_path) == ["p.npy"]
