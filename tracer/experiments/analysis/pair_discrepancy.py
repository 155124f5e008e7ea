"""L2-star discrepancy of 2-D point sets in O(n log n), for the pairs matrix.

Warnock's formula (Warnock 1972) in d = 2,

    T^2 = 1/9 - (1 / (2n)) sum_i (1 - x_i^2)(1 - y_i^2)
              + (1 / n^2) sum_i sum_j (1 - max(x_i, x_j)) (1 - max(y_i, y_j)),

costs O(n^2) as written (``tracer.discrepancy`` evaluates it so, for any d).
For the pairs matrix (120 pairs of 4096 points) the double sum is taken in
O(n log n): visit the points in increasing x, so that max(x_i, x_j) = x_j for
every earlier i; the inner sum over earlier points splits into those with
y_i <= y_j, contributing (1 - y_j) each, and those with y_i > y_j,
contributing (1 - y_i) -- a count and a sum kept in a Fenwick tree over the
ranks of y.  Ties are harmless: for equal coordinates both branches give the
same value.  The result equals the O(n^2) formula to rounding (tested against
``tracer.base.discrepancies.discrepancy(points, "L2-star")``).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def _l2_star_2d_squared(x, y):
    n = x.shape[0]
    order = np.argsort(x)
    rank = np.empty(n, np.int64)
    yo = np.argsort(y)
    for k in range(n):
        rank[yo[k]] = k + 1                    # 1-based Fenwick index
    cnt = np.zeros(n + 1, np.int64)
    sm = np.zeros(n + 1, np.float64)
    total = 0.0
    off = 0.0
    for t in range(n):
        j = order[t]
        r = rank[j]
        c_le = 0
        s_le = 0.0
        k = r
        while k > 0:
            c_le += cnt[k]
            s_le += sm[k]
            k -= k & (-k)
        off += (1.0 - x[j]) * ((1.0 - y[j]) * c_le + (total - s_le))
        w = 1.0 - y[j]
        k = r
        while k <= n:
            cnt[k] += 1
            sm[k] += w
            k += k & (-k)
        total += w
    diag = 0.0
    term1 = 0.0
    for i in range(n):
        diag += (1.0 - x[i]) * (1.0 - y[i])
        term1 += (1.0 - x[i] * x[i]) * (1.0 - y[i] * y[i])
    return 1.0 / 9.0 - term1 / (2.0 * n) + (2.0 * off + diag) / (n * n)


def l2_star_2d(points):
    """L2-star discrepancy T (the root, as ``tracer.discrepancy`` returns it) of (n, 2) points in [0, 1]^2.

    Raises
    ------
    ValueError
        Wrong shape, no points, or coordinates outside [0, 1].
    """
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < 1:
        raise ValueError(f"l2_star_2d expects points of shape (n, 2) with n >= 1, got {p.shape}")
    if not (np.all(p >= 0.0) and np.all(p <= 1.0)):
        raise ValueError("l2_star_2d: points must lie in [0, 1]^2")
    t2 = _l2_star_2d_squared(np.ascontiguousarray(p[:, 0]), np.ascontiguousarray(p[:, 1]))
    return math.sqrt(max(t2, 0.0))
