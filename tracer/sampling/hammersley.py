"""Hammersley point set of N points: x_i = (i / N, Phi_2(i), Phi_3(i), Phi_5(i), ...).

Dimension 0 is i / N; dimension d >= 1 is Halton's dimension d - 1 (radical
inverse in the d-th prime base) with the same digit randomizations.  Dimension
0 is randomized in base 2 on its 32-bit fixed-point value floor(i · 2^32 / N)
(exact for N a power of two, where it equals the reversed-bits radical
inverse's companion), so for N = 2^m the pair (0, 1) stays a (0, m, 2)-net
under digit-shift, permute-digits and owen; Faure's sigma_2 is the identity.
"""
import numpy as np
from numba import njit

from .base2 import cp_shift_float, finish_u32
from .context import IP_N, IP_TU_PRIMES, RAND_CRANLEY_PATTERSON, RAND_FAURE, RAND_NONE
from .halton import randomized_radical_inverse
from .hashing import clamp_unit, dim_key

HAMMERSLEY_MAX_DIMS = 1001


@njit(cache=True, nogil=True, inline="always")
def hammersley_value(ip, tu, idx, d, r, key):
    dk = dim_key(key, np.uint64(d))
    if d == 0:
        n = np.uint64(ip[IP_N])
        if r == RAND_NONE or r == RAND_FAURE:
            return clamp_unit(np.float64(idx) / np.float64(n))
        if r == RAND_CRANLEY_PATTERSON:
            return cp_shift_float(np.float64(idx) / np.float64(n), dk)
        # idx < n <= 2^32: idx * 2^32 fits in 64 bits
        v = (np.uint64(idx) << np.uint64(32)) // n
        return finish_u32(v, r, dk)
    base = np.uint64(tu[ip[IP_TU_PRIMES] + d - 1])
    return randomized_radical_inverse(base, idx, r, dk)
