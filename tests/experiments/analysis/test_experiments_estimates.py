"""Per-pixel error estimators against theory on integrands with known mean and
variance, and the renderer's moments against the definitions."""
import math

import numpy as np
import pytest

import tracer
from tracer.experiments.common import sources
from tracer_scenes import furnace_scene, small_light_scene
from tracer.experiments.analysis.error_estimates import (coverage, error_spectrum, half_split_variance, iid_variance,
                                                         neighbour_correlation, radial_error_spectrum,
                                                         replicate_variance, replicate_variance_loo, t_quantile)

C = 1.0
D = 2
SIGMA2 = (1 + C * C / 12) ** D - 1          # Var of f(x) = prod_j (1 + C (x_j - 1/2)); its integral is 1


def _f(x):
    return np.prod(1 + C * (x - 0.5), axis=-1)


def _runs(spec, n, seeds, first=0):
    """(seeds, n) function values, one randomization per seed."""
    return np.stack([_f(sources.points(spec, n, D, seed=first + s)) for s in range(seeds)])


def _estimates(vals):
    n = vals.shape[1]
    mean = vals.mean(axis=1)
    return mean, iid_variance(mean, (vals * vals).sum(axis=1), n), \
        half_split_variance(mean, vals[:, :n // 2].mean(axis=1), n)


def test_iid_and_half_split_are_unbiased_for_independent_samples():
    n, m = 32, 1500
    mean, iid, half = _estimates(_runs(sources.resolve("random"), n, m))
    truth = SIGMA2 / n
    for est in (iid, half):
        se = est.std(ddof=1) / math.sqrt(m)
        assert abs(est.mean() - truth) < 4 * se
    # The variance of the means themselves, around the known integral.
    mse = np.mean((mean - 1.0) ** 2)
    assert abs(mse - truth) < 4 * np.std((mean - 1) ** 2, ddof=1) / math.sqrt(m)


def test_half_split_with_odd_n_is_unbiased_for_independent_samples():
    rng = np.random.default_rng(2)
    n, m = 7, 20000
    vals = _f(rng.random((m, n, D)))
    mean = vals.mean(axis=1)
    est = half_split_variance(mean, vals[:, :3].mean(axis=1), n)
    assert abs(est.mean() - SIGMA2 / n) < 4 * est.std(ddof=1) / math.sqrt(m)


@pytest.mark.parametrize("name,rnd", [("random", None), ("sobol", "owen"), ("halton", "owen"), ("pmj02", None),
                                      ("lattice", "cranley-patterson"), ("latin-hypercube", None)])
def test_replicate_estimator_is_unbiased_for_randomized_samplers(name, rnd):
    spec = sources.resolve(name, rnd)
    n, groups, r = 64, 40, 8
    truth_runs = _runs(spec, n, groups * r, first=0).mean(axis=1)
    sq = (truth_runs - 1.0) ** 2                       # known integral: unbiased for the variance
    reps = _runs(spec, n, groups * r, first=10000).mean(axis=1).reshape(groups, r)
    est = replicate_variance(reps)                     # one estimate per group of R replicates
    se = math.hypot(sq.std(ddof=1) / math.sqrt(sq.size), est.std(ddof=1) / math.sqrt(groups))
    assert abs(est.mean() - sq.mean()) < 4 * se


def test_iid_formula_overestimates_a_scrambled_net_and_halves_are_conservative():
    n, m = 256, 60
    mean, iid, half = _estimates(_runs(sources.resolve("sobol", "owen"), n, m))
    true_var = np.mean((mean - 1.0) ** 2)
    assert iid.mean() > 50 * true_var                  # s^2/n assumes independence
    assert half.mean() > true_var                      # each half is a net of n/2 points: larger error


def test_coverage_of_nominal_intervals():
    n, m = 64, 2000
    mean, iid, _ = _estimates(_runs(sources.resolve("random"), n, m))
    cov = coverage(mean, iid, 1.0, level=0.95, dof=n - 1)
    assert 0.935 < cov < 0.965                          # +- 3 SE of a binomial with p = 0.95
    # Leave-one-out replicate intervals (t_{R-2}) for a scrambled net.
    r = 8
    reps = _runs(sources.resolve("sobol", "owen"), n, 200 * r, first=500).mean(axis=1).reshape(200, r)
    loo = np.concatenate([replicate_variance_loo(g) for g in reps])
    cov = coverage(reps.ravel(), loo, 1.0, level=0.95, dof=r - 2)
    assert 0.93 < cov < 0.97


def test_leave_one_out_variance_matches_its_definition():
    x = np.random.default_rng(0).random((5, 3))
    loo = replicate_variance_loo(x)
    for r in range(5):
        assert np.allclose(loo[r], np.var(np.delete(x, r, axis=0), axis=0, ddof=1))
    assert t_quantile(0.95, math.inf) == pytest.approx(1.959964, abs=1e-5)


def test_render_moments_are_the_sums_of_the_samples():
    # moments=True: sum, sum_sq and the half mean from the same samples as the image,
    # checked against renders of j = 1..6 samples (sample j = j * mean_j - (j - 1) * mean_{j-1}).
    scene = small_light_scene(size=4)
    res = tracer.render(scene, sampler="random", spp=6, seed=3, moments=True, integrator="nee")
    plain = tracer.render(scene, sampler="random", spp=6, seed=3, integrator="nee")
    assert np.array_equal(res.image, plain.image)
    sums = [np.zeros(res.image.shape)]
    for j in range(1, 7):
        sums.append(tracer.render(scene, sampler="random", spp=j, seed=3, integrator="nee",
                                  moments=True).moments["sum"])
    samples = np.diff(np.stack(sums), axis=0)
    assert np.allclose(res.moments["sum"], samples.sum(axis=0), rtol=1e-12)
    assert np.allclose(res.moments["sum_sq"], (samples ** 2).sum(axis=0), rtol=1e-12)
    assert res.moments["half_spp"] == 3
    assert np.allclose(res.moments["half"], samples[:3].mean(axis=0), rtol=1e-12)


def test_study_writes_estimates_calibrated_for_random_on_an_exact_reference(tmp_path):
    # Furnace: radiance emission / (1 - albedo) = 2 everywhere, so the reference is exact.
    from tracer.experiments.studies import study as st
    scene = furnace_scene(albedo=0.5, emission=1.0, size=8)
    ref = str(tmp_path / "ref.exr")
    tracer.write_exr(ref, np.full((8, 8, 3), 2.0, np.float32), {})
    specs = [sources.resolve("random"), sources.resolve("sobol", "owen")]
    st.run_study(scene, specs, [8, 16], 4, str(tmp_path / "out"), reference=ref, plots=True)
    import csv
    import json
    rows = list(csv.DictReader(open(tmp_path / "out" / "estimates.csv")))
    assert len(rows) == 2 * 2 * 4
    cal = json.load(open(tmp_path / "out" / "estimates.json"))["calibration"]
    for spp in ("8", "16"):
        e = cal["random:none"][spp]
        # 64 pixels x 3 channels x 4 seeds: the iid and replicate estimates agree with the truth.
        assert 0.7 < e["iid_ratio"] < 1.4 and 0.6 < e["replicate_ratio"] < 1.6
    for name in ("calibration.png", "error_spectra.png", "error_estimates.png"):
        assert (tmp_path / "out" / name).stat().st_size > 1000


def test_error_spectrum_of_white_noise_is_flat_and_uncorrelated():
    rng = np.random.default_rng(4)
    e = rng.normal(size=(16, 32, 32))
    f, p = radial_error_spectrum(error_spectrum(e))
    assert abs(np.nanmean(p) - 1.0) < 0.05             # E |DFT|^2 / N = sigma^2 = 1
    cx, cy = neighbour_correlation(e)
    assert abs(cx) < 0.03 and abs(cy) < 0.03
    # A horizontal difference filter makes blue noise: correlation -1/2 along x, power low at DC.
    blue = e[:, :, 1:] - e[:, :, :-1]
    cx, _ = neighbour_correlation(blue)
    assert cx == pytest.approx(-0.5, abs=0.03)


def test_pixel_forensics_reports_the_pixels_samples_and_replicates():
    from tracer.experiments.analysis.pixel_forensics import pixel_forensics, summary_lines
    scene = small_light_scene(size=4)
    rep = pixel_forensics(scene, (1, 2), replicates=3, sampler="sobol", randomize="owen", spp=8, seed=2,
                          integrator="nee")
    pts = tracer.points("sobol", 8, 2, seed=2, randomize="owen", pixel=(1, 2), width=4, height=4)
    assert np.array_equal(rep["recorded"][:, :2], pts)
    vals = [tracer.render(scene, sampler="sobol", randomize="owen", spp=8, seed=2 + r,
                          integrator="nee").image[2, 1] for r in range(3)]
    assert np.allclose(rep["variance"]["replicate"], np.var(np.array(vals, float), axis=0, ddof=1), rtol=1e-4)
    assert rep["indices"] == list(range(8)) and rep["seed"] == 2
    assert summary_lines(rep)[0].startswith("pixel 1,2")
    with pytest.raises(ValueError, match="outside"):
        pixel_forensics(scene, (4, 0), spp=2)


def test_estimates_keep_each_renders_own_seed_when_one_is_missing(tmp_path):
    # A render's estimate row must describe that render: its true MSE equals the
    # squared RMSE of the results.csv row of the same (sampler, spp, seed), also
    # when another seed's estimate file is missing (an interrupted older study).
    import csv
    import os
    from tracer.experiments.studies import study as st
    scene = furnace_scene(albedo=0.5, emission=1.0, size=8)
    ref = str(tmp_path / "ref.exr")
    tracer.write_exr(ref, np.full((8, 8, 3), 2.0, np.float32), {})
    out = tmp_path / "out"
    specs = [sources.resolve("random")]
    st.run_study(scene, specs, [4], 4, str(out), reference=ref, plots=False)
    os.remove(out / "estimates" / "random_none_spp4_seed0.npz")
    st.run_study(scene, specs, [4], 4, str(out), reference=ref, plots=False)       # resume: nothing to render
    results = {int(r["seed"]): float(r["rmse"]) for r in csv.DictReader(open(out / "results.csv"))}
    rows = list(csv.DictReader(open(out / "estimates.csv")))
    assert sorted(int(r["seed"]) for r in rows) == [1, 2, 3]
    for r in rows:
        # estimates.csv keeps 6 significant digits (error_estimates writes "{:.6g}"): a relative
        # rounding error up to 5e-6; another seed's value differs by far more.
        assert float(r["true_mse"]) == pytest.approx(results[int(r["seed"])] ** 2, rel=1e-5), r
