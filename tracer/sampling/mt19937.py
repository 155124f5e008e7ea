"""Mersenne Twister MT19937 (Matsumoto & Nishimura 1998, TOMACS 8(1)).

Two access modes:

* ``mt19937_fill``: the single stream of ``numpy.random.RandomState(seed)``
  (``init_genrand(seed)``; each double is ``(a * 2^26 + b) / 2^53`` from two
  outputs a >> 5, b >> 6, numpy's ``random_sample``), laid out row-major, so
  ``points("mt19937", n, d, seed=s)`` equals ``RandomState(s).random_sample((n, d))``.
* ``mt19937_at``: stateless, for the renderer: sample ``index`` of pixel p
  seeds its own generator with init_genrand(hash(seed, p, index) mod 2^32) and
  dimension d is the d-th double of that generator.  The first 227 outputs of a
  fresh state need only the initial state words i, i+1, i+397, so they are
  computed without a state array; hence 113 dimensions at most.
"""
import numpy as np
from numba import njit

from .hashing import M32

MT_N = 624
MT_M = 397
MT_MATRIX_A = np.uint64(0x9908B0DF)
MT19937_STATELESS_MAX_DIMS = 113


@njit(cache=True, nogil=True, inline="always")
def _temper(y):
    y ^= y >> np.uint64(11)
    y ^= (y << np.uint64(7)) & np.uint64(0x9D2C5680)
    y ^= (y << np.uint64(15)) & np.uint64(0xEFC60000)
    y ^= y >> np.uint64(18)
    return y & M32


@njit(cache=True, nogil=True, inline="always")
def _init_next(prev, i):
    return (np.uint64(1812433253) * (prev ^ (prev >> np.uint64(30))) + np.uint64(i)) & M32


@njit(cache=True, nogil=True, inline="always")
def _twist_word(a, b, c):
    y = (a & np.uint64(0x80000000)) | (b & np.uint64(0x7FFFFFFF))
    v = c ^ (y >> np.uint64(1))
    if y & np.uint64(1):
        v ^= MT_MATRIX_A
    return v


@njit(cache=True, nogil=True)
def mt19937_init(seed, mt):
    """init_genrand(seed) into the uint64[624] array ``mt``."""
    mt[0] = np.uint64(seed) & M32
    for i in range(1, MT_N):
        mt[i] = _init_next(mt[i - 1], i)


@njit(cache=True, nogil=True)
def _twist(mt):
    for i in range(MT_N):
        mt[i] = _twist_word(mt[i], mt[(i + 1) % MT_N], mt[(i + MT_M) % MT_N])


@njit(cache=True, nogil=True)
def mt19937_fill(seed, start, out):
    """Fill ``out`` (float64[n, d]) with the RandomState(seed) stream, skipping the
    first ``start`` rows."""
    mt = np.empty(MT_N, dtype=np.uint64)
    mt19937_init(seed, mt)
    pos = MT_N
    n, d = out.shape
    skip = np.int64(start) * d * 2
    total = skip + np.int64(n) * d * 2
    k = 0
    a = np.uint64(0)
    for t in range(total):
        if pos >= MT_N:
            _twist(mt)
            pos = 0
        y = _temper(mt[pos])
        pos += 1
        if t < skip:
            continue
        if (t - skip) % 2 == 0:
            a = y >> np.uint64(5)
        else:
            b = y >> np.uint64(6)
            out[k // d, k % d] = (np.float64(a) * 67108864.0 + np.float64(b)) * (1.0 / 9007199254740992.0)
            k += 1


@njit(cache=True, nogil=True, inline="always")
def _first_block_output(seed32, k):
    """Tempered output k (< 227) of a generator fresh from init_genrand(seed32)."""
    x = np.uint64(seed32) & M32
    wk = x
    wk1 = x
    wkm = x
    for i in range(1, k + MT_M + 1):
        x = _init_next(x, i)
        if i == k:
            wk = x
        if i == k + 1:
            wk1 = x
        if i == k + MT_M:
            wkm = x
    return _temper(_twist_word(wk, wk1, wkm))


@njit(cache=True, nogil=True)
def mt19937_at(seed32, dim):
    """Double number ``dim`` (< 113) of a generator fresh from init_genrand(seed32)."""
    a = _first_block_output(seed32, 2 * dim) >> np.uint64(5)
    b = _first_block_output(seed32, 2 * dim + 1) >> np.uint64(6)
    return (np.float64(a) * 67108864.0 + np.float64(b)) * (1.0 / 9007199254740992.0)
