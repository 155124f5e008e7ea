"""``python -m tracer bench time-to-error``: the fit, the tables, the reference cache, and one tiny
real Cycles vs tracer (vs Mitsuba 3, when installed) run on the bundled Cornell box .blend.

Statistics of the agreement tests: for two independent renders a, b of an unbiased estimator
and a reference r of the same scene, E[(a - r)(b - r)] = bias^2 + Var(r) per pixel (the render
noises cancel in expectation), so the pixel mean of (a - r)(b - r) minus the reference's own MSE
(estimated from the spread of its independent splits) is zero within its standard error unless
the two renderers disagree.  Timings are printed, never asserted.
"""
import csv
import importlib.util
import json
import math
import os

import numpy as np
import pytest

from cli_runner import run_cli

from tracer.experiments.peers import time_to_error as tte

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
BLEND = os.path.join(ROOT, "sample_scenes", "cornell.blend")
HAS_BPY = importlib.util.find_spec("bpy") is not None


def _one_line(rc, err):
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


# ------------------------------------------------------------------ the fit
def test_loglog_fit_recovers_a_power_law():
    t = np.array([0.5, 2.0, 8.0])
    rmse = 0.3 * t ** -0.8
    fit = tte.fit_time_to_error(t, rmse, 0.05, "loglog")
    assert fit["slope"] == pytest.approx(-0.8, abs=1e-12)
    assert fit["seconds"] == pytest.approx((0.3 / 0.05) ** (1 / 0.8), rel=1e-10)


def test_sqrt_fit_is_the_monte_carlo_rate_through_the_geometric_mean():
    t = np.array([1.0, 4.0, 16.0])
    rmse = 0.3 * t ** -0.8                      # not a -1/2 law: a = exp(mean(log rmse + log t / 2))
    a = math.exp(math.log(0.3) - 0.3 * math.log(4.0))      # mean(log t) = log 4
    fit = tte.fit_time_to_error(t, rmse, 0.01, "sqrt")
    assert fit["slope"] == -0.5
    assert fit["seconds"] == pytest.approx((a / 0.01) ** 2, rel=1e-10)


def test_fit_of_an_error_that_does_not_fall_never_reaches_the_target():
    assert tte.fit_time_to_error([1.0, 2.0], [0.1, 0.1], 0.05, "loglog")["seconds"] == math.inf


def test_fit_table_time_to_cycles_error_and_ratio_closed_form():
    # Cycles: rmse = 0.1 spp^-1/2 at 100 spp/s; ours: rmse = 0.12 spp^-1/2 at 300 spp/s.
    # Target = Cycles at 256 spp = 0.1/16; ours reaches it at spp = (0.12 * 16 / 0.1)^2 = 368.64,
    # i.e. 368.64 / 300 s; Cycles' own 256 spp take 2.56 s: ratio 0.48.
    rows = []
    for spp in (64, 256, 1024):
        for renderer, c, rate in (("cycles", 0.1, 100.0), ("sampling-lab", 0.12, 300.0)):
            rows.append({"renderer": renderer, "sampler": "x", "spp": spp, "seconds": spp / rate,
                         "rmse": c / math.sqrt(spp), "rmse_sqrt_s": c / math.sqrt(rate)})
    for kind in ("loglog", "sqrt"):
        fits = {f["renderer"]: f for f in tte.fit_table(rows, target_spp=256, kind=kind)}
        assert fits["cycles"]["target_rmse"] == pytest.approx(0.1 / 16)
        assert fits["cycles"]["ratio_to_cycles"] == pytest.approx(1.0, rel=1e-9)
        assert fits["sampling-lab"]["seconds_to_target"] == pytest.approx(368.64 / 300, rel=1e-9)
        assert fits["sampling-lab"]["ratio_to_cycles"] == pytest.approx(0.48, rel=1e-9)
        # Fitted time over the longest run (1024 / 300 s): well inside the measurements.
        assert fits["sampling-lab"]["extrapolation"] == pytest.approx(368.64 / 1024, rel=1e-9)


def test_a_flattening_error_is_reported_as_not_reached():
    # A peer whose error stops falling (its image differs from the reference): rmse
    # 0.0095, 0.0086, 0.0083 at 10, 30, 135 s never meets Cycles' 256-spp 0.1/16 within
    # 4x its longest run; the fit's time is still written to the CSV.
    rows = [{"renderer": "cycles", "sampler": "x", "spp": spp, "seconds": spp / 100.0,
             "rmse": 0.1 / math.sqrt(spp), "rmse_sqrt_s": 0.01} for spp in (64, 256, 1024)]
    rows += [{"renderer": "peer", "sampler": "y", "spp": spp, "seconds": t, "rmse": e, "rmse_sqrt_s": 0.03}
             for spp, t, e in ((64, 10.0, 0.0095), (256, 30.0, 0.0086), (1024, 135.0, 0.0083))]
    fits = {f["renderer"]: f for f in tte.fit_table(rows, target_spp=256, kind="loglog")}
    assert fits["peer"]["extrapolation"] > tte.EXTRAPOLATION_LIMIT
    lines = []
    reference = {"mse_estimate": 1e-8, "spp": 8192, "rendered": False, "path": "ref.exr"}
    tte._print_report({"settings": {"target_spp": 256, "fit_description": "d"}, "fits": list(fits.values()),
                       "reference": reference, "table": [], "notes": []}, lines.append)
    peer = [ln for ln in lines if ln.startswith("peer")]
    assert len(peer) == 1 and "not reached" in peer[0]
    assert any(ln.startswith("cycles") and "ratio to Cycles'" in ln for ln in lines)
    # the plot's legend says the same (no ratio of an extrapolation tens of thousands of runs long)
    assert tte.plot_label("peer y", fits["peer"]) == "peer y: not reached"
    assert tte.plot_label("cycles x", fits["cycles"]) == "cycles x: 1.00x Cycles' time"


# --------------------------------------------------------------- bad input
@pytest.mark.parametrize("argv, message", [
    (["--samplers", "sobol:owen,nosuch"], "nosuch"),
    (["--spp", "64,abc"], "--spp: cannot read 'abc'"),
    (["--spp", "64,256", "--target-spp", "128"], "--target-spp 128 is not in --spp 64,256"),
    (["--blend", "/no/such/scene.blend"], "--blend /no/such/scene.blend: no such file"),
    (["--fit", "cubic"], "--fit"),
    (["--outline-samples", "0"], "--outline-samples"),
    (["--outline-samples", "8,5000"], "--outline-samples must be in [1, 4096], got 5000"),
])
def test_bad_input_is_one_line_and_exit_2(tmp_path, argv, message):
    rc, out, err = run_cli(["bench", "time-to-error", "-o", str(tmp_path / "o"), *argv])
    assert message in _one_line(rc, err)
    assert not (tmp_path / "o").exists()          # refused before anything was written


def test_bench_cornell_spp_must_be_one_integer():
    rc, _, err = run_cli(["bench", "--spp", "1,2", "--no-cycles"])
    assert "--spp: expected one integer" in _one_line(rc, err)


# ------------------------------------------------------- a tiny real run
def _cross(a, b, r):
    """Pixel mean of (a - r)(b - r) and its standard error."""
    q = ((a - r) * (b - r)).ravel()
    return q.mean(), q.std(ddof=1) / math.sqrt(q.size)


def _run(tmp_path, name, *extra):
    argv = ["bench", "time-to-error", "--resolution", "16", "--spp", "4,16", "--target-spp", "16",
            "--reference-spp", "256", "--reference-cache", str(tmp_path / "cache"), "--repeats", "1",
            "--samplers", "random", "--mitsuba", "off", "--threads", "2", "-o", str(tmp_path / name), *extra]
    rc, out, err = run_cli(argv)
    assert rc == 0, err
    with open(tmp_path / name / "summary.json") as fh:
        return out, json.load(fh)


@pytest.mark.skipif(not HAS_BPY, reason="needs the bpy module (Cycles)")
def test_tiny_cycles_vs_tracer_run_tables_cache_and_agreement(tmp_path):
    import tracer
    out, summary = _run(tmp_path, "a")
    print(out)
    folder = tmp_path / "a"
    with open(folder / "time_to_error.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    for col in ("renderer", "sampler", "spp", "seconds", "rmse", "rmse_sqrt_s"):
        assert col in rows[0]
    assert {(r["renderer"], r["sampler"], r["spp"]) for r in rows} == {
        ("cycles", "tabulated-sobol", "4"), ("cycles", "tabulated-sobol", "16"),
        ("sampling-lab", "random:none", "4"), ("sampling-lab", "random:none", "16")}
    for r in rows:
        assert float(r["rmse_sqrt_s"]) == pytest.approx(float(r["rmse"]) * math.sqrt(float(r["seconds"])))
    with open(folder / "time_to_error_fit.csv", newline="") as fh:
        fits = {r["renderer"]: r for r in csv.DictReader(fh)}
    assert set(fits) == {"cycles", "sampling-lab"}
    assert {"seconds_to_target", "ratio_to_cycles", "target_rmse", "fit"} <= set(fits["cycles"])
    assert (folder / "time_to_error.png").stat().st_size > 0
    ref_info = summary["reference"]
    assert ref_info["rendered"] is True
    ref_path = ref_info["path"]
    assert "16x16_b16_spp256" in os.path.basename(ref_path)

    # The same parameters again: the cached reference is reused, not rendered again; our
    # renderer now twice, with and without the outline pixels' extra positions.
    mtime = os.stat(ref_path).st_mtime_ns
    out2, summary2 = _run(tmp_path, "b", "--outline-samples", "1,8")
    assert summary2["reference"]["rendered"] is False
    with open(tmp_path / "b" / "time_to_error.csv", newline="") as fh:
        assert {r["sampler"] for r in csv.DictReader(fh) if r["renderer"] == "sampling-lab"} == {
            "random:none outline=1", "random:none outline=8"}
    assert "reference: reusing" in out2 or summary2["reference"]["path"] == ref_path
    assert os.stat(ref_path).st_mtime_ns == mtime

    ref, header = tracer.read_exr(ref_path)
    ref = np.asarray(ref, np.float64)
    scene = tracer.load_scene(str(folder / "scene" / "scene.json"))
    from tracer.experiments.studies.study import small_scene
    scene = small_scene(scene, 16, 16)

    def ours(sampler, spp, seed):
        return np.asarray(tracer.render(scene, sampler=sampler, spp=spp, seed=seed, integrator="nee",
                                        max_depth=17).image, np.float64)
    with open(folder / "runs.csv", newline="") as fh:
        row = [r for r in csv.DictReader(fh) if r["renderer"] == "sampling-lab" and r["spp"] == "16"][0]
    # the bench scored exactly this render (seed 0, max depth = bounces + 1) against this reference
    assert float(row["rmse"]) == pytest.approx(math.sqrt(np.mean((ours("random", 16, 0) - ref) ** 2)), rel=1e-6)
    # Two independent Owen-scrambled Sobol' renders of the bench's export agree with the Cycles
    # reference: the cross statistic (module doc), and per channel the image means.
    a, b = ours("sobol", 256, 1), ours("sobol", 256, 2)
    d = ((a + b) / 2 - ref).reshape(-1, 3)
    assert np.all(np.abs(d.mean(0)) <= 4 * d.std(0, ddof=1) / math.sqrt(d.shape[0]))
    m, se = _cross(a, b, ref)
    ref_mse = float(header["mse_estimate"])
    se_ref = ref_mse * math.sqrt(2.0 / (tte.REFERENCE_SPLITS - 1) / ref.size)   # chi^2_3 per value, a guide
    print(f"mean (a-r)(b-r) = {m:.3e} +- {se:.1e}; reference MSE {ref_mse:.3e} +- {se_ref:.1e}")
    assert abs(m - ref_mse) <= 4 * math.hypot(se, se_ref)


@pytest.mark.skipif(not HAS_BPY or importlib.util.find_spec("mitsuba") is None,
                    reason="needs bpy (Cycles) and mitsuba (the optional bench extra)")
def test_mitsuba_peer_agrees_with_the_cycles_reference(tmp_path):
    """The Mitsuba conversion (camera half turn, two-sided diffuse, emitter facing, units) renders
    the same image as Cycles within noise: scalar_rgb, independent sampler, two seeds."""
    import tracer
    from tracer.experiments.peers.cycles import PeerServer, cycles_server, export_blend_scene
    scene_json = export_blend_scene(BLEND, str(tmp_path / "scene"))
    with cycles_server(BLEND, width=16, height=16, bounces=16, threads=2) as cyc:
        params = tte.reference_params("test", 16, 16, 16, 256, cyc.info["blender"])
        ref, info = tte.cycles_reference_image(cyc, str(tmp_path / "cache"), BLEND, params, log=lambda s: None)
    argv = [os.sys.executable, "-m", "tracer.experiments.peers.mitsuba_peer", scene_json, "--serve", "--variant",
            "scalar_rgb", "--bounces", "16", "--width", "16", "--height", "16", "--threads", "2"]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([ROOT, os.environ.get("PYTHONPATH", "")]))
    with PeerServer(argv, "Mitsuba scalar_rgb", env=env) as mts:
        imgs = []
        for seed in (0, 1):
            mts.render(64, seed, str(tmp_path / f"m{seed}.exr"))
            imgs.append(np.asarray(tracer.read_exr(str(tmp_path / f"m{seed}.exr"))[0], np.float64))
    m, se = _cross(imgs[0], imgs[1], ref)
    ref_mse = info["mse_estimate"]
    se_ref = ref_mse * math.sqrt(2.0 / (tte.REFERENCE_SPLITS - 1) / ref.size)
    print(f"mitsuba: mean (a-r)(b-r) = {m:.3e} +- {se:.1e}; reference MSE {ref_mse:.3e} +- {se_ref:.1e}")
    assert abs(m - ref_mse) <= 4 * math.hypot(se, se_ref)
    # and per channel the image means agree within their noise (units, emitter side)
    d = (imgs[0] + imgs[1]) / 2 - ref
    assert np.all(np.abs(d.reshape(-1, 3).mean(0)) <= 4 * d.reshape(-1, 3).std(0, ddof=1) / math.sqrt(256))


# ------------------------------------------------------ study --reference cycles
@pytest.mark.skipif(not HAS_BPY, reason="needs the bpy module (Cycles)")
def test_study_with_cycles_reference_gets_cycles_own_curve(tmp_path):
    out = tmp_path / "study"
    rc, _, err = run_cli(["study", BLEND, "--samplers", "random", "--spp", "4,16", "--seeds", "2", "--reference",
                          "cycles", "--reference-spp", "64", "--resolution", "16", "--integrator", "nee",
                          "--max-depth", "5", "-o", str(out), "-q"])
    assert rc == 0, err
    with open(out / "results.csv", newline="") as fh:
        assert len(list(csv.DictReader(fh))) == 4            # our rows: unchanged
    with open(out / "cycles.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert sorted((int(r["spp"]), int(r["seed"])) for r in rows) == [(4, 0), (4, 1), (16, 0), (16, 1)]
    with open(out / "summary.json") as fh:
        peers = json.load(fh)["peers"]
    (label, entry), = peers.items()
    assert label.startswith("cycles:")
    per = {p["spp"]: p["rmse"] for p in entry["per_spp"]}
    for spp in (4, 16):
        mse = [float(r["rmse"]) ** 2 for r in rows if int(r["spp"]) == spp]
        assert per[spp] == pytest.approx(math.sqrt(sum(mse) / len(mse)), rel=1e-9)
    # 4x the samples: at the Monte Carlo rate Cycles' MSE against the 64-spp reference would fall by
    # (1/4 + 1/64) / (1/16 + 1/64) = 3.4 (the reference's own noise included); its QMC pattern falls
    # faster (about 15x seen), never slower than about 2x (2 x 768 values per spp)
    assert (per[4] / per[16]) ** 2 > 2.0
    assert (out / "error_vs_seconds.png").stat().st_size > 0


# ------------------------------------------------------------ server protocol
_FAKE_SERVER = r'''
import json, sys
print("some log line", flush=True)
print("\x1b[31mWARN coloured\n\x1b[0m@@sampling-lab " + json.dumps({"ready": True}), flush=True)
for line in sys.stdin:
    if not line.strip():
        break
    job = json.loads(line)
    if job["spp"] < 0:
        print("error: negative spp", file=sys.stderr)
        sys.exit(2)
    print("@@sampling-lab " + json.dumps({"seconds": 0.5, "spp": job["spp"] * 2}), flush=True)
'''


def test_peer_server_protocol_log_noise_and_a_dying_server(tmp_path):
    from tracer.experiments.peers.cycles import PeerServer
    script = tmp_path / "fake.py"
    script.write_text(_FAKE_SERVER)
    with PeerServer([os.sys.executable, str(script)], "fake") as srv:
        assert srv.info == {"ready": True}            # found behind the escape code of a coloured log line
        assert srv.render(3, 0, "x.exr")["spp"] == 6
        with pytest.raises(ValueError, match="fake failed: error: negative spp"):
            srv.render(-1, 0, "x.exr")
