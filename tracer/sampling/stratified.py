"""Strata shared by the stratified samplers (``stratified``, ``latin-hypercube``,
``cmj``, the orthogonal arrays): the value inside stratum k of n, centred,
jittered or Cranley–Patterson shifted, and the most square factorisation of n.
"""
import numpy as np
from numba import njit

from .base2 import cp_shift_float
from .context import RAND_CRANLEY_PATTERSON, RAND_NONE
from .hashing import M32, clamp_unit, hash2

_HALF = np.uint64(1) << np.uint64(31)


@njit(cache=True, nogil=True, inline="always")
def stratum_value(k, count, u32):
    """(k + u32 / 2^32) / count, strictly inside stratum k of ``count`` (k < 2^21)."""
    return clamp_unit((np.float64(k) * 4294967296.0 + np.float64(u32))
                      / (np.float64(count) * 4294967296.0))


@njit(cache=True, nogil=True, inline="always")
def jittered(k, count, r, key, sample):
    """Stratum k of ``count`` under randomization r: jitter (uniform in the
    stratum, drawn from a hash of (key, sample), so every sample of a set has
    its own jitter), centre, or centre + one Cranley–Patterson shift per key."""
    if r == RAND_NONE:
        return stratum_value(k, count, _HALF)
    if r == RAND_CRANLEY_PATTERSON:
        return cp_shift_float(stratum_value(k, count, _HALF), key)
    return stratum_value(k, count, hash2(key, np.uint64(sample)) & M32)


def most_square_factors(n: int):
    """(kx, ky) with kx * ky = n, kx <= ky, kx as large as possible."""
    kx = int(n ** 0.5)
    while kx > 1 and n % kx:
        kx -= 1
    return max(kx, 1), n // max(kx, 1)
