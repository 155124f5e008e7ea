"""Marsaglia's xorshift32 (Marsaglia 2003, "Xorshift RNGs", JSS 8(14), triple 13, 17, 5).

The all-zero state is a fixed point.  Seeding hashes (seed, pixel, sample
index) with SplitMix64 and keeps the low 32 bits; the one zero outcome is
remapped to the non-zero constant ``ZERO_STATE_REMAP`` — a seed never yields
the all-zero state.  Dimension d of a sample is the state after d + 1 steps,
so a path's numbers are consecutive outputs of one stream (O(d) per value).
"""
import numpy as np
from numba import njit

from .hashing import M32, hash2

ZERO_STATE_REMAP = np.uint64(0x6D2B79F5)
XORSHIFT_MAX_DIMS = 4096


@njit(cache=True, nogil=True, inline="always")
def xorshift32_step(x):
    x = np.uint64(x) & M32
    x ^= (x << np.uint64(13)) & M32
    x ^= x >> np.uint64(17)
    x ^= (x << np.uint64(5)) & M32
    return x


@njit(cache=True, nogil=True, inline="always")
def xorshift32_seed(key, index):
    s = hash2(key, index) & M32
    if s == np.uint64(0):
        s = ZERO_STATE_REMAP
    return s


@njit(cache=True, nogil=True)
def xorshift32_at(key, index, dim):
    x = xorshift32_seed(key, index)
    for _ in range(dim + 1):
        x = xorshift32_step(x)
    return x
