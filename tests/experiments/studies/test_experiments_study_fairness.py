"""A study measures the sampler (issue 26): rows independent of the other samplers and their
order, interleaved renders, every bad (sampler, spp) refused before anything is written,
provenance with a command line that reproduces the rows, honest fits and ratios to a baseline."""
import csv
import json
import math
import os
import shlex

import numpy as np
import pytest
from cli_runner import run_cli

import tracer
from tracer.experiments.studies import study as st
from tracer.experiments.studies.runner import add_baseline_ratios, series_summary
from tracer.experiments.common.specs import parse_sampler_specs

TIMING = ("seconds", "samples_per_s", "worker")


@pytest.fixture(scope="module")
def scene():
    return st.small_scene(tracer.cornell_box(), 12)


def _rows(outdir):
    with open(os.path.join(outdir, "results.csv"), newline="") as fh:
        return list(csv.DictReader(fh))


def _keyed(outdir):
    return {(r["sampler"], r["randomize"], r["spp"], r["seed"]): {k: v for k, v in r.items() if k not in TIMING}
            for r in _rows(outdir)}


def test_rows_do_not_depend_on_the_other_samplers_or_their_order(scene, tmp_path):
    a = str(tmp_path / "a")
    b = str(tmp_path / "b")
    st.run_study(scene, parse_sampler_specs("random,sobol:owen"), [1, 4], 2, a, reference_spp=32, plots=False)
    st.run_study(scene, parse_sampler_specs("halton:owen,sobol:owen,pmj02,random"), [4, 1], 2, b,
                 reference_spp=32, plots=False)
    ra, rb = _keyed(a), _keyed(b)
    assert len(ra) == 8 and len(rb) == 16
    for key, row in ra.items():
        assert rb[key] == row, key                  # every column but the timings, bit for bit
    ia, _ = tracer.read_exr(os.path.join(a, "reference.exr"))
    ib, _ = tracer.read_exr(os.path.join(b, "reference.exr"))
    assert np.array_equal(ia, ib)


def test_render_order_is_interleaved_and_rotated():
    series = st.plan_series(parse_sampler_specs("random,halton:owen,sobol:owen"), [1])
    order = st.render_order(series, [1, 2], 2)
    assert len(order) == 12 and len(set(order)) == 12
    rounds = [order[i:i + 3] for i in range(0, 12, 3)]
    for r, items in enumerate(rounds):
        assert len({(spp, seed) for _, spp, seed in items}) == 1           # one (spp, seed) per round
        assert [s.label for s, _, _ in items] == [series[(r + i) % 3].label for i in range(3)]


def test_renders_run_in_the_interleaved_order(scene, tmp_path, monkeypatch):
    calls = []
    real = st._render

    def spy(scene_, series, spp, seed, *a, **k):
        calls.append((series.label, spp, seed))
        return real(scene_, series, spp, seed, *a, **k)

    monkeypatch.setattr(st, "_render", spy)
    ref = str(tmp_path / "ref.exr")
    r = tracer.render(scene, spp=8)
    tracer.write_exr(ref, r.image, r.params)
    specs = parse_sampler_specs("random,sobol:owen")
    st.run_study(scene, specs, [1, 2], 2, str(tmp_path / "o"), reference=ref, plots=False, warmup=False)
    want = [(s.label, spp, seed) for s, spp, seed in st.render_order(st.plan_series(specs, [1]), [1, 2], 2)]
    assert calls == want
    assert calls[0][0] != calls[2][0]               # the second round starts with the other sampler


def test_every_bad_sampler_spp_pair_is_named_before_anything_is_written(tmp_path):
    out = tmp_path / "s"
    rc, _, err = run_cli(["study", "cornell", "--samplers", "random,oa-bose,sobol:owen", "--spp", "1..64",
                          "--seeds", "1", "-o", str(out), "-q"])
    lines = err.strip().splitlines()
    assert rc == 2 and len(lines) == 1, err
    # oa-bose needs n = q^2 (q a prime power): 1, 2, 8, 32 fail; 4, 16, 64 work
    assert "oa-bose:correlated-multi-jitter cannot take spp 1, 2, 8, 32 (" in lines[0]
    assert "random" not in lines[0].split("--spp:")[1].split("oa-bose")[0]
    assert not out.exists()
    rc, _, err = run_cli(["integrate", "--integrand", "disk", "--dims", "2", "--samplers", "oa-bose,pmj02",
                          "--n", "16,32,100000", "--randomizations", "2", "-o", str(tmp_path / "i"), "-q"])
    lines = err.strip().splitlines()
    assert rc == 2 and len(lines) == 1, err
    assert "oa-bose:correlated-multi-jitter cannot take n 32, 100000" in lines[0]
    assert "pmj02:digit-shift cannot take n 100000" in lines[0]
    assert not (tmp_path / "i").exists()


@pytest.mark.parametrize("args,message", [
    (["--crop-spp", "3"], "--crop-spp 3 is not one of the --spp values 1, 2"),
    (["--target-rmse", "-1"], "--target-rmse must be a finite number > 0, got -1.0"),
    (["--target-rmse", "nan"], "--target-rmse must be a finite number > 0, got nan"),
    (["--reference-spp", "-1"], "--reference-spp must be in [1, 67108864], got -1"),
    (["--reference-spp", "0"], "--reference-spp must be in [1, 67108864], got 0"),
    (["--seeds", str(2 ** 70)], "--seeds must be an integer in [1, 65536]"),
    (["--max-depth", "-1"], "--max-depth must be in [0, 65536], got -1"),
    (["--threads", "0"], "--threads must be"),
    (["--mapping", "bogus"], "--mapping: unknown value 'bogus'"),
    (["--mapping", "global", "--samplers", "pmj02"], "mapping 'global' is not valid for sampler 'pmj02'"),
    (["--outline-samples", "1,5000"], "--outline-samples must be in [1, 4096], got 5000"),
    (["--baseline", "halton"], "--baseline 'halton' is not one of the study's curves: random:none"),
    (["--reference-sampler", "nosuch"], "unknown sampler 'nosuch'"),
])
def test_bad_arguments_are_refused_before_the_folder_is_written(tmp_path, args, message):
    out = tmp_path / "s"
    base = {"--samplers": "random", "--spp": "1,2", "--seeds": "1"}
    base.update(dict(zip(args[::2], args[1::2])))
    argv = ["study", "cornell", "-o", str(out), "-q", "--no-plots", "--resolution", "8"]
    for k, v in base.items():
        argv += [k, v]
    rc, _, err = run_cli(argv)
    lines = err.strip().splitlines()
    assert rc == 2 and len(lines) == 1 and message in lines[0], err
    assert not out.exists()


def test_provenance_and_the_command_that_reproduces_the_rows(tmp_path):
    out = tmp_path / "first"
    argv = ["study", "cornell", "--samplers", "random,halton:owen", "--spp", "1,2", "--seeds", "2",
            "--resolution", "10", "--reference-spp", "16", "-o", str(out), "-q", "--no-plots"]
    rc, _, err = run_cli(argv)
    assert rc == 0, err
    run = json.loads((out / "summary.json").read_text())["run"]
    prov = run["provenance"]
    assert prov["tracer_version"] == tracer.__version__
    assert prov["machine"]["cores"] == os.cpu_count() and prov["machine"]["cpu"]
    assert len(prov["machine"]["load_average_start"]) == 3 and len(prov["machine"]["load_average_end"]) == 3
    import subprocess
    head = subprocess.run(["git", "-C", os.path.dirname(os.path.dirname(tracer.__file__)), "rev-parse", "HEAD"],
                          capture_output=True, text=True)
    if head.returncode == 0:
        assert prov["git_commit"] == head.stdout.strip()
    ref = run["reference"]
    assert ref["sampler"] == "sobol:owen" and ref["spp"] == 16 and ref["mse_estimate"] > 0
    assert ref["render"]["integrator"] == "nee" and ref["outline_samples"] == 8    # render()'s default
    _, header = tracer.read_exr(str(out / "reference.exr"))
    assert header["tracer_version"] == tracer.__version__ and header["integrator"] == "nee"
    # the recorded command, run in another folder, gives the same rows
    cmd = shlex.split(run["command"])
    assert cmd[:4] == ["python", "-m", "tracer", "study"]
    again = tmp_path / "again"
    cmd = cmd[3:]
    cmd[cmd.index("-o") + 1] = str(again)
    for flag in ("--integrator", "--outline-samples", "--rr-threshold", "--mis", "--reference-sampler"):
        assert flag in cmd                           # every resolved setting is spelled out
    rc, _, err = run_cli(cmd + ["-q", "--no-plots"])
    assert rc == 0, err
    assert _keyed(str(out)) == _keyed(str(again))


def test_adding_a_sampler_keeps_the_reference_and_the_rows(scene, tmp_path):
    out = str(tmp_path / "o")
    st.run_study(scene, parse_sampler_specs("random,sobol:owen"), [1, 2], 1, out, reference_spp=32, plots=False)
    ref = os.path.join(out, "reference.exr")
    before, rows = os.stat(ref).st_mtime_ns, _keyed(out)
    st.run_study(scene, parse_sampler_specs("random,sobol:owen,halton:owen"), [1, 2, 4], 1, out, plots=False)
    assert os.stat(ref).st_mtime_ns == before                 # kept (its spp was not asked for again)
    after = _keyed(out)
    assert all(after[k] == v for k, v in rows.items()) and len(after) == 9
    with pytest.raises(ValueError, match="holds rows scored against another reference"):
        st.run_study(scene, parse_sampler_specs("random"), [1], 1, out, reference_spp=64, plots=False)
    with pytest.raises(ValueError, match=r"another reference \(sampler: 'sobol:owen' -> 'halton:owen'\)"):
        st.run_study(scene, parse_sampler_specs("random"), [1], 1, out, reference_sampler="halton:owen",
                     plots=False)


def test_fits_on_fewer_than_five_spp_values_are_flagged_and_ratios_follow_the_rows(scene, tmp_path):
    out = str(tmp_path / "o")
    rc, stdout, err = run_cli(["study", "cornell", "--samplers", "sobol:owen,random", "--spp", "1,2,4",
                               "--seeds", "2", "--resolution", "12", "--reference-spp", "32", "-o", out, "-q",
                               "--no-plots", "--baseline", "random"])
    assert rc == 0, err
    assert "warning: sobol:owen: slope fitted on 3 spp values (fewer than 5" in err
    js = json.loads(open(os.path.join(out, "summary.json")).read())
    assert [k for k in js if k != "run"] == ["sobol:owen", "random:none"]          # the user's order
    assert js["run"]["baseline"] == "random:none" and len(js["run"]["warnings"]) == 2
    assert js["sobol:owen"]["fit_warning"].startswith("sobol:owen: slope fitted on 3 spp values")
    mse = {}
    for r in _rows(out):
        mse.setdefault((r["sampler"], int(r["spp"])), []).append(float(r["rmse"]) ** 2)
    for p in js["sobol:owen"]["per_spp"]:
        want = np.mean(mse[("sobol", p["spp"])]) / np.mean(mse[("random", p["spp"])])
        assert p["mse_ratio"] == pytest.approx(want, rel=1e-12)
        lo, hi = p["mse_ratio_ci"]
        assert lo < p["mse_ratio"] < hi
    for p in js["random:none"]["per_spp"]:
        assert p["mse_ratio"] == 1 and p["efficiency_ratio"] == 1
    assert "(baseline)" in stdout and "MSE / baseline" in stdout
    rc, _, err = run_cli(["study", "cornell", "--samplers", "random", "--spp", "1..16", "--seeds", "1",
                          "--resolution", "8", "--reference-spp", "16", "-o", str(tmp_path / "five"), "-q",
                          "--no-plots"])
    assert rc == 0 and "warning" not in err, err


def test_ratio_intervals_cover_the_true_ratio_at_their_level():
    """Synthetic studies with known truth: two curves whose per-seed squared errors are
    MSE * chi2_k / k (k = 200: a mean over many pixels) and whose seconds are normal with a
    known mean.  Over 2000 studies of R = 6 seeds the 90 % intervals of the MSE ratio and of
    the efficiency ratio must cover the true ratios 90 % of the time (binomial SE 0.7 %;
    tolerance 4 SE)."""
    rng = np.random.default_rng(12345)
    level, R, trials = 0.9, 6, 2000
    truth = {"a": (4e-3, 2.0), "b": (1e-3, 3.0)}      # (MSE, seconds)
    mse_ratio = truth["b"][0] / truth["a"][0]
    eff_ratio = (truth["a"][0] * truth["a"][1]) / (truth["b"][0] * truth["b"][1])
    hits_mse = hits_eff = 0
    for _ in range(trials):
        rows = []
        for name, (m, sec) in truth.items():
            e2 = m * rng.chisquare(200, R) / 200
            secs = rng.normal(sec, 0.05 * sec, R)
            for r in range(R):
                rows.append({"sampler": name, "randomize": "none", "options": "", "outline_samples": 1, "spp": 4,
                             "seed": r, "seconds": secs[r], "rmse": math.sqrt(e2[r]), "bias": 0.0, "relmse": 0.0,
                             "samples_per_s": 1.0})
        agg = st.aggregate(rows, level, lambda row: row["sampler"])
        summary = series_summary(agg, xcol="spp", level=level, label=lambda row: row["label"],
                                 extra=("seconds_se", "replicates", "log_rmse_se"))
        add_baseline_ratios(summary, baseline="a", xcol="spp", level=level)
        p = summary["b"]["per_spp"][0]
        lo, hi = p["mse_ratio_ci"]
        hits_mse += lo <= mse_ratio <= hi
        lo, hi = p["efficiency_ratio_ci"]
        hits_eff += lo <= eff_ratio <= hi
    se = math.sqrt(level * (1 - level) / trials)
    assert abs(hits_mse / trials - level) < 4 * se, hits_mse / trials
    assert abs(hits_eff / trials - level) < 4 * se, hits_eff / trials


def _start_study(scene_path, out, *extra):
    import subprocess
    import sys
    argv = [sys.executable, "-m", "tracer", "study", scene_path, "--samplers", "random", "--spp", "1..4096",
            "--seeds", "4", "--reference-spp", "8", "-o", str(out), "--no-plots", "-q", *extra]
    return subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_rows(out, count, proc, timeout=180):
    import time
    deadline = time.time() + timeout
    while time.time() < deadline and proc.poll() is None:
        if (out / "results.csv").exists() and sum(1 for _ in open(out / "results.csv")) - 1 >= count:
            return
        time.sleep(0.02)
    raise AssertionError(proc.communicate())


def test_a_folder_in_use_is_refused_or_waited_for(tmp_path):
    """Two studies writing one folder lost rows (the last writer won); now the second is refused
    with one line naming the folder, or waits for the first with --wait."""
    import signal
    scene_path = str(tmp_path / "box.json")
    tracer.save_scene(st.small_scene(tracer.cornell_box(), 16), scene_path)
    out = tmp_path / "run"
    first = _start_study(scene_path, out)
    try:
        _wait_rows(out, 1, first)
        rc, _, err = run_cli(["study", scene_path, "--samplers", "sobol:owen", "--spp", "1", "--seeds", "1",
                              "--reference-spp", "8", "-o", str(out), "-q", "--no-plots"])
        lines = err.strip().splitlines()
        assert rc == 2 and len(lines) == 1 and f"{out} is in use by another study (pid {first.pid})" in lines[0]
        waiting = _start_study(scene_path, out, "--wait")
        import time
        time.sleep(1.0)
        assert waiting.poll() is None                   # blocked on the lock, not refused
        first.send_signal(signal.SIGINT)
        assert first.wait(timeout=120) == 130
        waiting.send_signal(signal.SIGINT)              # it got the folder and started rendering
        _, err = waiting.communicate(timeout=120)
        assert waiting.returncode == 130, err
    finally:
        for p in (first,):
            if p.poll() is None:
                p.kill()
    rows = _rows(str(out))
    assert len({(r["spp"], r["seed"]) for r in rows}) == len(rows)          # no row lost or doubled


def test_two_quick_interrupts_still_write_the_summary_and_stale_temporaries_go(tmp_path):
    import signal
    import time
    scene_path = str(tmp_path / "box.json")
    tracer.save_scene(st.small_scene(tracer.cornell_box(), 16), scene_path)
    out = tmp_path / "run"
    out.mkdir()
    (out / "estimates").mkdir()
    stale = [out / ".results.csv.k2x9q1ab.tmp", out / "estimates" / ".random_none_spp1_seed0.npz.0a1b2c3d.tmp"]
    for p in stale:
        p.write_bytes(b"half a file")
    proc = _start_study(scene_path, out)
    _wait_rows(out, 2, proc)
    assert not any(p.exists() for p in stale)          # removed once the folder was locked
    proc.send_signal(signal.SIGINT)
    time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    js = json.loads((out / "summary.json").read_text())
    assert js["run"]["complete"] is False and js["run"]["rows"] == len(_rows(str(out)))


def test_the_scene_is_stored_as_named_so_a_resume_from_another_folder_works(tmp_path, monkeypatch):
    """`study cornell` stored the keyword as an absolute path of the working directory, so a resume
    from another directory was refused as another experiment; the name as typed is stored now."""
    out = tmp_path / "run"
    argv = ["study", "cornell", "--samplers", "random", "--spp", "1", "--seeds", "1", "--resolution", "8",
            "--reference-spp", "8", "-o", str(out), "-q", "--no-plots"]
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    monkeypatch.chdir(tmp_path / "a")
    rc, _, err = run_cli(argv)
    assert rc == 0, err
    assert json.loads((out / "run.json").read_text())["fixed"]["scene"] == "cornell"
    monkeypatch.chdir(tmp_path / "b")
    rc, _, err = run_cli(argv[:argv.index("--seeds") + 1] + ["2"] + argv[argv.index("--seeds") + 2:])
    assert rc == 0, err
    assert len(_rows(str(out))) == 2
