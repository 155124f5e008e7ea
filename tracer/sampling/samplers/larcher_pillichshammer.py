"""Larcher–Pillichshammer (0, m, 2)-net and the Grünschloß–Keller third
coordinate: a (0, m, 3)-net in base 2 of N = 2^m points (as Samplin' Safari's
"LP-GK" sampler).

Digital construction in base 2 (row r = output bit of weight 2^-(r+1),
column k = bit k of the index i < N):

* coordinate 0: i / N (the reversed identity, as in the Hammersley set);
* coordinate 1: Larcher & Pillichshammer's matrix C[r, k] = 1 iff r <= k (upper
  triangular, all ones): bit r is the XOR of the index bits k >= r, i.e. the
  inverse Gray code of i read in reverse (Larcher, Pillichshammer 2001,
  "Walsh series analysis of the L2-discrepancy of symmetrisized point sets",
  Monatsh. Math. 132, 1-18);
* coordinate 2: Grünschloß & Keller's matrix C[r, k] = binom(k+1, r+1) mod 2
  (column k: the coefficients of (1 + x)^(k+1) without the leading one),
  which completes the LP net to a (0, m, 3)-net for every m (Grünschloß,
  Keller 2009, "(t, m, s)-Nets and Maximized Minimum Distance, Part II",
  MCQMC 2008; Samplin' Safari ``GruenschlossKellerRIU``).  ``build`` derives its
  32 columns from the binomials; s = 3 is the most a t = 0 net in base 2 can have.

Coordinates are 32-bit fixed point (N <= 2^31).  The set needs n = N, a power
of two.

Dimensions beyond 3 (Samplin' Safari's padding): dimensions come in triples
(3g, 3g+1, 3g+2); triple g >= 1 is the same net at the index pi_g(i), pi_g a
uniformly random permutation of [0, N) keyed by the pixel, the seed and g
(:func:`tracer.sampling.hashing.permutation_element`), so every triple is
the whole (0, m, 3)-net and triples are decorrelated.  Under ``none`` the
permutations are fixed (keyed by g only), the same for every seed and pixel.

Randomizations (per pixel and dimension, :func:`tracer.sampling.base2.finish_u32`):
``owen`` (default; hash-based nested scrambling, Burley 2020), ``owen-exact``
(one hash per tree node), ``digit-shift`` (random XOR), ``none``.  All are
bijections of the elementary intervals of every shape, so every randomized
triple is a (0, m, 3)-net too.
"""
from math import comb

import numpy as np
from numba import njit

from ..catalogue import SamplerInfo
from ..base2 import finish_u32
from ..context import IP_A, IP_N, IP_RANDOMIZE, IP_TU_AUX, RAND_NONE
from ..hashing import M32, dim_key, hash2, mix64, permutation_element_mixed, reverse_bits32
from ..sobol import inverse_gray_code

INFO = SamplerInfo(
    name="larcher-pillichshammer", family="sobol", sid=17, kind="set",
    randomizations=("owen", "owen-exact", "digit-shift", "none"), default="owen",
    mappings=("per-pixel",), max_dims=65536, max_index=1 << 31,
    summary="Larcher-Pillichshammer (0,m,2)-net (i/N, LP) with the Grunschloss-Keller third coordinate: "
            "a (0,m,3)-net in base 2, n a power of two",
    padding="triples (3g, 3g+1, 3g+2): the same net at an index permuted per triple (uniform random "
            "permutation keyed by pixel, seed and triple), as Samplin' Safari",
    label="Larcher-Pillichshammer",
    description="Larcher-Pillichshammer (0,m,2)-net plus the Grunschloss-Keller third dimension "
                "((0,m,3)-net, n a power of two)",
    reference="Larcher, Pillichshammer 2001, Walsh series analysis of the L2-discrepancy of symmetrisized "
              "point sets; Grunschloss, Keller 2009, (t,m,s)-Nets and Maximized Minimum Distance, Part II",
)

_GROUP_SALT = np.uint64(0x94D049BB133111EB)
_FIXED_KEY = np.uint64(0x6A09E667F3BCC909)


def gk_columns(bits: int = 32) -> np.ndarray:
    """Grünschloß–Keller generator columns as 32-bit words: bit 31 - r of
    column k is binom(k+1, r+1) mod 2."""
    cols = np.zeros(bits, dtype=np.uint32)
    for k in range(bits):
        cols[k] = sum(1 << (31 - r) for r in range(min(k + 1, 32)) if comb(k + 1, r + 1) % 2)
    return cols


def build(cfg, tables):
    n = cfg.n
    if n < 1 or n & (n - 1) or n > 1 << 31:
        raise ValueError(f"sampler {cfg.name!r} needs n (samples per pixel) to be a power of two "
                         f"<= 2^31, got {n}")
    tables.ip[IP_A] = n.bit_length() - 1
    tables.ip[IP_TU_AUX] = tables.add_u32(gk_columns())


@njit(cache=True, nogil=True, inline="always")
def lp_u32(i):
    """Larcher–Pillichshammer coordinate: bit r (weight 2^-(r+1)) = XOR of the index bits k >= r."""
    return reverse_bits32(inverse_gray_code(np.uint64(i) & M32))


@njit(cache=True, nogil=True, inline="always")
def gk_u32(tu, off, i):
    """Grünschloß–Keller coordinate: XOR of the columns of the index's set bits."""
    v = np.uint64(0)
    a = np.uint64(i)
    k = off
    while a != np.uint64(0):
        if a & np.uint64(1):
            v ^= np.uint64(tu[k])
        a >>= np.uint64(1)
        k += 1
    return v


@njit(cache=True, nogil=True, inline="always")
def coordinate_u32(ip, tu, i, c):
    """Coordinate c (0, 1, 2) of point i as 32-bit fixed point."""
    if c == 0:
        return (np.uint64(i) << np.uint64(32 - ip[IP_A])) & M32
    if c == 1:
        return lp_u32(i)
    return gk_u32(tu, ip[IP_TU_AUX], i)


@njit(cache=True, nogil=True, inline="always")
def triple_index(ip, index, g, key):
    """The index of triple g: i itself for g = 0, else pi_g(i)."""
    if g == 0:
        return np.uint64(index)
    if ip[IP_RANDOMIZE] == RAND_NONE:
        gk = mix64(_FIXED_KEY + np.uint64(g) * _GROUP_SALT)
    else:
        gk = hash2(key ^ _GROUP_SALT, np.uint64(g))
    return permutation_element_mixed(index, ip[IP_N], gk)


@njit(cache=True, nogil=True)
def value(ip, tu, tf, px, py, index, dim, key):
    g = dim // 3
    i = triple_index(ip, index, g, key)
    v = coordinate_u32(ip, tu, i, dim - 3 * g)
    return finish_u32(v, ip[IP_RANDOMIZE], dim_key(key, dim))


@njit(cache=True, nogil=True)
def block(ip, tu, tf, px, py, index, d0, count, key, out):
    g = np.int64(-1)
    i = np.uint64(0)
    mode = ip[IP_RANDOMIZE]
    for k in range(count):
        d = d0 + k
        if d // 3 != g:
            g = d // 3
            i = triple_index(ip, index, g, key)      # once per triple
        out[k] = finish_u32(coordinate_u32(ip, tu, i, d - 3 * g), mode, dim_key(key, d))


def net_matrices(cfg, m):
    """(the three m x m matrices for N = 2^m points, base 2), for
    :func:`tracer.sampling.net_quality.generator_matrices`: i / N (digit r is index bit
    m - 1 - r), the XOR of the index bits k >= r, and the Gray-Kronecker columns."""
    if m > 31:
        raise ValueError(f"m = {m}: larcher-pillichshammer has at most 2^31 points")
    c0 = np.zeros((m, m), dtype=np.int64)
    for r in range(m):
        c0[r, m - 1 - r] = 1
    c1 = np.triu(np.ones((m, m), dtype=np.int64))
    cols = gk_columns().astype(np.int64)
    c2 = np.zeros((m, m), dtype=np.int64)
    for r in range(m):
        for k in range(m):
            c2[r, k] = (int(cols[k]) >> (31 - r)) & 1         # bit 31 - r of column k
    return np.stack([c0, c1, c2]), 2
