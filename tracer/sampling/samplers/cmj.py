"""Correlated multi-jittered sampling (Kensler 2013, "Correlated Multi-Jittered
Sampling", Pixar Technical Memo 13-01).

N = m·n samples on an m×n grid of cells (m·n the most square factorisation,
m <= n).  Sample s (after a random permutation of the index, Kensler §5) sits
in cell (s mod m, s div m); inside it, the x sub-stratum is the permuted row
index and the y sub-stratum the permuted column index, with *one* permutation
for all rows and one for all columns ("correlated"), then a jitter:

    x = (col + (perm_y(row) + jx) / n) / m,   y = (row + (perm_x(col) + jy) / m) / n.

Every cell holds one point and every one of the N columns and N rows of width
1/N holds one point (the Latin / N-rooks property).  Pairs of dimensions
(2p, 2p+1) use independent permutations and jitters keyed by (pixel, pair,
seed).  Randomizations as for ``stratified``: ``jitter`` (default),
``cranley-patterson``, ``none`` (canonical arrangement, centred).
"""
import numpy as np
from numba import njit

from ..catalogue import SamplerInfo
from ..context import IP_A, IP_B, IP_N, IP_RANDOMIZE, RAND_NONE
from ..hashing import dim_key, permutation_element
from ..stratified import jittered, most_square_factors

INFO = SamplerInfo(
    name="cmj", sid=10, kind="set", randomizations=("jitter", "cranley-patterson", "none"),
    default="jitter", mappings=("per-pixel",), max_dims=1 << 16, max_index=1 << 21,
    summary="Kensler's correlated multi-jittered m×n set",
    padding="pairs (2p, 2p+1): independent permutations and jitter per pair",
    label="Correlated Multi-Jittered", description="Kensler's correlated multi-jittered 2D sets",
    reference="Kensler 2013, Correlated Multi-Jittered Sampling (Pixar TM 13-01)",
)


def build(cfg, tables):
    if cfg.n >= 1 << 21:
        raise ValueError(f"sampler {cfg.name!r} supports n < 2^21 samples per pixel, got {cfg.n}")
    tables.ip[IP_A], tables.ip[IP_B] = most_square_factors(cfg.n)
    tables.custom_index = False


@njit(cache=True, nogil=True)
def value(ip, tu, tf, px, py, index, dim, key):
    idx = index
    d = dim
    r = ip[IP_RANDOMIZE]
    big_n = np.uint64(ip[IP_N])
    m = np.uint64(ip[IP_A])
    n = np.uint64(ip[IP_B])
    pk = dim_key(key, np.uint64(d >> 1))
    s = np.uint64(idx)
    if r != RAND_NONE:
        s = permutation_element(s, big_n, pk ^ np.uint64(0x51633E2D))
    col = s % m
    row = s // m
    ck = dim_key(pk, np.uint64(d & 1))
    if d & 1:
        sx = col
        if r != RAND_NONE:
            sx = permutation_element(col, m, pk ^ np.uint64(0x68BC21EB))
        return jittered(row * m + sx, big_n, r, ck, row * m + sx)
    sy = row
    if r != RAND_NONE:
        sy = permutation_element(row, n, pk ^ np.uint64(0x02E5BE93))
    return jittered(col * n + sy, big_n, r, ck, col * n + sy)
