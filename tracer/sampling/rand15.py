"""A deliberately bad C-library ``rand()``: the sample implementation printed in the
C standard (ISO C, 7.22.2.2): next = next * 1103515245 + 12345 (mod 2^32),
rand() = (next / 65536) % 32768, i.e. RAND_MAX = 32767.

Only 15 bits per value (32768 distinct values), an LCG with a power-of-two
modulus whose low bits have short periods, and consecutive outputs that fall on
few hyperplanes — the reasons "stay away from rand()".  Stream per pixel:
srand(hash(seed, pixel)); number (index, dim) is output index * 256 + dim,
reached by LCG jump-ahead.  Samples therefore share one 2^32-periodic stream
and 256 is the maximum dimension count.
"""
import numpy as np
from numba import njit

from .hashing import M32

RAND15_MULT = np.uint64(1103515245)
RAND15_INC = np.uint64(12345)
RAND15_MAX_DIMS = 256


@njit(cache=True, nogil=True, inline="always")
def rand15_output(state):
    return (np.uint64(state) >> np.uint64(16)) & np.uint64(0x7FFF)


@njit(cache=True, nogil=True)
def rand15_at(seed32, position):
    """Value of rand() number ``position`` (0-based) after srand(seed32)."""
    acc_mult = np.uint64(1)
    acc_plus = np.uint64(0)
    cur_mult = RAND15_MULT
    cur_plus = RAND15_INC
    d = np.uint64(position) + np.uint64(1)
    while d > np.uint64(0):
        if d & np.uint64(1):
            acc_mult = (acc_mult * cur_mult) & M32
            acc_plus = (acc_plus * cur_mult + cur_plus) & M32
        cur_plus = ((cur_mult + np.uint64(1)) * cur_plus) & M32
        cur_mult = (cur_mult * cur_mult) & M32
        d = d >> np.uint64(1)
    state = (acc_mult * (np.uint64(seed32) & M32) + acc_plus) & M32
    return rand15_output(state)
