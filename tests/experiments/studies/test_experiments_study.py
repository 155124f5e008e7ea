"""Render convergence study on a tiny Cornell box: rows, slopes, reference reuse, resume, CLI errors."""
import csv
import json
import math
import os

import numpy as np
import pytest
from cli_runner import run_cli

import tracer
from tracer.experiments.studies import study as st
from tracer.experiments.common.metrics import image_errors
from tracer.experiments.common.specs import parse_sampler_specs

SPP = [1, 2, 4, 8]
SEEDS = 3
WIDTH = 16


@pytest.fixture(scope="module")
def scene():
    return st.small_scene(tracer.cornell_box(), WIDTH)


@pytest.fixture(scope="module")
def scene_file(scene, tmp_path_factory):
    path = str(tmp_path_factory.mktemp("scene") / "box16.json")
    tracer.save_scene(scene, path)
    return path


@pytest.fixture(scope="module")
def done_study(scene, tmp_path_factory):
    outdir = str(tmp_path_factory.mktemp("study"))
    specs = parse_sampler_specs("random,sobol:owen")
    summary = st.run_study(scene, specs, SPP, SEEDS, outdir, reference="auto", reference_spp=512, crop=(4, 4, 8, 8))
    return summary, outdir, specs


def _rows(outdir):
    with open(os.path.join(outdir, "results.csv"), newline="") as fh:
        return list(csv.DictReader(fh))


def test_rows_one_per_render_with_contract_columns(done_study):
    summary, outdir, specs = done_study
    rows = _rows(outdir)
    assert len(rows) == len(specs) * len(SPP) * SEEDS
    for col in ("sampler", "randomize", "spp", "seed", "seconds", "rmse", "relmse", "bias", "samples_per_s",
                "threads"):
        assert col in rows[0]
    import numba
    for r in rows:
        assert float(r["seconds"]) > 0 and float(r["rmse"]) > 0
        assert int(r["threads"]) == numba.get_num_threads()
        assert float(r["samples_per_s"]) == pytest.approx(WIDTH * WIDTH * int(r["spp"]) / float(r["seconds"]),
                                                          rel=1e-6)


def test_row_errors_match_an_independent_render(done_study, scene):
    # The study renders with the scene file's integrator (nee for the Cornell box), the
    # tracer's other defaults, and the outline lattice off (1): the same as this render.
    summary, outdir, _ = done_study
    ref, _ = tracer.read_exr(os.path.join(outdir, "reference.exr"))
    res = tracer.render(scene, sampler="sobol", randomize="owen", spp=4, seed=2, integrator="nee", outline_samples=1)
    want = image_errors(res.image, np.asarray(ref)[..., :3])
    row = next(r for r in _rows(outdir) if r["sampler"] == "sobol" and r["spp"] == "4" and r["seed"] == "2")
    assert float(row["rmse"]) == pytest.approx(want["rmse"], rel=1e-6)
    assert float(row["relmse"]) == pytest.approx(want["relmse"], rel=1e-6)
    assert float(row["bias"]) == pytest.approx(want["bias"], rel=1e-5, abs=1e-9)


@pytest.fixture(scope="module")
def slope_study(tmp_path_factory):
    """A study whose truth is a closed form, so that its errors have no reference noise:
    a floor patch seen from above, lit only by a square emitter of half-size 0.5 at
    height 1 (path integrator, one bounce, albedo 1 so Russian roulette never ends a
    path).  A sample is radiance R if its cosine-sampled direction hits the emitter
    (probability p = the form factor) and 0 otherwise: pixel value R p, and the MC
    error of n samples sqrt(R^2 p (1 - p) / n) -- slope -1/2 exactly."""
    from tracer_scenes import rectangle_irradiance, small_light_scene
    radiance, size = 2.0, 8
    scene = small_light_scene(half=0.5, height=1.0, radiance=radiance, albedo=1.0, size=size)
    p = 4 * rectangle_irradiance(0.5, 0.5, 1.0) / math.pi
    outdir = tmp_path_factory.mktemp("slopes")
    truth = str(outdir / "truth.exr")
    tracer.write_exr(truth, np.full((size, size, 3), radiance * p, np.float32))
    specs = parse_sampler_specs("random,sobol:owen")
    return st.run_study(scene, specs, [1 << k for k in range(9)], 4, str(outdir / "study"), reference=truth,
                        integrator="path", max_depth=1, plots=False)


def test_mc_slope_is_one_half(slope_study):
    """Theory: -1/2 inside the fitted slope's 95 % CI, and the CI narrow enough (half-width
    <= 0.05) that a slope of -0.45 or -0.55 would fail.  Before: the CI of a 1..8 spp study
    with a rendered reference, [-0.71, -0.22], accepted nearly anything."""
    e = slope_study["random:none"]
    lo, hi = e["slope_ci"]
    assert lo <= -0.5 <= hi, (e["slope"], e["slope_ci"])
    assert hi - lo <= 0.1, e["slope_ci"]


def test_qmc_slope_between_mc_and_the_smooth_rate(slope_study):
    """Owen-scrambled Sobol' (a (t, s)-net in base 2) on a square-integrable integrand:
    variance o(1/n), so the error falls faster than MC's n^-1/2, and no faster than the
    n^-3/2 of smooth integrands (Owen 1997, "Scrambled net variance for integrals of smooth
    functions"); an indicator of a region with a smooth boundary, as here, lies in
    between (n^-3/4).  The fitted slope's whole 95 % CI must lie in (-1.5, -0.5): an
    unrandomized or MC-like sequence fails."""
    e = slope_study["sobol:owen"]
    lo, hi = e["slope_ci"]
    assert -1.5 < lo and hi < -0.5, (e["slope"], e["slope_ci"])
    assert hi - lo <= 0.3, e["slope_ci"]


def test_study_summary_fields(done_study):
    summary, outdir, _ = done_study
    js = json.loads(open(os.path.join(outdir, "summary.json")).read())
    for label in ("random:none", "sobol:owen"):
        x = js[label]
        assert [p["spp"] for p in x["per_spp"]] == SPP
        for p in x["per_spp"]:
            assert p["rmse_ci"][0] <= p["rmse"] <= p["rmse_ci"][1]
            assert p["efficiency"] == pytest.approx(1 / (p["rmse"] ** 2 * p["seconds"]), rel=1e-9)
        assert x["target"]["rmse"] == js["run"]["target_rmse"]
        assert x["target"]["spp"] > SPP[-1]
    assert js["run"]["reference"]["kind"] == "auto"
    assert js["run"]["reference"]["sampler"] == "sobol:owen"       # fixed: rows do not depend on the samplers
    assert js["run"]["reference"]["seed"] == st.REFERENCE_SEED     # seeds apart from the rows' 0..R-1
    assert js["run"]["reference"]["mse_estimate"] > 0
    assert js["run"]["complete"] is True


@pytest.fixture(scope="module")
def mc_study(scene, tmp_path_factory):
    """The random sampler alone at spp 2 and 8 over 24 seeds (its own study: the shared one's 3
    seeds give a tolerance too wide to tell a rate)."""
    outdir = str(tmp_path_factory.mktemp("mc"))
    summary = st.run_study(scene, parse_sampler_specs("random"), [2, 8], 24, outdir, reference="auto",
                           reference_spp=512, plots=False)
    return summary, outdir


def test_random_rmse_halves_with_4x_spp(mc_study):
    # MC: RMSE(8) / RMSE(2) = 1/2 -- a reference-noise floor or per-seed correlation would break it.
    # Tolerance: 4 standard errors of the ratio, from the spread of the per-seed squared errors
    # (delta method: rel. SE of sqrt(m8 / m2) = 1/2 sqrt((se8 / m8)^2 + (se2 / m2)^2)).
    summary, outdir = mc_study
    per = {p["spp"]: p["rmse"] for p in summary["random:none"]["per_spp"]}
    rel = []
    for spp in (2, 8):
        mse = np.array([float(r["rmse"]) ** 2 for r in _rows(outdir)
                        if r["sampler"] == "random" and int(r["spp"]) == spp])
        assert len(mse) == 24
        rel.append(mse.std(ddof=1) / math.sqrt(len(mse)) / mse.mean())
    tolerance = 4.0 * 0.5 * math.hypot(*rel)
    assert tolerance < 0.5              # still tells 1/2 from 1 (no gain) and 1/4
    assert per[8] / per[2] == pytest.approx(0.5, rel=max(tolerance, 0.05))


def test_plots_and_crops(done_study):
    _, outdir, specs = done_study
    for name in ("error_vs_spp.png", "error_vs_seconds.png", "efficiency.png", "crops.png"):
        assert os.path.getsize(os.path.join(outdir, name)) > 5000
    crop = np.load(os.path.join(outdir, "crops", "random_none_spp8.npy"))
    assert crop.shape == (8, 8, 3)


def test_reference_reused_and_rows_kept(done_study, scene):
    summary, outdir, specs = done_study
    ref = os.path.join(outdir, "reference.exr")
    before = os.stat(ref).st_mtime_ns, _rows(outdir)
    calls = []
    real = st._render

    def counting(*a, **k):
        calls.append(a[2])           # _render(scene, series, spp, ...)
        return real(*a, **k)

    st._render = counting
    try:
        st.run_study(scene, specs, SPP + [16], SEEDS, outdir, reference="auto", reference_spp=512,
                               crop=(4, 4, 8, 8), plots=False)
    finally:
        st._render = real
    assert os.stat(ref).st_mtime_ns == before[0]
    rows = _rows(outdir)
    assert rows[:len(before[1])] == before[1]
    # warm-up (1 per sampler) + only the new spp = 16 renders
    assert sorted(calls) == sorted([1, 1] + [16] * (2 * SEEDS))
    assert len(rows) == 2 * 5 * SEEDS


def test_cancel_keeps_finished_rows_then_resume(scene, tmp_path):
    specs = parse_sampler_specs("random")
    ref_path = str(tmp_path / "ref.exr")
    ref = tracer.render(scene, sampler="sobol", randomize="owen", spp=64, seed=9)
    tracer.write_exr(ref_path, ref.image, ref.params)
    seen = []

    def cancel():
        return len(seen) >= 3

    def progress(done, total, text):
        seen.append(done)

    out = str(tmp_path / "run")
    summary = st.run_study(scene, specs, [1, 2, 4], 2, out, reference=ref_path, progress=progress, cancel=cancel,
                           plots=False)
    assert summary["run"]["complete"] is False
    first = _rows(out)
    assert 1 <= len(first) < 6
    summary = st.run_study(scene, specs, [1, 2, 4], 2, out, reference=ref_path, plots=False)
    assert summary["run"]["complete"] is True
    rows = _rows(out)
    assert len(rows) == 6 and rows[:len(first)] == first


def test_overhead_fraction_is_reported(done_study):
    summary, _, _ = done_study
    t = summary["run"]["timings"]
    assert t["render"] > 0 and summary["run"]["overhead_fraction"] == pytest.approx(t["overhead"] / t["render"])


def test_cli_study_and_errors(scene_file, tmp_path):
    out = tmp_path / "cli"
    ref = tmp_path / "ref.exr"
    scene = tracer.load_scene(scene_file)
    r = tracer.render(scene, sampler="sobol", randomize="owen", spp=32, seed=5)
    tracer.write_exr(str(ref), r.image, r.params)
    rc, stdout, stderr = run_cli(["study", scene_file, "--samplers", "random", "--spp", "1,2", "--seeds", "2",
                                  "--reference", str(ref), "-o", str(out), "-q", "--no-plots"])
    assert rc == 0, stderr
    assert "random:none" in stdout and len(_rows(str(out))) == 4
    bad = tmp_path / "small.exr"
    tracer.write_exr(str(bad), np.zeros((4, 4, 3), np.float32), r.params)
    cases = [
        (["--seeds", "0"], "--seeds must be >= 1, got 0"),
        (["--spp", "0"], "--spp: values must be >= 1, got 0"),
        (["--samplers", "nosuch"], "unknown sampler 'nosuch'"),
        (["--reference", str(tmp_path / "missing.exr")], "missing.exr: no such file"),
        (["--reference", str(bad)], "image is 4x4, the scene renders 16x16"),
        (["--reference", "cycles"], "--reference cycles needs a .blend SCENE"),
        (["--crop", "10,10,20,20"], "--crop 10,10,20,20 is outside the 16x16 image"),
    ]
    for k, (args, message) in enumerate(cases):
        base = {"--samplers": "random", "--spp": "1", "--seeds": "1", "--reference": str(ref)}
        base.update(dict(zip(args[::2], args[1::2])))
        argv = ["study", scene_file, "-o", str(tmp_path / f"e{k}"), "-q", "--no-plots"]
        for k, v in base.items():
            argv += [k, v]
        rc, _, stderr = run_cli(argv)
        lines = stderr.strip().splitlines()
        assert rc == 2 and len(lines) == 1 and message in lines[0], (args, stderr)
        assert not (tmp_path / f"e{k}" / "run.json").exists()          # a refused run leaves no state
    rc, _, stderr = run_cli(["study", str(tmp_path / "nope.json"), "--samplers", "random", "--spp", "1",
                             "--seeds", "1", "-o", str(tmp_path / "f")])
    assert rc == 2 and "nope.json" in stderr


def test_same_pattern_option_reaches_the_renderer(scene, tmp_path, monkeypatch):
    calls = []
    real = tracer.render

    def spy(*a, **k):
        calls.append(k.get("sampler_options"))
        return real(*a, **k)

    monkeypatch.setattr(tracer, "render", spy)
    specs = parse_sampler_specs("sobol:owen")
    summary = st.run_study(scene, specs, [1, 2], 1, str(tmp_path), reference="auto", reference_spp=16,
                           same_pattern=True, plots=False, warmup=False)
    assert summary["run"]["same_pattern"] is True
    # 4 decorrelated reference renders, then the study renders with one pattern for all pixels
    assert calls == [None] * st.REFERENCE_SPLITS + [{"decorrelate": False}] * 2
    with pytest.raises(ValueError, match="same_pattern: True -> False"):
        st.run_study(scene, specs, [1, 2], 1, str(tmp_path), reference="auto", reference_spp=16, plots=False)


def test_sigint_then_resume_keeps_rows(tmp_path):
    # A real interruption: Ctrl-C (SIGINT) to `python -m tracer study`, then a resumed run.
    import signal
    import subprocess
    import sys
    import time
    scene = st.small_scene(tracer.cornell_box(), 32)
    scene_path = str(tmp_path / "box32.json")
    tracer.save_scene(scene, scene_path)
    ref = tracer.render(scene, sampler="sobol", randomize="owen", spp=32, seed=1)
    ref_path = str(tmp_path / "ref.exr")
    tracer.write_exr(ref_path, ref.image, ref.params)
    out = tmp_path / "run"
    # far more work than the test waits for: it is interrupted after 3 rows
    argv = [sys.executable, "-m", "tracer", "study", scene_path, "--samplers", "random", "--spp", "1..4096",
            "--seeds", "8", "--reference", ref_path, "-o", str(out), "--no-plots"]
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None:
        if (out / "results.csv").exists() and sum(1 for _ in open(out / "results.csv")) - 1 >= 3:
            break
        time.sleep(0.05)
    assert proc.poll() is None, proc.communicate()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    rows = _rows(str(out))
    assert 3 <= len(rows) < 13 * 8
    js = json.loads((out / "summary.json").read_text())
    assert js["run"]["complete"] is False and js["run"]["rows"] == len(rows)
    assert not [p for p in os.listdir(out) if p.endswith(".tmp")]
    # resume the first spp values only (cheap): finished rows stay, the missing ones are added
    subset = [1, 2, 4]
    summary = st.run_study(scene, parse_sampler_specs("random"), subset, 8, str(out), reference=ref_path,
                           scene_path=scene_path, plots=False)
    assert summary["run"]["complete"] is True
    again = _rows(str(out))
    keys = {(r["spp"], r["seed"]) for r in rows} | {(str(p), str(k)) for p in subset for k in range(8)}
    assert len(again) == len(keys) and again[:len(rows)] == rows


def _study_rows_without_timing(outdir):
    # seconds and samples_per_s are measured times; every other column is a computed value
    return [{k: v for k, v in r.items() if k not in ("seconds", "samples_per_s")} for r in _rows(outdir)]


def test_sigint_during_the_auto_reference_keeps_its_finished_splits(tmp_path):
    # Ctrl-C (a real SIGINT) while `study --reference auto` renders its reference, again and again:
    # every run keeps the splits it finished, the next run continues them, and the rows of the
    # interrupted-and-resumed study equal those of an uninterrupted one bit for bit.
    import signal
    import subprocess
    import sys
    import time
    scene = st.small_scene(tracer.cornell_box(), 32)
    scene_path = str(tmp_path / "box32.json")
    tracer.save_scene(scene, scene_path)
    out = tmp_path / "run"
    splits = out / "reference_splits"
    argv = [sys.executable, "-m", "tracer", "study", scene_path, "--samplers", "random,sobol:owen", "--spp", "1,2",
            "--seeds", "2", "--reference", "auto", "--reference-spp", "128", "-o", str(out), "--no-plots", "-q"]
    kept, codes = [], []
    for attempt in range(st.REFERENCE_SPLITS + 2):
        before = len(list(splits.glob("split*.npz"))) if splits.exists() else 0
        proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        deadline = time.time() + 120
        while time.time() < deadline and proc.poll() is None:
            now = len(list(splits.glob("split*.npz"))) if splits.exists() else 0
            if now > before:
                proc.send_signal(signal.SIGINT)          # one more split is on disk: interrupt at once
                break
            time.sleep(0.005)
        _, err = proc.communicate(timeout=120)
        codes.append(proc.returncode)
        if proc.returncode == 0:
            break
        assert proc.returncode == 130, err
        assert not (out / "results.csv").exists() or not _rows(str(out))   # still inside the reference
        kept.append(len(list(splits.glob("split*.npz"))))
        assert not [p for p in os.listdir(splits) if p.endswith(".tmp")]
    # each interrupted run kept more finished splits than the one before; the last run completed
    assert codes[-1] == 0 and 130 in codes, codes
    assert kept == sorted(set(kept)) and all(0 < k <= st.REFERENCE_SPLITS for k in kept), kept
    assert (out / "reference.exr").exists() and not splits.exists()
    # the same study without interruption, in another folder: same reference, same rows
    whole = tmp_path / "whole"
    st.run_study(tracer.load_scene(scene_path), parse_sampler_specs("random,sobol:owen"), [1, 2], 2, str(whole),
                 reference="auto", reference_spp=128, scene_path=scene_path, plots=False)
    a, _ = tracer.read_exr(str(out / "reference.exr"))
    b, _ = tracer.read_exr(str(whole / "reference.exr"))
    assert np.array_equal(a, b)
    ra = sorted(_study_rows_without_timing(str(out)), key=lambda r: (r["sampler"], r["spp"], r["seed"]))
    rb = sorted(_study_rows_without_timing(str(whole)), key=lambda r: (r["sampler"], r["spp"], r["seed"]))
    assert len(ra) == 8 and ra == rb


def test_rows_are_scored_against_the_stored_reference(scene, tmp_path):
    # A fresh run and a run that reuses DIR/reference.exr score against the same float32 image:
    # the errors are those of image_errors against the file, to the last bit.
    specs = parse_sampler_specs("random")
    out = str(tmp_path / "a")
    st.run_study(scene, specs, [2], 1, out, reference="auto", reference_spp=64, plots=False)
    ref, _ = tracer.read_exr(os.path.join(out, "reference.exr"))
    res = tracer.render(scene, sampler="random", randomize="none", spp=2, seed=0, integrator="nee", outline_samples=1)
    want = image_errors(np.asarray(res.image, np.float64), np.asarray(ref, np.float64)[..., :3])
    row = _rows(out)[0]
    assert float(row["rmse"]) == want["rmse"] and float(row["bias"]) == want["bias"]
    assert float(row["relmse"]) == want["relmse"]
