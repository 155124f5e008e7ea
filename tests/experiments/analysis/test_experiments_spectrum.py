"""Point-set spectra against exact values and theory (tracer.experiments.analysis.spectrum)."""
import math

import numpy as np
import pytest

from tracer.experiments.common import sources
from tracer.experiments.analysis.spectrum import periodogram, power_spectrum, radial_profile, sampler_spectrum


def _direct(points, kx, ky):
    # The definition, one frequency at a time.
    s = np.exp(-2j * np.pi * (kx * points[:, 0] + ky * points[:, 1])).sum()
    return abs(s) ** 2 / len(points)


def test_periodogram_matches_the_definition():
    pts = np.random.default_rng(3).random((37, 2))
    p = periodogram(pts, 6)
    for kx, ky in [(0, 0), (1, 0), (-3, 5), (6, -6), (2, 2)]:
        assert p[kx + 6, ky + 6] == pytest.approx(_direct(pts, kx, ky), rel=1e-10, abs=1e-12)
    assert p[6, 6] == pytest.approx(37.0)


def test_regular_grid_is_a_dirac_comb_at_multiples_of_sqrt_n():
    m = 8                       # n = 64 points at cell centres: P = n on the lattice m Z^2, 0 elsewhere
    g = (np.arange(m) + 0.5) / m
    pts = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    kmax = 20
    p = periodogram(pts, kmax)
    k = np.arange(-kmax, kmax + 1)
    on = (k[:, None] % m == 0) & (k[None, :] % m == 0)
    assert np.allclose(p[on], m * m, rtol=1e-9)
    assert np.max(p[~on]) < 1e-18


def test_independent_uniform_points_have_expected_power_one():
    rng = np.random.default_rng(11)
    r, n, kmax = 12, 256, 12
    sets = [rng.random((n, 2)) for _ in range(r)]
    mean, count = power_spectrum(sets, kmax)
    assert count == r
    k = np.arange(-kmax, kmax + 1)
    nz = ~((k[:, None] == 0) & (k[None, :] == 0))
    vals = mean[nz]
    # Each P(k) is ~exponential(1): the grid mean has SE about 1/sqrt(R * #k/2) (P(k) = P(-k)).
    se = 1.0 / math.sqrt(r * vals.size / 2)
    assert abs(vals.mean() - 1.0) < 4 * se
    rad = radial_profile(mean)
    ok = rad["count"] >= 8
    se_ring = 1.0 / np.sqrt(r * rad["count"][ok] / 2)
    assert np.all(np.abs(rad["power"][ok] - 1.0) < 5 * se_ring)
    assert mean[kmax, kmax] == pytest.approx(n)


def test_unrandomized_sobol_net_has_zero_power_on_the_axes():
    # A (0, m, 2)-net in base 2: each 1-D projection is {0, 1/N, ..., (N-1)/N}, so
    # P(k, 0) = P(0, k) = 0 for 0 < |k| < N; P(N, 0) = N.
    n = 256
    spec = sources.resolve("sobol", "none")
    res = sampler_spectrum(spec, (0, 1), n, 1, kmax=n)
    p, c = res.power, n
    axis = np.r_[p[c + 1:c + n, c], p[c, c + 1:c + n], p[1:c, c]]
    assert np.max(axis) < 1e-12
    assert p[c + n, c] == pytest.approx(n, rel=1e-9)
    # ... and not a zero region elsewhere: off-axis power is of order one.
    assert p[c + 3, c + 5] > 1e-3 or p[c + 5, c + 3] > 1e-3


def test_owen_scrambled_net_axis_power_follows_stratified_theory():
    # One point uniform in each 1/N stratum: E P(k, 0) = 1 - sinc^2(pi k / N).
    n, r = 64, 40
    spec = sources.resolve("sobol", "owen")
    res = sampler_spectrum(spec, (0, 1), n, r, kmax=n)
    c = n
    ks = np.arange(1, n)
    measured = 0.5 * (res.power[c + ks, c] + res.power[c, c + ks])
    x = np.pi * ks / n
    theory = 1 - (np.sin(x) / x) ** 2
    # Average over k blocks; a periodogram value has SD about its mean.
    for lo, hi in ((1, 16), (16, 40), (40, 63)):
        sel = slice(lo - 1, hi - 1)
        se = theory[sel].mean() / math.sqrt(2 * r * (hi - lo))
        assert abs(measured[sel].mean() - theory[sel].mean()) < 5 * se + 1e-3
    assert measured[:4].mean() < 0.05          # the dark axis near DC


def test_white_noise_anisotropy_background():
    rng = np.random.default_rng(5)
    sets = [rng.random((128, 2)) for _ in range(10)]
    mean, _ = power_spectrum(sets, 24)
    a = radial_profile(mean)["anisotropy_db"][5:]
    assert abs(np.nanmean(a) - (-10.0)) < 1.0        # -10 log10(R) dB


def test_bad_input_is_one_clear_error():
    with pytest.raises(ValueError, match="shape"):
        periodogram(np.zeros((4, 3)), 4)
    with pytest.raises(ValueError, match="kmax"):
        periodogram(np.zeros((4, 2)), 0)
    with pytest.raises(ValueError, match="NaN"):
        periodogram(np.array([[np.nan, 0.0]]), 2)


def test_cli_spectrum_files_and_errors(tmp_path):
    import csv
    import json
    from cli_runner import run_cli
    out = tmp_path / "spec"
    rc, so, se = run_cli(["spectrum", "sobol:owen", "--dims", "0,1", "-n", "64", "--realizations", "3",
                          "--kmax", "16", "-o", str(out)])
    assert rc == 0, se
    for name in ("spectrum.npz", "radial.csv", "spectrum.json", "spectrum.png"):
        assert (out / name).stat().st_size > 0
    rows = list(csv.DictReader(open(out / "radial.csv")))
    assert [float(r["frequency"]) for r in rows[:3]] == [1.0, 2.0, 3.0]
    assert float(rows[0]["frequency_normalized"]) == pytest.approx(1 / 8)
    info = json.load(open(out / "spectrum.json"))
    assert info["realizations"] == 3 and info["white_noise_anisotropy_db"] == pytest.approx(-10 * math.log10(3))
    z = np.load(out / "spectrum.npz")
    assert z["power"].shape == (33, 33) and z["power"][16, 16] == pytest.approx(64)
    for argv, text in ((["spectrum", "sobol", "--dims", "0,0", "-n", "8", "-o", str(out)], "--dims"),
                       (["spectrum", "sobol", "-n", "0", "-o", str(out)], "-n"),
                       (["spectrum", "nosuch", "-n", "8", "-o", str(out)], "nosuch"),
                       (["spectrum", "sobol", "-n", "8", "--pixel", "1,1", "-o", str(out)], "--scene"),
                       (["spectrum", "sobol", "-n", "8", "--kmax", "5000", "-o", str(out)], "kmax")):
        rc, so, se = run_cli(argv)
        assert rc == 2 and text in se and "Traceback" not in se
