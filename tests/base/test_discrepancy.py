"""Discrepancy measures: scipy agreement, closed forms, anchors, exact star discrepancy."""
import numpy as np
import pytest
from scipy.stats import qmc

from tracer.base.discrepancies import (LowerBound, discrepancy, star_discrepancy_2d, star_discrepancy_brute_force,
                                       star_discrepancy_lower_bound)


def _vdc(i):
    r, f = 0.0, 0.5
    while i:
        r += f * (i & 1)
        i >>= 1
        f /= 2
    return r


def _hammersley(n):
    return np.array([[i / n, _vdc(i)] for i in range(n)])


@pytest.mark.parametrize("method", ["L2-star", "CD", "WD", "MD"])
def test_agrees_with_scipy(method):
    rng = np.random.default_rng(42)
    for d in range(2, 9):
        for n in (1, 7, 64, 512):
            x = rng.random((n, d))
            assert abs(discrepancy(x, method) - qmc.discrepancy(x, method=method)) <= 1e-12


def test_l2_star_warnock_closed_form_1d():
    for n in (1, 2, 10, 100, 1000):
        x = (2 * np.arange(1, n + 1) - 1) / (2 * n)
        t = discrepancy(x[:, None], "L2-star")
        assert abs(t - 1 / (np.sqrt(12) * n)) <= 1e-9 * (1 / (np.sqrt(12) * n))


def test_anchor_values():
    design = (np.array([[1, 3], [2, 6], [3, 2], [4, 5], [5, 1], [6, 4]]) - 0.5) / 6
    assert abs(discrepancy(design, "CD") - 0.008142039609053464) < 1e-15
    assert abs(discrepancy(design, "L2-star") - 0.06833606212558091) < 1e-15
    h = _hammersley(16)
    assert abs(discrepancy(h, "L2-star") - 0.06929083896187715) < 1e-15
    assert abs(discrepancy(h, "CD") - 0.004312939114040626) < 1e-15


def test_star_discrepancy_1d_van_der_corput():
    want = {1: 1.0, 2: 0.5, 3: 0.5, 7: 0.25, 8: 0.125, 100: 0.023125}
    for n, d in want.items():
        assert abs(discrepancy(np.array([_vdc(i) for i in range(n)]), "star") - d) < 1e-15


def test_star_discrepancy_2d_hammersley():
    for n, d in {4: 0.5, 8: 0.3125, 16: 0.171875, 64: 0.0537109375}.items():
        assert discrepancy(_hammersley(n), "star") == d


def test_star_discrepancy_2d_equals_brute_force():
    rng = np.random.default_rng(7)
    for t in range(200):
        n = int(rng.integers(1, 65))
        x = rng.random((n, 2))
        if t % 3 == 0:                      # ties and points on the grid
            x = np.floor(x * 8) / 8
        assert abs(star_discrepancy_2d(x) - star_discrepancy_brute_force(x)) <= 1e-12


def test_star_discrepancy_above_2d_is_a_labelled_lower_bound():
    # The bound maximises the local discrepancy over candidate corners drawn from
    # the grid of point coordinates and 1 (plus every point's own corner); the
    # exact D* is attained on that grid (brute force).  For 12 points in 3-D the
    # grid has 13^3 = 2197 corners and the 20000 random candidates miss a given
    # corner with probability (1 - 1/2197)^20000 = 1.1e-4 (6 points in 4-D: 7^4
    # corners, 2.4e-4), so the bound must *equal* the exact value (it can never
    # exceed it: every candidate is a real box).
    rng = np.random.default_rng(3)
    for d, n in ((3, 12), (4, 6), (3, 12), (3, 12), (4, 6)):
        x = rng.random((n, d))
        lb = discrepancy(x, "star")
        assert isinstance(lb, LowerBound) and lb.is_lower_bound
        assert abs(lb - star_discrepancy_brute_force(x)) <= 1e-15
    assert not isinstance(discrepancy(rng.random((12, 2)), "star"), LowerBound)
    # larger sets (grid 31^3 = 29791 corners, half of them drawn): never above
    # the exact value
    for _ in range(2):
        x = rng.random((30, 3))
        assert star_discrepancy_lower_bound(x) <= star_discrepancy_brute_force(x) + 1e-15


def test_star_discrepancy_lower_bound_single_point_closed_form():
    # One point x in [0,1)^d: the largest open box missing it has volume max_k x_k
    # (all sides 1 but one cut at x_k), the smallest closed box holding it is
    # [0, x] of volume prod x_k, so D* = max(max_k x_k, 1 - prod_k x_k).
    rng = np.random.default_rng(11)
    for d in (3, 5, 8):
        for _ in range(5):
            x = rng.random(d)
            want = max(x.max(), 1 - np.prod(x))
            assert abs(discrepancy(x[None, :], "star") - want) <= 1e-15


def test_star_discrepancy_lower_bound_equals_exact_2d():
    # The same candidate search in 2-D, against the exact O(N^2) sweep: 30 points
    # give a 31^2 = 961-corner grid, all drawn (miss probability e^-20 each).
    rng = np.random.default_rng(5)
    for _ in range(5):
        x = rng.random((30, 2))
        assert abs(star_discrepancy_lower_bound(x) - star_discrepancy_2d(x)) <= 1e-15


@pytest.mark.parametrize("pts,msg", [
    (np.array([[0.5, 1.5]]), "unit hypercube"),
    (np.array([[0.5, -0.1]]), "unit hypercube"),
    (np.array([[np.nan, 0.5]]), "NaN"),
    (np.zeros((0, 2)), "shape"),
])
def test_rejects_bad_points(pts, msg):
    with pytest.raises(ValueError, match=msg):
        discrepancy(pts, "CD")


def test_rejects_unknown_method():
    with pytest.raises(ValueError, match="unknown discrepancy method 'L3'; valid: L2-star, CD, WD, MD, star"):
        discrepancy(np.full((3, 2), 0.5), "L3")


def test_qmc_beats_random_in_discrepancy():
    from tracer.sampling import points
    s = discrepancy(points("sobol", 1024, 2, randomize="owen", seed=1), "star")
    r = discrepancy(points("random", 1024, 2, seed=1), "star")
    assert s < 0.01 < r


def test_wrap_around_discrepancy_at_its_float_limit_and_refused_beyond():
    """WD^2 of 4 points in the most dimensions float64 can hold equals the formula evaluated with
    60-digit decimals (Hickernell 1998: -(4/3)^d + n^-2 sum_ij prod_k (3/2 - |t| + t^2), t = x_ik -
    x_jk); one dimension more is one clear error (before: OverflowError from fsum)."""
    from decimal import Decimal, getcontext
    from tracer.base.discrepancies import max_dimensions
    getcontext().prec = 60
    n = 4
    d = max_dimensions("WD", n)
    x = np.random.default_rng(3).random((n, d))
    total = Decimal(0)
    for i in range(n):
        for j in range(n):
            p = Decimal(1)
            for k in range(d):
                t = abs(Decimal(x[i, k]) - Decimal(x[j, k]))
                p *= Decimal(3) / 2 - t + t * t
            total += p
    want = -(Decimal(4) / 3) ** d + total / n ** 2
    got = discrepancy(x, "WD")
    assert abs(Decimal(got) - want) <= abs(want) * Decimal("1e-9"), (got, want)
    with pytest.raises(ValueError, match=rf"discrepancy WD in d = {d + 1} dimensions: .* beyond d = {d}"):
        discrepancy(np.random.default_rng(3).random((n, d + 1)), "WD")
    for method in ("CD", "MD"):
        m = max_dimensions(method, n)
        assert np.isfinite(discrepancy(np.random.default_rng(4).random((n, m)), method))
        with pytest.raises(ValueError, match=rf"discrepancy {method} in d = {m + 1} dimensions"):
            discrepancy(np.random.default_rng(4).random((n, m + 1)), method)
