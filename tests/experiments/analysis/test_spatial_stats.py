"""Spatial statistics against closed forms, scipy and brute force (tracer.experiments.analysis.spatial_stats).

Closed forms used (unit torus, lambda = n, g = rho_2 / n^2):
* n independent uniform points: g = (n - 1) / n at every r;
* a jittered m x m grid (one uniform point per cell): the displacement of two points of cells
  o apart is o / m plus the difference of two uniforms in a cell (a tent), and the tents of all
  offsets sum to 1, so g(h) = 1 - L(m h_x) L(m h_y), L(t) = max(0, 1 - |t|); its expected
  periodogram is 1 - sinc^2(pi k_x / m) sinc^2(pi k_y / m) at every k != 0;
* an m x m grid: nearest neighbours 1/m apart; a staggered lattice of m_x points per row and m_y
  rows: min(1/m_x, sqrt(1/(4 m_x^2) + 1/m_y^2)), psi_6 = (2 + 4 cos 6 alpha) / 6.
"""
import math

import numpy as np
import pytest
from scipy import integrate
from scipy.spatial import cKDTree

from tracer.experiments.analysis import spatial_stats as ss
from tracer.experiments.common.specs import parse_sampler_spec


def _grid(m):
    g = (np.arange(m) + 0.5) / m
    return np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)


def _staggered(mx, my):
    rows = []
    for j in range(my):
        x = (np.arange(mx) + 0.5 * (j % 2)) / mx
        rows.append(np.stack([x, np.full(mx, (j + 0.5) / my)], -1))
    return np.concatenate(rows)


def _jittered(m, rng):
    return (_grid(m) - 0.5 / m) + rng.random((m * m, 2)) / m


def _tent(t):
    return np.maximum(0.0, 1.0 - np.abs(t))


@pytest.mark.parametrize("n,k", [(40, 1), (500, 1), (3000, 1), (3000, 6), (7, 6)])
def test_nearest_neighbours_equal_scipy_periodic_kdtree(n, k):
    pts = np.random.default_rng(n + k).random((n, 2))
    d, idx = ss.nearest_neighbours(pts, k)
    ref_d, ref_i = cKDTree(pts, boxsize=1.0).query(pts, k + 1)
    assert np.allclose(d, ref_d[:, 1:], rtol=0, atol=1e-15)
    assert np.array_equal(idx, ref_i[:, 1:])
    md = ss.min_distances(pts)
    dm = math.sqrt(2 / (math.sqrt(3) * n))
    assert md["min_distance"] == pytest.approx(ref_d[:, 1].min() / dm, rel=1e-13)
    assert md["avg_min_distance"] == pytest.approx(ref_d[:, 1].mean() / dm, rel=1e-13)


def test_clustered_points_fall_back_to_brute_force():
    # Most points in one corner: cells far from it are empty, neighbours lie beyond the 5x5 block.
    rng = np.random.default_rng(5)
    pts = np.concatenate([rng.random((990, 2)) * 0.02, rng.random((10, 2))])
    d, _ = ss.nearest_neighbours(pts, 3)
    ref, _ = cKDTree(pts, boxsize=1.0).query(pts, 4)
    assert np.allclose(d, ref[:, 1:], rtol=0, atol=1e-15)


def test_grid_min_distance_is_one_over_sqrt_n():
    m = 32
    md = ss.min_distances(_grid(m))
    assert md["min_distance_raw"] == pytest.approx(1 / m, rel=1e-12)
    assert md["avg_min_distance_raw"] == pytest.approx(1 / m, rel=1e-12)
    assert md["min_distance"] == pytest.approx(math.sqrt(math.sqrt(3) / 2), rel=1e-12)   # 0.93060...
    assert md["min_distance"] == pytest.approx(0.930605, abs=1e-6)


def test_staggered_lattice_is_hexagonal_packing_to_its_aspect_error():
    mx, my = 26, 30                     # my / mx = 1.1538 ~ 2 / sqrt(3) = 1.1547
    pts = _staggered(mx, my)
    n = mx * my
    exact = min(1 / mx, math.sqrt(1 / (4 * mx * mx) + 1 / (my * my))) / math.sqrt(2 / (math.sqrt(3) * n))
    md = ss.min_distances(pts)
    assert md["min_distance"] == pytest.approx(exact, rel=1e-12)
    assert md["min_distance"] == pytest.approx(1.0, abs=1e-3)
    alpha = math.atan2(1 / my, 1 / (2 * mx))
    psi = ss.bond_orientational_order(pts, 6)
    assert psi["global"] == pytest.approx((2 + 4 * math.cos(6 * alpha)) / 6, abs=1e-12)
    assert psi["local"] == pytest.approx((2 + 4 * math.cos(6 * alpha)) / 6, abs=1e-12)
    assert psi["global"] > 0.999


def test_bond_order_of_a_square_grid():
    pts = _grid(16)
    # Four neighbours at 0, 90, 180, 270 degrees: sum of exp(6 i theta) = 1 - 1 + 1 - 1 = 0; psi_4 = 1.
    assert ss.bond_orientational_order(pts, 6, neighbours=4)["global"] == pytest.approx(0.0, abs=1e-12)
    assert ss.bond_orientational_order(pts, 4)["global"] == pytest.approx(1.0, abs=1e-12)
    rot = (pts @ np.array([[0.0, 1.0], [-1.0, 0.0]])) % 1.0          # a rotation by 90 degrees keeps psi_4
    assert ss.bond_orientational_order(rot, 4)["global"] == pytest.approx(1.0, abs=1e-12)


def _realizations(make, r, radii, sigma):
    return np.array([ss.pair_correlation(make(i), radii, sigma) for i in range(r)])


def test_pcf_of_independent_points_is_n_minus_one_over_n():
    n, r = 256, 24
    rng = np.random.default_rng(1)
    radii = ss.default_radii(n)
    g = _realizations(lambda i: rng.random((n, 2)), r, radii, None)
    mean, se = g.mean(0), g.std(0, ddof=1) / math.sqrt(r)
    assert np.all(np.abs(mean - (n - 1) / n) < 4 * se + 1e-12)
    beyond = radii > 2 * 0.25 * math.sqrt(2 / (math.sqrt(3) * n))
    assert abs(mean[beyond].mean() - 1) < 0.02


def _kernel(t, sigma):
    return np.exp(-(t / sigma) ** 2) / (math.sqrt(math.pi) * sigma)


def test_pcf_of_jittered_grid_matches_its_closed_form():
    m, r = 16, 30
    n = m * m
    sigma = 0.25 * math.sqrt(2 / (math.sqrt(3) * n))
    radii = np.linspace(0.2, 2.5, 24) / m
    rng = np.random.default_rng(2)
    g = _realizations(lambda i: _jittered(m, rng), r, radii, sigma)
    mean, se = g.mean(0), g.std(0, ddof=1) / math.sqrt(r)
    # E g_hat(r) = 1 - int L(m h_x) L(m h_y) k(r - |h|) dh / int_{R^2} k(r - |h|) dh; the second integral
    # by quad, the first by a midpoint rule on [-1/m, 1/m]^2 (400^2 cells, error ~1e-5).
    u = (np.arange(400) + 0.5) / 400 * 2 / m - 1 / m
    hx, hy = np.meshgrid(u, u, indexing="ij")
    cell = (2 / m / 400) ** 2
    w = _tent(m * hx) * _tent(m * hy)
    h = np.hypot(hx, hy)
    expected = []
    for rad in radii:
        area = 2 * math.pi * integrate.quad(lambda s: _kernel(rad - s, sigma) * s, 0, rad + 10 * sigma)[0]
        expected.append(1 - (w * _kernel(rad - h, sigma)).sum() * cell / area)
    expected = np.array(expected)
    assert np.all(np.abs(mean - expected) < 4 * se + 1e-4), np.max(np.abs(mean - expected) / se)
    assert expected[0] < 0.5 and expected[-1] == pytest.approx(1.0, abs=1e-6)   # a hole, then exactly 1


def test_rdf_of_jittered_grid_and_of_independent_points():
    m, r = 16, 30
    n = m * m
    edges = np.linspace(0, 3 / m, 13)
    rng = np.random.default_rng(3)
    jit = np.array([ss.radial_distribution(_jittered(m, rng), edges) for _ in range(r)])
    ran = np.array([ss.radial_distribution(rng.random((n, 2)), edges) for _ in range(r)])
    # Expected RDF of the jittered grid: 1 - (mean of L(m h_x) L(m h_y) over the annulus), by a
    # midpoint rule; exactly 1 beyond sqrt(2)/m.
    u = (np.arange(600) + 0.5) / 600 * 2 / m - 1 / m
    hx, hy = np.meshgrid(u, u, indexing="ij")
    w = _tent(m * hx) * _tent(m * hy)
    h = np.hypot(hx, hy)
    cell = (2 / m / 600) ** 2
    for b in range(len(edges) - 1):
        a0, a1 = edges[b], edges[b + 1]
        inside = (h >= a0) & (h < a1)
        want = 1 - (w * inside).sum() * cell / (math.pi * (a1 * a1 - a0 * a0))
        se = jit[:, b].std(ddof=1) / math.sqrt(r)
        assert abs(jit[:, b].mean() - want) < 4 * se + 2e-3, (b, jit[:, b].mean(), want, se)
        if a0 >= math.sqrt(2) / m:
            assert want == 1.0
        se = ran[:, b].std(ddof=1) / math.sqrt(r)
        assert abs(ran[:, b].mean() - (n - 1) / n) < 4 * se
    assert jit[:, 0].max() < 0.5                           # two jittered points rarely share a tiny annulus


def test_effective_nyquist_and_oscillation_definitions():
    f = np.array([1.0, 2.0, 3.0, 4.0])
    assert ss.effective_nyquist([0.01, 0.05, 0.2, 1.0], f) == (2.0, True)
    assert ss.effective_nyquist([0.5, 0.05, 0.2, 1.0], f) == (0.0, True)
    assert ss.effective_nyquist([0.01, 0.02, 0.03, 0.04], f) == (4.0, False)
    assert ss.oscillation([0.01, 0.05, 0.2, 1.0], f, 2.0) == pytest.approx(np.var([0.2, 1.0]))
    assert math.isnan(ss.oscillation([0.01, 0.02], f[:2], 2.0))


def test_effective_nyquist_of_jitter_equals_its_closed_form_and_random_is_zero():
    n, m, kmax = 1024, 32, 20
    res = ss.spatial_statistics(parse_sampler_spec("stratified:jitter"), (0, 1), n, 40, 0, kmax=kmax)
    k = np.arange(-kmax, kmax + 1)
    kx, ky = np.meshgrid(k, k, indexing="ij")
    expected = 1 - np.sinc(kx / m) ** 2 * np.sinc(ky / m) ** 2          # np.sinc(x) = sin(pi x) / (pi x)
    rho = np.hypot(kx, ky)
    nu = None
    for b in range(1, kmax):
        ring = (rho >= b - 0.5) & (rho < b + 0.5)
        if expected[ring].mean() >= 0.1:
            nu = b - 1
            break
    assert nu == 5                                                          # 0.080 at |k| = 5, 0.116 at 6
    assert res.scalars["effective_nyquist"]["mean"] * math.sqrt(n) == pytest.approx(nu)
    rand = ss.spatial_statistics(parse_sampler_spec("random"), (0, 1), n, 10, 0, kmax=kmax)
    assert rand.scalars["effective_nyquist"]["mean"] == 0.0
    # Jitter: min distance far above independent points' (their minimum ~ 1/(n sqrt(pi)) ~ 0.016 d_max).
    assert rand.scalars["avg_min_distance"]["mean"] == pytest.approx(0.5 / math.sqrt(n) / res.d_max, rel=0.05)
    a, b = res.scalars["avg_min_distance"], rand.scalars["avg_min_distance"]
    assert a["mean"] - b["mean"] > 4 * math.hypot(a["se"], b["se"])
    assert res.realizations == 40 and res.info["effective_nyquist_reached"]


def test_deterministic_sampler_gives_one_realization():
    res = ss.spatial_statistics("sobol:none", (0, 1), 256, 5, 0, kmax=16)
    assert res.realizations == 1
    # An unrandomized (0, 8, 2)-net: one point set, no two points coincide.
    assert res.scalars["min_distance"]["mean"] > 0
    out = res.to_json()
    assert out["realizations"] == 1 and out["torus"] is True and len(out["pcf"]["mean"]) == len(res.r)


@pytest.mark.parametrize("call,message", [
    (lambda: ss.min_distances(np.zeros((1, 2))), "at least 2 points"),
    (lambda: ss.min_distances(np.zeros((4, 3))), "shape (n, 2)"),
    (lambda: ss.min_distances(np.array([[0.1, np.nan], [0.2, 0.3]])), "NaN"),
    (lambda: ss.pair_correlation(np.random.rand(8, 2), [0.1, 0.6]), "(0, 1/2]"),
    (lambda: ss.pair_correlation(np.random.rand(8, 2), [0.1], sigma=0), "sigma"),
    (lambda: ss.radial_distribution(np.random.rand(8, 2), [0.2, 0.1]), "edges"),
    (lambda: ss.nearest_neighbours(np.random.rand(8, 2), 8), "k must be in [1, 7]"),
    (lambda: ss.effective_nyquist([0.1, 0.2], [2.0, 1.0]), "freqs"),
    (lambda: ss.spatial_statistics("random", (0, 0), 64, 2), "--dims"),
    (lambda: ss.spatial_statistics("random", (0, 1), 1, 2), "-n must be in [2, 262144]"),
    (lambda: ss.spatial_statistics("random", (0, 1), 64, 0), "--realizations must be in [1, 10000]"),
    (lambda: ss.spatial_statistics("random", (0, 1), 64, 2, sigma=float("nan")), "--sigma"),
    (lambda: ss.spatial_statistics("sobol", (0, 5000), 64, 2), "at most 1024 dimensions"),
    (lambda: ss.spatial_statistics("oa-bose", (0, 1), 10, 2), "-n 10: "),
])
def test_bad_input_is_one_clear_error(call, message):
    with pytest.raises(ValueError) as exc:
        call()
    assert message in str(exc.value) and "\n" not in str(exc.value)
