"""Discrepancy measures of point sets in [0, 1]^d.

``discrepancy(points, method)``:

============  ===========================================  ===================
method        definition                                   returned value
============  ===========================================  ===================
"L2-star"     Warnock's closed form of the L2 star          the root T (as scipy)
              discrepancy (Warnock 1972)
"CD"          centered L2 (Hickernell 1998)                 the square CD^2 (as scipy)
"WD"          wrap-around L2 (Hickernell 1998)              the square WD^2 (as scipy)
"MD"          mixture L2 (Zhou, Fang, Ning 2013)            the square MD^2 (as scipy)
"star"        D* = sup over anchored boxes [0, a) of        D* itself (d <= 2, exact);
              |#points in box / N - volume|                 d > 2: a LowerBound
============  ===========================================  ===================

scipy.stats.qmc.discrepancy mixes roots and squares the same way: it returns
the square for "CD", "WD", "MD" and the root for "L2-star"; we follow it so
the numbers agree with scipy to 1e-12 (tests check this).

The L2 forms are O(N^2 d) double sums, accumulated per row in float64 and the
row sums added with ``math.fsum`` (the O(1) terms cancel down to O(N^-2),
numerics-pitfalls P16).  The star discrepancy is exact in 1D (Niederreiter
1992: D* = 1/(2N) + max_i |x_(i) - (2i-1)/(2N)|) and in 2D (all boxes with
corners on the grid of point coordinates and 1, open and closed counts, an
O(N^2) sweep).  Above 2D, computing D* exactly is NP-hard in general; we return
the largest local discrepancy over many candidate boxes (every point's corner
and random corners assembled from point coordinates), a *lower bound*,
returned as a :class:`LowerBound` (a float with ``is_lower_bound = True``).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

METHODS = ("L2-star", "CD", "WD", "MD", "star")


class LowerBound(float):
    """A float that is only a lower bound of the quantity (star discrepancy, d > 2)."""
    is_lower_bound = True

    def __repr__(self):
        return f"LowerBound({float(self)!r})"


@njit(cache=True, nogil=True)
def _rows_l2star(x, rows):
    n, d = x.shape
    for i in range(n):
        s = 0.0
        for j in range(n):
            p = 1.0
            for k in range(d):
                p *= 1.0 - max(x[i, k], x[j, k])
            s += p
        rows[i] = s


@njit(cache=True, nogil=True)
def _rows_cd(x, rows, single):
    n, d = x.shape
    for i in range(n):
        s = 0.0
        for j in range(n):
            p = 1.0
            for k in range(d):
                a = abs(x[i, k] - 0.5)
                b = abs(x[j, k] - 0.5)
                p *= 1.0 + 0.5 * a + 0.5 * b - 0.5 * abs(x[i, k] - x[j, k])
            s += p
        rows[i] = s
        p = 1.0
        for k in range(d):
            a = abs(x[i, k] - 0.5)
            p *= 1.0 + 0.5 * a - 0.5 * a * a
        single[i] = p


@njit(cache=True, nogil=True)
def _rows_wd(x, rows):
    n, d = x.shape
    for i in range(n):
        s = 0.0
        for j in range(n):
            p = 1.0
            for k in range(d):
                t = abs(x[i, k] - x[j, k])
                p *= 1.5 - t + t * t
            s += p
        rows[i] = s


@njit(cache=True, nogil=True)
def _rows_md(x, rows, single):
    n, d = x.shape
    for i in range(n):
        s = 0.0
        for j in range(n):
            p = 1.0
            for k in range(d):
                a = abs(x[i, k] - 0.5)
                b = abs(x[j, k] - 0.5)
                t = abs(x[i, k] - x[j, k])
                p *= 15.0 / 8.0 - 0.25 * a - 0.25 * b - 0.75 * t + 0.5 * t * t
            s += p
        rows[i] = s
        p = 1.0
        for k in range(d):
            a = abs(x[i, k] - 0.5)
            p *= 5.0 / 3.0 - 0.25 * a - 0.25 * a * a
        single[i] = p


# Largest factor of the products in each method's sums (their pairwise kernels): CD's
# 1 + |a|/2 + |b|/2 - |a - b|/2 and WD's 3/2 - |t| + t^2 reach 3/2, MD's 15/8 - ... reaches
# 15/8.  The double sum of n^2 such products of d factors stays a float64 while
# 2 n^2 factor^d <= the largest float.
_KERNEL_MAX = {"CD": 1.5, "WD": 1.5, "MD": 15.0 / 8.0}


def max_dimensions(method, n=1):
    """The most dimensions ``method`` can be computed in with float64 for n points (None: no limit)."""
    base = _KERNEL_MAX.get(method)
    if base is None:
        return None
    return int((math.log(np.finfo(np.float64).max) - math.log(2.0 * n * n)) / math.log(base))


def _check_range(method, d, n):
    limit = max_dimensions(method, n)
    if limit is not None and d > limit:
        raise ValueError(f"discrepancy {method} in d = {d} dimensions: its terms grow as "
                         f"{_KERNEL_MAX[method]:g}^d and their sum over {n} x {n} pairs leaves the float64 range "
                         f"beyond d = {limit}; use L2-star (or star) for more dimensions")


def _validate(points) -> np.ndarray:
    x = np.asarray(points, dtype=np.float64)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or x.shape[0] < 1 or x.shape[1] < 1:
        raise ValueError(f"points must be an array of shape (n, d) with n, d >= 1, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("points contain NaN or infinite values")
    if x.min() < 0.0 or x.max() > 1.0:
        raise ValueError(f"points must lie in the unit hypercube [0, 1]^d; found values in "
                         f"[{x.min()!r}, {x.max()!r}]")
    return np.ascontiguousarray(x)


def star_discrepancy_1d(x: np.ndarray) -> float:
    """Exact D* of 1D points (Niederreiter 1992, Thm. 2.6)."""
    s = np.sort(np.asarray(x, dtype=np.float64).ravel())
    n = s.size
    i = np.arange(1, n + 1)
    return float(1.0 / (2 * n) + np.max(np.abs(s - (2 * i - 1) / (2.0 * n))))


@njit(cache=True, nogil=True)
def _star2d(xr, yr, xv, yv, n):
    """Sweep over a in the x grid; xr/yr: ranks of each point's coordinates in the
    sorted unique grids xv/yv (which end with 1.0)."""
    ux = xv.size
    uy = yv.size
    h_open = np.zeros(uy, dtype=np.int64)      # points with x < a, by y rank
    best = 0.0
    order = np.argsort(xr)
    p = 0
    h_closed = np.zeros(uy, dtype=np.int64)
    for ia in range(ux):
        a = xv[ia]
        # closed set: x <= a: add points with rank ia
        h_closed[:] = h_open
        q = p
        while q < n and xr[order[q]] == ia:
            h_closed[yr[order[q]]] += 1
            q += 1
        c_open = 0
        c_closed = 0
        for ib in range(uy):
            b = yv[ib]
            # open: y < b -> ranks < ib ; closed: y <= b -> ranks <= ib
            c_closed += h_closed[ib]
            vol = a * b
            lo = c_open / n
            hi = c_closed / n
            if vol - lo > best:
                best = vol - lo
            if hi - vol > best:
                best = hi - vol
            c_open += h_open[ib]
        h_open[:] = h_closed
        p = q
    return best


def star_discrepancy_2d(x: np.ndarray) -> float:
    """Exact D* of 2D points: max over boxes with corners in the coordinate grid ∪ {1}."""
    x = np.asarray(x, dtype=np.float64)
    n = x.shape[0]
    xv = np.unique(np.concatenate([x[:, 0], [1.0]]))
    yv = np.unique(np.concatenate([x[:, 1], [1.0]]))
    xr = np.searchsorted(xv, x[:, 0]).astype(np.int64)
    yr = np.searchsorted(yv, x[:, 1]).astype(np.int64)
    return float(_star2d(xr, yr, xv, yv, n))


def star_discrepancy_brute_force(x: np.ndarray) -> float:
    """O(N^(d+1)) reference: every box with corners in the coordinate grid ∪ {1}."""
    x = np.asarray(x, dtype=np.float64)
    n, d = x.shape
    grids = [np.unique(np.concatenate([x[:, k], [1.0]])) for k in range(d)]
    mesh = np.meshgrid(*grids, indexing="ij")
    corners = np.stack([m.ravel() for m in mesh], axis=1)
    best = 0.0
    for c in corners:
        vol = float(np.prod(c))
        closed = np.count_nonzero(np.all(x <= c, axis=1)) / n
        opened = np.count_nonzero(np.all(x < c, axis=1)) / n
        best = max(best, vol - opened, closed - vol)
    return best


def star_discrepancy_lower_bound(x: np.ndarray, candidates: int = 20000, seed: int = 0) -> LowerBound:
    """A lower bound of D* for any d: the largest local discrepancy over candidate
    anchored boxes (each point's own corner, and random corners whose k-th
    coordinate is a random point's k-th coordinate or 1), open and closed."""
    x = np.asarray(x, dtype=np.float64)
    n, d = x.shape
    rng = np.random.default_rng(seed)
    pool = np.vstack([x, np.ones((1, d))])
    idx = rng.integers(0, n + 1, size=(candidates, d))
    corners = np.vstack([x, pool[idx, np.arange(d)]])
    best = 0.0
    for start in range(0, corners.shape[0], 512):
        c = corners[start:start + 512]
        vol = np.prod(c, axis=1)
        le = np.all(x[None, :, :] <= c[:, None, :], axis=2).sum(axis=1) / n
        lt = np.all(x[None, :, :] < c[:, None, :], axis=2).sum(axis=1) / n
        best = max(best, float(np.max(vol - lt)), float(np.max(le - vol)))
    return LowerBound(best)


def discrepancy(points, method="CD"):
    """Discrepancy of a point set.

    Parameters
    ----------
    points : array_like, shape (n, d)
        Points in [0, 1]^d (a 1D array is read as d = 1).
    method : {"L2-star", "CD", "WD", "MD", "star"}, default "CD"
        See the module docstring.  "L2-star" returns the root T; "CD", "WD"
        and "MD" return the squared discrepancies (both exactly as
        ``scipy.stats.qmc.discrepancy``); "star" returns D*, exact for d <= 2
        and a :class:`LowerBound` for d > 2.

    Returns
    -------
    float

    Raises
    ------
    ValueError
        Unknown method, wrong shape, NaN/Inf, or points outside [0, 1]^d.

    References
    ----------
    Warnock (1972); Hickernell, Math. Comp. 67 (1998); Zhou, Fang, Ning,
    J. Complexity 29 (2013); Niederreiter, *Random Number Generation and
    Quasi-Monte Carlo Methods* (1992).
    """
    if method not in METHODS:
        raise ValueError(f"unknown discrepancy method {method!r}; valid: {', '.join(METHODS)}")
    x = _validate(points)
    n, d = x.shape
    _check_range(method, d, n)
    if method == "star":
        if d == 1:
            return star_discrepancy_1d(x[:, 0])
        if d == 2:
            return star_discrepancy_2d(x)
        return star_discrepancy_lower_bound(x)
    rows = np.empty(n)
    if method == "L2-star":
        _rows_l2star(x, rows)
        single = np.prod(1.0 - x * x, axis=1)
        t2 = math.fsum([3.0 ** -d, -(2.0 ** (1 - d) / n) * math.fsum(single), math.fsum(rows) / n ** 2])
        return math.sqrt(max(t2, 0.0))
    if method == "CD":
        single = np.empty(n)
        _rows_cd(x, rows, single)
        return math.fsum([(13.0 / 12.0) ** d, -2.0 / n * math.fsum(single), math.fsum(rows) / n ** 2])
    if method == "WD":
        _rows_wd(x, rows)
        return math.fsum([-(4.0 / 3.0) ** d, math.fsum(rows) / n ** 2])
    single = np.empty(n)
    _rows_md(x, rows, single)
    return math.fsum([(19.0 / 12.0) ** d, -2.0 / n * math.fsum(single), math.fsum(rows) / n ** 2])

