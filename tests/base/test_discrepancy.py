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


def test_star_discrepancy_lower_bound_equals_brute_force_on_small_grids_and_is_labelled():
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
        lb = star_discrepancy_lower_bound(x)
        assert isinstance(lb, LowerBound) and lb.is_lower_bound and lb.label == "lower bound"
        assert "LowerBound" in repr(lb)
        assert abs(lb - star_discrepancy_brute_force(x)) <= 1e-15
        # discrepancy(..., "star") is exact on grids this small: a plain float
        exact = discrepancy(x, "star")
        assert not isinstance(exact, LowerBound) and abs(exact - star_discrepancy_brute_force(x)) <= 1e-15
    assert not isinstance(discrepancy(rng.random((12, 2)), "star"), LowerBound)
    # larger sets (grid 31^3 = 29791 corners, half of them drawn): never above
    # the exact value
    for _ in range(2):
        x = rng.random((30, 3))
        assert star_discrepancy_lower_bound(x) <= star_discrepancy_brute_force(x) + 1e-15
    # above the exact method's reach (5-D; a 3-D grid of 201^3 > 2^22 corners) "star" is a labelled bound
    for shape in ((6, 5), (200, 3)):
        x = rng.random(shape)
        lb = discrepancy(x, "star")
        assert isinstance(lb, LowerBound) and lb.is_lower_bound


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
    with pytest.raises(ValueError, match="unknown discrepancy method 'L3'; valid: L2-star, CD, WD, MD, SD, L2-unanchored, L2-periodic, star"):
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


# ---------------------------------------------------------------------------
# Issue 30, item 2: SD, unanchored, periodic, geometric, update, exact star.
# ---------------------------------------------------------------------------
from fractions import Fraction as Fr  # noqa: E402

H = Fr(1, 2)


def _simpson(f, a, b):
    # exact for polynomials of degree <= 3
    return (b - a) / 6 * (f(a) + 4 * f((a + b) / 2) + f(b))


def _integral(f, breaks=()):
    """Exact integral over [0, 1] of a function that is a polynomial of degree <= 3 between breaks."""
    pts = sorted({Fr(0), Fr(1), *(Fr(b) for b in breaks)})
    return sum(_simpson(f, lo, hi) for lo, hi in zip(pts, pts[1:]))


def _kernel_discrepancy_squared(k, pts):
    """D^2 = int int K - (2/n) sum_i int K(x_i, .) + n^-2 sum_ij K(x_i, x_j) for K = prod_k k,
    every integral taken exactly (Simpson on the pieces between 0, 1/2, x and 1, where the 1-D
    factors are quadratics), so the closed-form single and constant terms of the library are
    not used."""
    n, d = len(pts), len(pts[0])
    one = lambda x: _integral(lambda y: k(x, y), (x, H))          # noqa: E731  int_0^1 k(x, y) dy
    const = _integral(one, (H,)) ** d
    single = Fr(0)
    for p in pts:
        t = Fr(1)
        for xk in p:
            t *= one(xk)
        single += t
    pair = Fr(0)
    for p in pts:
        for q in pts:
            t = Fr(1)
            for a, b in zip(p, q):
                t *= k(a, b)
            pair += t
    return const - 2 * single / n + pair / n ** 2


_KERNELS = {
    "L2-star": lambda x, y: 1 - max(x, y),
    "CD": lambda x, y: 1 + abs(x - H) / 2 + abs(y - H) / 2 - abs(x - y) / 2,
    "WD": lambda x, y: Fr(3, 2) - abs(x - y) + (x - y) ** 2,
    "MD": lambda x, y: Fr(15, 8) - abs(x - H) / 4 - abs(y - H) / 4 - 3 * abs(x - y) / 4 + (x - y) ** 2 / 2,
    "SD": lambda x, y: 2 - 2 * abs(x - y),
    "L2-unanchored": lambda x, y: min(x, y) - x * y,
}
_ROOT = {"L2-star", "L2-unanchored"}


def _rational_sets():
    rng = np.random.default_rng(2024)
    for d in (1, 2, 3):
        for n in (1, 2, 3, 5, 8):
            den = int(rng.choice([7, 8, 16, 60]))
            num = rng.integers(0, den + 1, size=(n, d))
            yield [[Fr(int(v), den) for v in row] for row in num]


@pytest.mark.parametrize("method", sorted(_KERNELS))
def test_l2_discrepancies_equal_exact_rational_kernel_integrals(method):
    worst = 0.0
    for pts in _rational_sets():
        want = _kernel_discrepancy_squared(_KERNELS[method], pts)
        assert want >= 0
        got = discrepancy(np.array([[float(v) for v in p] for p in pts]), method)
        got2 = got * got if method in _ROOT else got
        err = abs(Fr(got2) - want)
        assert err <= Fr(1, 10 ** 12) * max(want, Fr(1, 10 ** 6)), (method, pts, got2, float(want))
        if want:
            worst = max(worst, float(err / want))
    assert worst < 1e-12


def _nested_box_integral(pts, lo_hi_grid):
    """Exact int over a_k <= b_k (k < d) of (#{x in [a, b)} / n - prod (b_k - a_k))^2 da db by
    nested Simpson on the cells of the coordinate grid: the count is constant while every a_k
    and b_k stays inside one open grid cell (it is taken at the cells' midpoints, not at the
    cell ends where it jumps), the integrand a polynomial of degree <= 2 in each variable, the
    inner integrals with a variable upper limit of degree <= 3."""
    n, d = len(pts), len(pts[0])

    def integrand(a, b, ca, cb):
        count = sum(all(ca[k] <= p[k] < cb[k] for k in range(d)) for p in pts)
        v = Fr(1)
        for k in range(d):
            v *= b[k] - a[k]
        return (Fr(count, n) - v) ** 2

    def level(k, a, b, ca, cb):
        if k == d:
            return integrand(a, b, ca, cb)
        grid = lo_hi_grid[k]
        total = Fr(0)
        for bi in range(len(grid) - 1):
            mb = (grid[bi] + grid[bi + 1]) / 2

            def over_b(bk):
                s = Fr(0)
                for ai in range(bi + 1):
                    lo, hi = grid[ai], min(grid[ai + 1], bk)
                    ma = (grid[ai] + grid[ai + 1]) / 2
                    s += _simpson(lambda ak: level(k + 1, a + [ak], b + [bk], ca + [ma], cb + [mb]), lo, hi)
                return s
            total += _simpson(over_b, grid[bi], grid[bi + 1])
        return total
    return level(0, [], [], [], [])


def test_unanchored_equals_its_defining_integral_over_all_boxes():
    """Morokoff and Caflisch's T_ext^2: the mean square local discrepancy over every box [a, b)
    (a_k <= b_k), by exact cell-wise integration of the definition (1-D and 2-D)."""
    rng = np.random.default_rng(9)
    for d, n in ((1, 1), (1, 3), (1, 8), (2, 1), (2, 3), (2, 4)):
        den = 8
        pts = [[Fr(int(v), den) for v in row] for row in rng.integers(0, den, size=(n, d))]
        grid = [sorted({Fr(0), Fr(1), *(p[k] for p in pts)}) for k in range(d)]
        want = _nested_box_integral(pts, grid)
        got = discrepancy(np.array([[float(v) for v in p] for p in pts]), "L2-unanchored")
        assert abs(Fr(got * got) - want) <= Fr(1, 10 ** 12) * want, (pts, got * got, float(want))


def test_unanchored_single_point_closed_form():
    # One point: T_ext^2 = 12^-d - 2^(1-d) prod x(1-x) + prod x(1-x) = 12^-d + (1 - 2^(1-d)) prod x(1-x)
    # (d = 1: 1/12 - x(1-x) + x(1-x) = 1/12 whatever x).
    for x in (0.0, 0.25, 0.5, 0.9):
        assert abs(discrepancy(np.array([[x]]), "L2-unanchored") - np.sqrt(1 / 12)) <= 1e-15


# 40 digits of pi (a constant, not computed by the code under test)
_PI = "3.141592653589793238462643383279502884197"


def _diaphony_squared_decimal(pts):
    """Zinterhof's F_N^2 = -1 + n^-2 sum_ij prod_k (1 + 2 pi^2 B2({x_ik - x_jk})) with B2 exact
    in fractions and pi to 40 digits (Decimal, 50-digit context)."""
    from decimal import Decimal, localcontext
    with localcontext() as ctx:
        ctx.prec = 50
        c = 2 * Decimal(_PI) ** 2
        total = Decimal(0)
        for p in pts:
            for q in pts:
                t = Decimal(1)
                for a, b in zip(p, q):
                    f = (a - b) % 1
                    b2 = f * f - f + Fr(1, 6)
                    t *= 1 + c * Decimal(b2.numerator) / Decimal(b2.denominator)
                total += t
        return total / len(pts) ** 2 - 1


def test_periodic_equals_diaphony_in_high_precision():
    from decimal import Decimal
    for pts in _rational_sets():
        want = _diaphony_squared_decimal(pts)
        got = discrepancy(np.array([[float(v) for v in p] for p in pts]), "L2-periodic")
        assert abs(Decimal(got * got) - want) <= Decimal("1e-12") * want, (pts, got * got, want)


def test_periodic_closed_forms_from_the_fourier_series():
    # Fourier definition F^2 = sum_{h != 0} r(h)^-2 |n^-1 sum_i e(h.x_i)|^2:
    # one point: every |.| = 1, F^2 = (sum_h r(h)^-2)^d - 1 = (1 + 2 zeta(2))^d - 1 = (1 + pi^2/3)^d - 1;
    # the grid {i/m}^d: only h in (m Z)^d survive, F^2 = (1 + 2 zeta(2)/m^2)^d - 1 = (1 + pi^2/(3 m^2))^d - 1.
    rng = np.random.default_rng(4)
    for d in (1, 2, 3, 5):
        want = (1 + np.pi ** 2 / 3) ** d - 1
        assert abs(discrepancy(rng.random((1, d)), "L2-periodic") ** 2 - want) <= 1e-13 * want
    for d, m in ((1, 1), (1, 7), (1, 64), (2, 5), (2, 16), (3, 6)):
        g = np.stack(np.meshgrid(*[np.arange(m) / m] * d, indexing="ij"), axis=-1).reshape(-1, d)
        want = (1 + np.pi ** 2 / (3 * m * m)) ** d - 1
        assert abs(discrepancy(g, "L2-periodic") ** 2 - want) <= 1e-11 * want, (d, m)
        # shift invariance (a torus measure): the same after a random shift mod 1
        s = (g + rng.random(d)) % 1.0
        assert abs(discrepancy(s, "L2-periodic") ** 2 - want) <= 1e-11 * want


def test_new_kernels_float_range_limits():
    """At the limit of max_dimensions the value is finite and equals a 60-digit Decimal evaluation
    of the kernel sum; one dimension more is one clear error line."""
    from decimal import Decimal, getcontext
    from tracer.base.discrepancies import max_dimensions
    getcontext().prec = 60
    n = 3
    assert max_dimensions("SD", n) == int((np.log(np.finfo(float).max) - np.log(2 * n * n)) / np.log(2))
    assert max_dimensions("L2-periodic", n) == int((np.log(np.finfo(float).max) - np.log(2 * n * n))
                                                   / np.log(1 + np.pi ** 2 / 3))
    # unanchored: 12^-d / n^2 stays a normal float
    du = max_dimensions("L2-unanchored", n)
    assert 12.0 ** -du / n ** 2 >= np.finfo(float).tiny > 12.0 ** -(du + 1) / n ** 2
    for method in ("SD", "L2-periodic", "L2-unanchored"):
        m = max_dimensions(method, n)
        x = np.random.default_rng(5).random((n, m))
        got = discrepancy(x, method)
        assert np.isfinite(got) and got > 0
        with pytest.raises(ValueError, match=rf"discrepancy {method} in d = {m + 1} dimensions: .* beyond d = {m}"):
            discrepancy(np.random.default_rng(5).random((n, m + 1)), method)
    # SD^2 at its limit against 60-digit decimals
    d = max_dimensions("SD", n)
    x = np.random.default_rng(6).random((n, d))
    xs = [[Decimal(v) for v in row] for row in x]
    const = (Decimal(4) / 3) ** d
    single = sum(_dprod([1 + 2 * v - 2 * v * v for v in row]) for row in xs)
    pair = sum(_dprod([2 - 2 * abs(a - b) for a, b in zip(p, q)]) for p in xs for q in xs)
    want = const - 2 * single / n + pair / n ** 2
    assert abs(Decimal(discrepancy(x, "SD")) - want) <= abs(want) * Decimal("1e-9")


def _dprod(vals):
    from decimal import Decimal
    t = Decimal(1)
    for v in vals:
        t *= v
    return t


def test_iterative_and_update_discrepancy_equal_scipy_and_recomputing():
    from tracer.base.discrepancies import update_discrepancy
    rng = np.random.default_rng(8)
    worst_scipy = worst_scratch = 0.0
    for d in (1, 2, 3, 6):
        for n in (1, 2, 10, 100):
            x = rng.random((n + 1, d))
            for method in ("CD", "WD", "MD", "L2-star"):
                ours = discrepancy(x[:-1], method, iterative=True)
                assert abs(ours - qmc.discrepancy(x[:-1], iterative=True, method=method)) <= 1e-12
            d0 = discrepancy(x[:-1], "CD", iterative=True)
            got = update_discrepancy(x[-1], x[:-1], d0)
            sc = qmc.update_discrepancy(x[-1], x[:-1], d0)
            worst_scipy = max(worst_scipy, abs(got - sc))
            worst_scratch = max(worst_scratch, abs(got - discrepancy(x, "CD")))
    assert worst_scipy <= 1e-12 and worst_scratch <= 1e-12
    # scipy's documented example
    space = (np.array([[1, 3], [2, 6], [3, 2], [4, 5], [5, 1], [6, 4]]) - 0.5) / 6
    d0 = discrepancy(space[:-1], "CD", iterative=True)
    assert abs(d0 - 0.04769081147119336) <= 1e-15
    assert abs(update_discrepancy(space[-1], space[:-1], d0) - 0.008142039609053513) <= 1e-15
    # adding points one at a time from one point reproduces CD^2 of the whole set
    x = rng.random((50, 4))
    disc = discrepancy(x[:1], "CD")
    for i in range(1, 50):
        disc = update_discrepancy(x[i], x[:i], discrepancy(x[:i], "CD", iterative=True))
    assert abs(disc - discrepancy(x, "CD")) <= 1e-12


@pytest.mark.parametrize("args,msg", [
    ((np.full(3, 0.5), np.full((4, 2), 0.5), 0.1), r"x_new must have shape \(2,\)"),
    ((np.array([0.5, 1.5]), np.full((4, 2), 0.5), 0.1), "x_new must lie in the unit hypercube"),
    ((np.array([0.5, 0.5]), np.full((4, 2), 0.5), float("nan")), "initial_disc must be finite"),
    ((np.array([0.5, 0.5]), np.full((4, 2), 0.5), "x"), "initial_disc must be a real number"),
])
def test_update_discrepancy_rejects(args, msg):
    from tracer.base.discrepancies import update_discrepancy
    with pytest.raises(ValueError, match=msg):
        update_discrepancy(*args)


def test_iterative_only_where_scipy_has_it():
    with pytest.raises(ValueError, match="iterative=True applies to L2-star, CD, WD, MD"):
        discrepancy(np.full((3, 2), 0.5), "SD", iterative=True)


def _brute_geometric(pts):
    """Exact squared distances of rational points; min nonzero distance and Kruskal's MST mean."""
    import math
    n = len(pts)
    sq = {(i, j): sum((a - b) ** 2 for a, b in zip(pts[i], pts[j])) for i in range(n) for j in range(i + 1, n)}
    nz = {e: v for e, v in sq.items() if v}
    mindist = math.sqrt(min(nz.values()))
    parent = list(range(n))

    def root(i):
        while parent[i] != i:
            i = parent[i]
        return i
    lengths = []
    for (i, j), v in sorted(nz.items(), key=lambda e: e[1]):
        ri, rj = root(i), root(j)
        if ri != rj:
            parent[ri] = rj
            lengths.append(math.sqrt(v))
    return mindist, math.fsum(lengths) / len(lengths)


def test_geometric_discrepancy_equals_scipy_and_brute_force():
    import warnings
    from tracer.base.discrepancies import geometric_discrepancy
    rng = np.random.default_rng(12)
    worst = 0.0
    for d in (1, 2, 3, 5):
        for n in (2, 3, 17, 200):
            x = rng.random((n, d))
            for method in ("mindist", "mst"):
                for metric in ("euclidean", "cityblock", "chebyshev"):
                    got = geometric_discrepancy(x, method, metric)
                    want = qmc.geometric_discrepancy(x, method=method, metric=metric)
                    worst = max(worst, abs(got - want))
    assert worst <= 1e-12
    # rational points with duplicates and ties: scipy skips zero distances (and warns); so do we
    for _ in range(20):
        n, d = int(rng.integers(3, 9)), int(rng.integers(1, 4))
        pts = [[Fr(int(v), 6) for v in row] for row in rng.integers(0, 7, size=(n, d))]
        if len({tuple(p) for p in pts}) < 2:
            continue
        x = np.array([[float(v) for v in p] for p in pts])
        bm, bt = _brute_geometric(pts)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            for method, b in (("mindist", bm), ("mst", bt)):
                got = geometric_discrepancy(x, method)
                assert abs(got - b) <= 1e-12 * b
                assert abs(got - qmc.geometric_discrepancy(x, method=method)) <= 1e-12
    # a known value: the 2 x 2 grid of spacing 1/2 has mindist 1/2 and an MST of three 1/2 edges
    g = np.array([[0.25, 0.25], [0.25, 0.75], [0.75, 0.25], [0.75, 0.75]])
    assert geometric_discrepancy(g) == 0.5 and geometric_discrepancy(g, "mst") == 0.5


@pytest.mark.parametrize("kwargs,msg", [
    ({"points": np.full((1, 2), 0.5)}, "at least 2 points, got 1"),
    ({"points": np.full((3, 2), 0.5)}, "all 3 points coincide"),
    ({"points": np.eye(2), "method": "mean"}, "unknown geometric discrepancy method 'mean'; valid: mindist, mst"),
    ({"points": np.eye(2), "metric": "cosine"}, "unknown metric 'cosine'; valid: euclidean, cityblock, chebyshev"),
    ({"points": np.array([[0.1, 2.0], [0.2, 0.3]])}, "unit hypercube"),
])
def test_geometric_discrepancy_rejects(kwargs, msg):
    from tracer.base.discrepancies import geometric_discrepancy
    with pytest.raises(ValueError, match=msg):
        geometric_discrepancy(**kwargs)


def test_geometric_discrepancy_warns_on_duplicates():
    from tracer.base.discrepancies import geometric_discrepancy
    with pytest.warns(UserWarning, match="duplicate points"):
        assert geometric_discrepancy(np.array([[0.1, 0.1], [0.1, 0.1], [0.4, 0.5]])) == 0.5


def _star_exact_fractions(pts):
    """D* over every corner of the critical grid (point coordinates and 1), open and closed
    boxes, in exact rational arithmetic."""
    import itertools
    n, d = len(pts), len(pts[0])
    grids = [sorted({Fr(1), *(p[k] for p in pts)}) for k in range(d)]
    best = Fr(0)
    for c in itertools.product(*grids):
        vol = Fr(1)
        for v in c:
            vol *= v
        closed = sum(all(p[k] <= c[k] for k in range(d)) for p in pts)
        opened = sum(all(p[k] < c[k] for k in range(d)) for p in pts)
        best = max(best, vol - Fr(opened, n), Fr(closed, n) - vol)
    return best


def test_star_discrepancy_exact_against_fractions_and_known_values():
    from tracer.base.discrepancies import star_discrepancy_exact
    rng = np.random.default_rng(13)
    for d in (1, 2, 3, 4):
        for n in (1, 2, 5, 9):
            for den in (5, 8, 1000):
                pts = [[Fr(int(v), den) for v in row] for row in rng.integers(0, den + 1, size=(n, d))]
                x = np.array([[float(v) for v in p] for p in pts])
                want = _star_exact_fractions(pts)
                assert abs(Fr(star_discrepancy_exact(x)) - want) <= Fr(1, 10 ** 14), (pts, float(want))
    # 1-D closed form 1/(2n) + max |x_(i) - (2i - 1)/(2n)| (Niederreiter 1992, Thm. 2.6)
    for n in (1, 3, 10, 100):
        x = np.sort(rng.random(n))
        want = 1 / (2 * n) + np.max(np.abs(x - (2 * np.arange(1, n + 1) - 1) / (2 * n)))
        assert abs(star_discrepancy_exact(x[:, None]) - want) <= 1e-15
    # 2-D: the Hammersley values and the O(n^2) sweep
    for n, want in {4: 0.5, 8: 0.3125, 16: 0.171875, 64: 0.0537109375}.items():
        assert star_discrepancy_exact(_hammersley(n)) == want
    for _ in range(20):
        x = rng.random((int(rng.integers(1, 200)), 2))
        assert abs(star_discrepancy_exact(x) - star_discrepancy_2d(x)) <= 1e-15
    # one point in 3-D and 4-D: D* = max(max_k x_k, 1 - prod_k x_k)
    for d in (3, 4):
        for _ in range(5):
            p = rng.random(d)
            assert abs(star_discrepancy_exact(p[None, :]) - max(p.max(), 1 - np.prod(p))) <= 1e-15
    # 3-D and 4-D against the per-corner brute force at sizes too big for fractions
    for d, n in ((3, 40), (4, 15)):
        x = rng.random((n, d))
        assert abs(star_discrepancy_exact(x) - star_discrepancy_brute_force(x)) <= 1e-15


def test_star_discrepancy_exact_refuses_beyond_its_bounds():
    from tracer.base.discrepancies import star_discrepancy_exact
    with pytest.raises(ValueError, match=r"star_discrepancy_exact handles d <= 4, got d = 5; use "
                                         r"star_discrepancy_lower_bound \(a lower bound\) above"):
        star_discrepancy_exact(np.full((3, 5), 0.5))
    x = np.random.default_rng(1).random((200, 3))
    with pytest.raises(ValueError, match=r"200 points in 3-D give 8120601 grid corners, more than 4194304"):
        star_discrepancy_exact(x)
