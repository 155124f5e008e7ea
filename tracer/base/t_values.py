"""Quality of digital nets and lattice rules: the exact t-value and the figure of merit P_alpha.

Digital nets (Niederreiter 1992, "Random Number Generation and Quasi-Monte
Carlo Methods", §4.3; Dick & Pillichshammer 2010, "Digital Nets and
Sequences", Ch. 4).  The first b^m points of a digital construction in a prime
base b with generator matrices C_1, ..., C_s (row r = output digit r, most
significant first; column k = index digit a_k) depend only on the m x m
leading blocks.  An elementary interval of shape (d_1, ..., d_s) holds the
points whose first d_j digits of coordinate j are given; the number of index
vectors a in GF(b)^m with those digits is b^(m - sum d_j) for every choice of
digits exactly when the sum d_j stacked rows (the first d_j rows of each C_j)
are linearly independent over GF(b).  Hence (Niederreiter 1992, Thm 4.28;
Dick & Pillichshammer 2010, Thm 4.52) the points are a (t, m, s)-net with

    t = m - rho,  rho = the largest integer such that for every composition
    d_1 + ... + d_s = rho (d_j >= 0) those rows are linearly independent.

The property is monotone (rows of a smaller composition are a subset), so
:func:`t_value_of_matrices` tests rho = 1, 2, ... in turn; each test walks the
compositions depth first, adding one row at a time to an echelon basis over
GF(b) (base 2: rows as bit masks), so compositions sharing a prefix share its
elimination, and a dependent row ends the test at once.

:func:`failing_intervals` is the other side: it forms the b^m points' digits
and counts the points in every elementary interval of the shapes with
sum d_j = m - t, listing those that do not hold exactly b^t points.

Lattice rules: :func:`p_alpha` is the figure of merit P_alpha of a rank-1
lattice {k z / n} (Sloan & Joe 1994, "Lattice Methods for Multiple
Integration", §5), for even alpha,

    P_alpha = -1 + (1/n) sum_k prod_j (1 + c_alpha B_alpha({k z_j / n})),
    c_alpha = -(-1)^(alpha/2) (2 pi)^alpha / alpha!,

the Fourier sum over the dual lattice sum_{h != 0, h.z = 0 mod n} prod_j
max(1, |h_j|)^-alpha in closed form, with the Bernoulli polynomial B_alpha
(B_2(x) = x^2 - x + 1/6) from the Bernoulli numbers (:func:`bernoulli_polynomial`).

Pure numpy and exact integers; no other module of the tracer.
"""
from __future__ import annotations

import math
from fractions import Fraction
from itertools import combinations

import numpy as np

__all__ = ["gf_rank", "t_value_of_matrices", "strength", "failing_intervals", "net_digits",
           "compositions", "bernoulli_polynomial", "p_alpha", "MAX_COUNT_POINTS", "MAX_ALPHA"]

MAX_ALPHA = 16                     # (2 pi)^alpha / alpha! B_alpha stays well inside float range
MAX_COUNT_POINTS = 1 << 22         # failing_intervals forms every point's digits: b^m at most this


def _is_prime(b):
    return b >= 2 and all(b % p for p in range(2, int(b ** 0.5) + 1))


def _check_base(base):
    if isinstance(base, bool) or not isinstance(base, (int, np.integer)) or not _is_prime(int(base)):
        raise ValueError(f"base must be a prime (digital nets over the field Z_b), got {base!r}")
    return int(base)


class _Basis2:
    """Echelon basis of GF(2) row vectors held as bit masks (pivot: the highest set bit)."""

    __slots__ = ("rows",)

    def __init__(self, rows=None):
        self.rows = [] if rows is None else rows

    def copy(self):
        return _Basis2(list(self.rows))

    def add(self, v):
        """Reduce ``v`` by the basis; keep it and return True if independent."""
        for r in self.rows:
            v = min(v, v ^ r)              # clears r's pivot bit in v if set (r's pivot is its top bit)
        if v == 0:
            return False
        self.rows.append(v)
        self.rows.sort(reverse=True)       # decreasing pivots: each reduction keeps the higher pivots clear
        return True


class _BasisB:
    """Echelon basis of GF(b) row vectors (numpy int64), each normalised to 1 at its pivot and
    reduced by the rows before it, so reducing a vector by the rows in order clears every pivot."""

    __slots__ = ("b", "rows")

    def __init__(self, b, rows=None):
        self.b = b
        self.rows = [] if rows is None else rows

    def copy(self):
        return _BasisB(self.b, list(self.rows))

    def add(self, v):
        b = self.b
        v = np.asarray(v, np.int64) % b
        for p, r in self.rows:
            c = v[p]
            if c:
                v = (v - c * r) % b
        nz = np.flatnonzero(v)
        if nz.size == 0:
            return False
        p = int(nz[0])
        v = v * pow(int(v[p]), -1, b) % b
        self.rows.append((p, v))
        return True


def _rows(mats, base):
    """Per dimension, its rows in the representation of the basis class."""
    if base == 2:
        m = mats.shape[2]
        weights = [1 << (m - 1 - k) for k in range(m)]     # column 0 the highest bit
        return [[sum(w for w, bit in zip(weights, row) if bit) for row in mat] for mat in mats], _Basis2
    return [[row for row in mat] for mat in mats], (lambda: _BasisB(base))


def _independent_all(rows, new_basis, rho):
    """True iff for every composition d_1 + ... + d_s = rho the first d_j rows of every
    dimension j are linearly independent (depth-first, one row added at a time)."""
    s = len(rows)

    def walk(j, basis, left):
        if j == s - 1:
            return all(basis.add(rows[j][k]) for k in range(left))
        for d in range(left + 1):
            if not walk(j + 1, basis.copy(), left - d):
                return False
            if d < left and not basis.add(rows[j][d]):
                return False               # d + 1 rows of dimension j (the rest elsewhere) are dependent
        return True

    return walk(0, new_basis(), rho)


def _leading_blocks(matrices, base, m, dims):
    base = _check_base(base)
    mats = np.asarray(matrices)
    if mats.ndim != 3 or not np.issubdtype(mats.dtype, np.integer):
        raise ValueError(f"matrices must be an integer array of shape (s, rows, columns), got "
                         f"{mats.dtype} {mats.shape}")
    if isinstance(m, bool) or not isinstance(m, (int, np.integer)) or m < 0:
        raise ValueError(f"m must be an integer >= 0, got {m!r}")
    m = int(m)
    if m > mats.shape[2]:
        raise ValueError(f"m = {m} needs {m} matrix columns (b^m points), the matrices have {mats.shape[2]}")
    if dims is None:
        dims = range(mats.shape[0])
    dims = [int(d) for d in dims]
    if not dims:
        raise ValueError("dims: at least one dimension is needed")
    for d in dims:
        if not 0 <= d < mats.shape[0]:
            raise ValueError(f"dims: dimension {d} is not in [0, {mats.shape[0]}) (one matrix per dimension)")
    if np.any((mats < 0) | (mats >= base)):
        raise ValueError(f"matrices: every entry must be a digit in [0, {base})")
    out = np.zeros((len(dims), m, m), dtype=np.int64)
    rows = min(m, mats.shape[1])                  # rows the data does not give are zero
    out[:, :rows, :] = mats[dims, :rows, :m]
    return out, base, m


def strength(matrices, base, m, dims=None) -> int:
    """rho, the largest integer <= m such that every composition of rho gives independent rows.

    Parameters
    ----------
    matrices : array_like of int, shape (s, rows, columns)
        Generator matrices, digits in [0, base).
    base : int
        The prime base b.
    m : int
        The net has b^m points (the m x m leading blocks are used).
    dims : sequence of int, optional
        The dimensions (matrix indices) of the projection; default all.

    Returns
    -------
    int
    """
    blocks, base, m = _leading_blocks(matrices, base, m, dims)
    rows, new_basis = _rows(blocks, base)
    rho = 0
    while rho < m and _independent_all(rows, new_basis, rho + 1):
        rho += 1
    return rho


def t_value_of_matrices(matrices, base, m, dims=None) -> int:
    """The exact t of the digital (t, m, s)-net of the first b^m points.

    Parameters
    ----------
    matrices : array_like of int, shape (s, rows, columns)
        Generator matrices (row r: output digit r, most significant first;
        column k: index digit a_k), digits in [0, base).
    base : int
        The prime base b.
    m : int
        log_b of the number of points; needs columns >= m (rows not given are zero).
    dims : sequence of int, optional
        The projection (matrix indices); default every matrix.

    Returns
    -------
    int
        t = m - :func:`strength` (Niederreiter 1992, Thm 4.28).

    Raises
    ------
    ValueError
        Not a prime base, entries not digits, m beyond the columns, a dimension out of range.
    """
    return int(m) - strength(matrices, base, m, dims)


def compositions(total, parts):
    """Every tuple of ``parts`` integers >= 0 summing to ``total`` (lexicographic)."""
    if parts == 1:
        yield (total,)
        return
    for d in range(total + 1):
        for rest in compositions(total - d, parts - 1):
            yield (d,) + rest


def net_digits(matrices, base, m, dims=None) -> np.ndarray:
    """Digits of the first b^m points: int64 array (b^m, s, m), [i, j, r] = digit r of coordinate j
    of point i, y = C_j a mod b over the index's digits a (the m x m leading blocks)."""
    blocks, base, m = _leading_blocks(matrices, base, m, dims)
    if base ** m > MAX_COUNT_POINTS:
        raise ValueError(f"m = {m}: counting b^m = {base ** m} points is beyond {MAX_COUNT_POINTS}")
    idx = np.arange(base ** m, dtype=np.int64)
    a = np.stack([(idx // base ** k) % base for k in range(m)], axis=1) if m else np.zeros((1, 0), np.int64)
    return np.einsum("ik,jrk->ijr", a, blocks) % base


def failing_intervals(matrices, base, m, t, dims=None, *, limit=None):
    """The elementary intervals of volume b^(t - m) that do not hold exactly b^t of the first b^m points.

    Parameters
    ----------
    matrices, base, m, dims
        As :func:`t_value_of_matrices`.
    t : int
        The claimed t (0 <= t <= m): the shapes d_1 + ... + d_s = m - t are counted.
    limit : int, optional
        Stop after this many failing intervals.

    Returns
    -------
    list of dict
        One per failing interval: ``shape`` (d_1..d_s), ``cell`` (a_1..a_s: the interval is the
        product of [a_j b^-d_j, (a_j + 1) b^-d_j)) and ``count`` (its points, not b^t).
        Empty exactly when the points are a (t, m, s)-net.
    """
    digits = net_digits(matrices, base, m, dims)
    base = int(base)
    if isinstance(t, bool) or not isinstance(t, (int, np.integer)) or not 0 <= t <= m:
        raise ValueError(f"t must be an integer in [0, {m}], got {t!r}")
    s = digits.shape[1]
    out = []
    for shape in compositions(m - int(t), s):
        key = np.zeros(digits.shape[0], dtype=np.int64)
        for j, d in enumerate(shape):
            for r in range(d):
                key = key * base + digits[:, j, r]
        counts = np.bincount(key, minlength=base ** (m - int(t)))
        for flat in np.flatnonzero(counts != base ** int(t)):
            cell, rest = [], int(flat)
            for d in reversed(shape):
                cell.append(rest % base ** d)
                rest //= base ** d
            out.append({"shape": shape, "cell": tuple(reversed(cell)), "count": int(counts[flat])})
            if limit is not None and len(out) >= limit:
                return out
    return out


def gf_rank(rows, base) -> int:
    """Rank over GF(base) of an integer matrix (its rows)."""
    base = _check_base(base)
    a = np.asarray(rows, dtype=np.int64) % base
    basis = _BasisB(base)
    return sum(basis.add(r) for r in a)


# --------------------------------------------------------------------------- lattices

def _bernoulli_numbers(n):
    """B_0..B_n as Fractions (B_1 = -1/2), from sum_{k<=j} binom(j+1, k) B_k = 0."""
    bs = [Fraction(1)]
    for j in range(1, n + 1):
        bs.append(-sum(math.comb(j + 1, k) * bs[k] for k in range(j)) / (j + 1))
    return bs


def bernoulli_polynomial(n):
    """Coefficients (highest power first, Fractions) of B_n(x) = sum_k binom(n, k) B_k x^(n-k)."""
    bs = _bernoulli_numbers(n)
    return [math.comb(n, k) * bs[k] for k in range(n + 1)]


def p_alpha(z, n, alpha=2) -> float:
    """Figure of merit P_alpha of the rank-1 lattice {k z / n mod 1 : 0 <= k < n}.

    Parameters
    ----------
    z : sequence of int
        The generating vector (one component per dimension).
    n : int
        The number of points (1 <= n <= 2^31).
    alpha : int, default 2
        An even integer in [2, MAX_ALPHA].

    Returns
    -------
    float
        -1 + (1/n) sum_k prod_j (1 + c_alpha B_alpha({k z_j / n})): the sum over the nonzero
        dual-lattice vectors h of prod_j max(1, |h_j|)^-alpha.
    """
    if (isinstance(alpha, bool) or not isinstance(alpha, (int, np.integer)) or not 2 <= alpha <= MAX_ALPHA
            or alpha % 2):
        raise ValueError(f"alpha must be an even integer in [2, {MAX_ALPHA}], got {alpha!r}")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 1 <= n <= 1 << 31:
        raise ValueError(f"n must be an integer in [1, 2^31], got {n!r}")
    z = [int(v) for v in z]
    if not z:
        raise ValueError("z: the generating vector needs at least one component")
    alpha, n = int(alpha), int(n)
    coeffs = [float(c) for c in bernoulli_polynomial(alpha)]
    c_alpha = -((-1) ** (alpha // 2)) * (2 * math.pi) ** alpha / math.factorial(alpha)
    k = np.arange(n, dtype=np.int64)
    prod = np.ones(n)
    for zj in z:
        x = ((k * (zj % n)) % n).astype(np.float64) / n
        prod *= 1.0 + c_alpha * np.polyval(coeffs, x)
    return float(prod.mean() - 1.0)


def all_projections(dims, size):
    """Every projection of ``size`` dimensions of ``dims`` (tuples, increasing)."""
    return list(combinations(list(dims), size))
