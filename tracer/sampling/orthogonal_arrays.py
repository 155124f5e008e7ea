"""Orthogonal arrays over finite fields GF(q), q = p^k, and their offsets.

Shared by the ``oa-bose`` and ``oa-bush`` samplers (Jarosz, Enayet, Kensler,
Kilpatrick, Christensen, "Orthogonal Array Sampling for Monte Carlo
Rendering", EGSR 2019).  An OA(n, s, q, t) is an n x s array over the q levels
{0..q-1} in which every n x t sub-array holds each of the q^t possible rows
exactly lambda = n / q^t times; as points, every t-dimensional projection is
stratified on the q^t grid.

Finite fields (Lidl & Niederreiter, *Finite Fields*, §1.4 and §3.1): an element
of GF(p^k) is a polynomial of degree < k over Z_p, written as the integer whose
base-p digits are its coefficients (digit r = coefficient of x^r); so for a
prime q = p the codes are the residues and the arithmetic is plain mod-p
arithmetic.  Addition is digit-wise mod p (XOR for p = 2).  Multiplication in
GF(p^k), k > 1, goes through discrete logarithms: GF(p)[x] / f(x) for the first
*primitive* monic f of degree k (lexicographic in its coefficients), where x
generates the multiplicative group, so a*b = x^(log a + log b).  The exp/log
tables are built here in Python once per configuration (``gf_tables``); the
Numba kernels only read them.  (The project does not use the ``galois`` package
at run time because the Blender extension does not bundle it; the tests check
these tables against ``galois``.)

Constructions (rows i in [0, n), columns j):
  Bose 1938 (strength 2, n = q^2, q + 1 columns): (a0, a1) = (i div q, i mod q);
      column 0 = a0, column 1 = a1, column j >= 2 = a0 + e_{j-1} a1, e_c being
      the field element with code c.  Any two columns are an invertible linear
      image of (a0, a1).
  Bush 1952 (strength t, n = q^t, q + 1 columns, q >= t - 1): the base-q
      digits (c_0 .. c_{t-1}) of i are the coefficients of
      phi_i(x) = sum_r c_r x^r; column j < q = phi_i(e_j), column q = c_{t-1}
      (the evaluation "at infinity").  t distinct points (or t - 1 points and
      the leading coefficient) determine phi: a Vandermonde system.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .base2 import cp_shift_float
from .context import (IP_A, IP_B, IP_C, IP_D, IP_E, IP_F, IP_N, IP_RANDOMIZE, IP_TU_AUX, IP_TU_AUX2,
                      RAND_CORRELATED_MULTI_JITTER, RAND_CRANLEY_PATTERSON, RAND_JITTER, RAND_NONE)
from .hashing import M32, dim_key, hash2, permutation_element
from .stratified import stratum_value

# ---------------------------------------------------------------------------
# Python: field parameters and tables (once per configuration)


def prime_power(q: int):
    """(p, k) with q = p^k, p prime, k >= 1; None when q is not a prime power (or q < 2)."""
    q = int(q)
    if q < 2:
        return None
    p = next((d for d in range(2, int(q ** 0.5) + 1) if q % d == 0), q)
    k, r = 0, q
    while r % p == 0:
        r //= p
        k += 1
    return (p, k) if r == 1 else None


def integer_root(n: int, t: int):
    """q with q^t == n exactly, else None."""
    n, t = int(n), int(t)
    if n < 1 or t < 1:
        return None
    q = max(int(round(n ** (1.0 / t))), 1)
    for c in (q - 1, q, q + 1):
        if c >= 1 and c ** t == n:
            return c
    return None


def oa_sizes_near(n: int, t: int, min_q: int = 2):
    """The largest valid size q^t <= n and the smallest one > n (q a prime power
    >= min_q); either may be None.  For error messages."""
    below = above = None
    q = max(min_q, 2)
    while True:
        if prime_power(q):
            v = q ** t
            if v <= n:
                below = v
            else:
                above = v
                return below, above
        q += 1


def _poly_times_x(a, f, p):
    """Coefficients of x * a(x) mod the monic f(x) (lists low-to-high, len(a) = deg f)."""
    k = len(a)
    top = a[k - 1]
    out = [0] + a[:k - 1]
    return [(out[r] - top * f[r]) % p for r in range(k)]


def primitive_polynomial(p: int, k: int):
    """The lexicographically first monic primitive polynomial of degree k over Z_p,
    as its k low coefficients f_0..f_{k-1} (f(x) = x^k + sum f_r x^r), and the
    powers of x modulo it (the exp table, codes of x^0 .. x^(q-2)).

    x has order q - 1 in GF(p)[x]/f exactly when f is primitive (then f is
    irreducible and the quotient is the field GF(p^k); Lidl & Niederreiter,
    Thm. 3.16)."""
    q = p ** k
    for code in range(q):
        f = [(code // p ** r) % p for r in range(k)]
        if f[0] == 0:
            continue            # x divides f: not irreducible
        a = [1] + [0] * (k - 1)
        powers = []
        ok = True
        for e in range(q - 1):
            c = sum(d * p ** r for r, d in enumerate(a))
            if e > 0 and c == 1:
                ok = False      # order of x divides e < q - 1
                break
            powers.append(c)
            a = _poly_times_x(a, f, p)
        if ok and a == [1] + [0] * (k - 1):
            return f, powers
    raise AssertionError(f"no primitive polynomial of degree {k} over Z_{p}")   # cannot happen (Thm. 3.18)


def gf_tables(p: int, k: int):
    """(exp, log) uint32 tables of GF(p^k) in the code representation above:
    exp has 2(q - 1) entries (exp[e] = x^(e mod (q-1)), so log a + log b needs
    no reduction), log[c] for c != 0 (log[0] = 0, unused)."""
    q = p ** k
    _f, powers = primitive_polynomial(p, k)
    exp = np.array(powers + powers, dtype=np.uint32)
    log = np.zeros(q, dtype=np.uint32)
    log[np.array(powers, dtype=np.int64)] = np.arange(q - 1, dtype=np.uint32)
    return exp, log


# ---------------------------------------------------------------------------
# Numba: field arithmetic and array entries.  ``fld`` is a tuple
# (q, p, k, exp_offset, log_offset) into ``tu``.


@njit(cache=True, nogil=True, inline="always")
def gf_add(a, b, p, k):
    """a + b in GF(p^k) (codes as int64): digit-wise addition mod p."""
    if k == 1:
        s = a + b
        return s - p if s >= p else s
    if p == 2:
        return a ^ b
    out = np.int64(0)
    w = np.int64(1)
    for _ in range(k):
        d = a % p + b % p
        if d >= p:
            d -= p
        out += d * w
        w *= p
        a //= p
        b //= p
    return out


@njit(cache=True, nogil=True, inline="always")
def gf_mul(a, b, q, k, tu, off_exp, off_log):
    """a * b in GF(q), q = p^k: a residue product for k = 1, else x^(log a + log b)."""
    if a == 0 or b == 0:
        return np.int64(0)
    if k == 1:
        return (a * b) % q
    return np.int64(tu[off_exp + np.int64(tu[off_log + a]) + np.int64(tu[off_log + b])])


@njit(cache=True, nogil=True, inline="always")
def bose_entry(row, j, q, p, k, tu, off_exp, off_log):
    """Entry (row, j) of Bose's OA(q^2, q + 1, q, 2) (0 <= row < q^2, 0 <= j <= q)."""
    a0 = row // q
    a1 = row - a0 * q
    if j == 0:
        return a0
    if j == 1:
        return a1
    return gf_add(a0, gf_mul(j - 1, a1, q, k, tu, off_exp, off_log), p, k)


@njit(cache=True, nogil=True, inline="always")
def bush_entry(row, j, q, p, k, t, tu, off_exp, off_log):
    """Entry (row, j) of Bush's OA(q^t, q + 1, q, t): phi_row(e_j) for j < q,
    the leading coefficient c_{t-1} for j = q."""
    if j == q:
        for _ in range(t - 1):
            row //= q
        return row % q
    val = np.int64(0)
    pw = np.int64(1)                # e_j^r
    for _ in range(t):
        c = row % q
        row //= q
        val = gf_add(val, gf_mul(c, pw, q, k, tu, off_exp, off_log), p, k)
        pw = gf_mul(pw, j, q, k, tu, off_exp, off_log)
    return val


# ---------------------------------------------------------------------------
# Offsets (paper §4): from a level A of column j to a coordinate.

# Salts of the independent hash streams (arbitrary odd 64-bit constants).
_ROWKEY = np.uint64(0x7A3C1D5B9E2F4861)
_STRATUMKEY = np.uint64(0x51633E2D68BC21EB)
_SUBKEY = np.uint64(0x2E5BE93A4C1F7D05)
_JITKEY = np.uint64(0x6C8E9CF570932BD5)
_CPKEY = np.uint64(0x1B873593CC9E2D51)
_HALF = np.uint64(1) << np.uint64(31)


@njit(cache=True, nogil=True, inline="always")
def group_row(index, group, n, randomized, key):
    """Row of the OA copy of dimension group ``group`` used by sample ``index``:
    a random permutation of the n rows per (pixel key, group) when randomized;
    unrandomized, the identity for group 0 and a fixed (pixel-independent)
    permutation per later group, so padded groups are never copies of group 0."""
    if randomized:
        return np.int64(permutation_element(index, n, dim_key(key ^ _ROWKEY, group)))
    if group == 0:
        return np.int64(index)
    return np.int64(permutation_element(index, n, dim_key(_ROWKEY, group)))


@njit(cache=True, nogil=True, inline="always")
def centred(level, q):
    """Centre of stratum ``level`` of q: (level + 1/2) / q."""
    return stratum_value(level, q, _HALF)


@njit(cache=True, nogil=True, inline="always")
def permuted_level(level, q, dk):
    """pi_j(level): the random relabelling of column j's q levels (keeps the OA)."""
    return np.int64(permutation_element(level, q, dk ^ _STRATUMKEY))


@njit(cache=True, nogil=True, inline="always")
def jitter_u32(dk, row):
    """32 random bits for the in-cell jitter of (dimension key, row)."""
    return hash2(dk ^ _JITKEY, np.uint64(row)) & M32


@njit(cache=True, nogil=True, inline="always")
def jittered_value(level, q, dk, row):
    """Jittered offset: (pi_j(A) + xi) / q, xi uniform per point and dimension."""
    return stratum_value(permuted_level(level, q, dk), q, jitter_u32(dk, row))


@njit(cache=True, nogil=True, inline="always")
def multi_jittered_value(level, q, sub, nsub, correlated, dk, row):
    """Multi-jittered offset: (pi_j(A) * S + tau(B) + xi) / (q S), where ``sub`` = B
    takes each of the S = ``nsub`` values once among the points of stratum A, so
    the fine strata floor(x q S) are a permutation (Latin).  tau is one random
    permutation per (dimension, stratum) (multi-jittered) or one per dimension
    shared by all its strata (``correlated``: Kensler 2013)."""
    s = permuted_level(level, q, dk)
    sk = dk ^ _SUBKEY
    if not correlated:
        sk = dim_key(sk, level)
    sigma = np.int64(permutation_element(sub, nsub, sk))
    return stratum_value(s * nsub + sigma, q * nsub, jitter_u32(dk, row))


@njit(cache=True, nogil=True, inline="always")
def cp_key(dk):
    """Key of dimension key ``dk``'s Cranley-Patterson shift."""
    return dim_key(dk, _CPKEY)


# ---------------------------------------------------------------------------
# One coordinate of an OA sampler.  ``ip`` slots (set by ``store_params``):
# IP_A q, IP_B p, IP_C k (q = p^k), IP_D strength t, IP_E S = q^(t-1) (sub-strata
# per stratum), IP_F columns per copy (q + 1), IP_TU_AUX / IP_TU_AUX2 offsets of
# the exp / log tables in tu (k > 1 only).


def store_params(tables, q, t):
    """Write the field and array parameters of an OA(q^t, q + 1, q, t) into ``tables``."""
    p, k = prime_power(q)
    ip = tables.ip
    ip[IP_A], ip[IP_B], ip[IP_C], ip[IP_D] = q, p, k, t
    ip[IP_E] = q ** (t - 1)
    ip[IP_F] = q + 1
    if k > 1:
        exp, log = gf_tables(p, k)
        ip[IP_TU_AUX] = tables.add_u32(exp)
        ip[IP_TU_AUX2] = tables.add_u32(log)


@njit(cache=True, nogil=True, inline="always")
def oa_entry(ip, tu, row, j, bush):
    q = ip[IP_A]
    if bush:
        return bush_entry(row, j, q, ip[IP_B], ip[IP_C], ip[IP_D], tu, ip[IP_TU_AUX], ip[IP_TU_AUX2])
    return bose_entry(row, j, q, ip[IP_B], ip[IP_C], tu, ip[IP_TU_AUX], ip[IP_TU_AUX2])


@njit(cache=True, nogil=True, inline="always")
def sub_source(ip, tu, row, j, bush):
    """B of the multi-jittered offsets: a value in [0, S) that is distinct among
    the rows sharing column j's level.  Bose: the level in a partner column
    (pairs (0,1), (2,3), ...; strength 2 makes the q rows of a level see q
    distinct partner levels).  Bush: row div q = (c_1..c_{t-1}) for j < q (with
    phi(e_j) fixed, c_0 follows from them), row mod q^(t-1) = (c_0..c_{t-2}) for
    the leading-coefficient column j = q."""
    q = ip[IP_A]
    if bush:
        if j == q:
            return row % ip[IP_E]
        return row // q
    partner = j ^ 1
    if partner > q:
        partner = j - 1
    return oa_entry(ip, tu, row, partner, False)


@njit(cache=True, nogil=True, inline="always")
def oa_coordinate(ip, tu, row, j, dim, key, bush):
    """Coordinate of column j (global dimension ``dim``) of array row ``row``."""
    r = ip[IP_RANDOMIZE]
    q = ip[IP_A]
    level = oa_entry(ip, tu, row, j, bush)
    if r == RAND_NONE:
        return centred(level, q)
    dk = dim_key(key, dim)
    if r == RAND_CRANLEY_PATTERSON:
        return cp_shift_float(centred(level, q), cp_key(dk))
    if r == RAND_JITTER:
        return jittered_value(level, q, dk, row)
    return multi_jittered_value(level, q, sub_source(ip, tu, row, j, bush), ip[IP_E],
                                r == RAND_CORRELATED_MULTI_JITTER, dk, row)


@njit(cache=True, nogil=True, inline="always")
def oa_value(ip, tu, index, dim, key, bush):
    """Dimension ``dim`` of sample ``index``: column dim mod (q + 1) of the OA copy
    of group dim div (q + 1), at that group's row of the sample."""
    ncols = ip[IP_F]
    d = np.int64(dim)
    g = d // ncols
    row = group_row(np.int64(index), g, ip[IP_N], ip[IP_RANDOMIZE] != RAND_NONE, key)
    return oa_coordinate(ip, tu, row, d - g * ncols, d, key, bush)


@njit(cache=True, nogil=True, inline="always")
def oa_block(ip, tu, index, d0, count, key, bush, out):
    """out[c] = oa_value(..., d0 + c, ...) for c < count, one row shuffle per group."""
    ncols = ip[IP_F]
    randomized = ip[IP_RANDOMIZE] != RAND_NONE
    g_have = np.int64(-1)
    row = np.int64(0)
    for c in range(count):
        d = np.int64(d0) + c
        g = d // ncols
        if g != g_have:
            row = group_row(np.int64(index), g, ip[IP_N], randomized, key)
            g_have = g
        out[c] = oa_coordinate(ip, tu, row, d - g * ncols, d, key, bush)
