"""Finishing a base-2 (32-bit fixed-point) coordinate: randomization and the
conversion to a float64 in [0, 1) that stays < 1 in float32."""
import numpy as np
from numba import njit

from .context import (RAND_CRANLEY_PATTERSON, RAND_DIGIT_SHIFT, RAND_PERMUTE_DIGITS, RAND_OWEN,
                      RAND_OWEN_EXACT)
from .hashing import M32, clamp_unit, u32_to_unit
from .owen import exact_owen_scramble, fast_owen_scramble

_M53 = np.uint64((1 << 53) - 1)


@njit(cache=True, nogil=True, inline="always")
def scramble_u32(v, mode, key):
    """Digit (bit) randomization of the 32-bit fixed-point value ``v``.

    digit-shift: XOR with random bits (a random digital shift).  permute-digits:
    in base 2 a permutation of {0, 1} per digit is "swap or not", i.e. also an
    XOR, so it equals digit-shift.  owen: hash-based nested scramble.
    owen-exact: the per-bit reference nested scramble.  Others: unchanged.
    """
    if mode == RAND_DIGIT_SHIFT or mode == RAND_PERMUTE_DIGITS:
        return (np.uint64(v) ^ key) & M32
    if mode == RAND_OWEN:
        return fast_owen_scramble(v, key & M32)
    if mode == RAND_OWEN_EXACT:
        return exact_owen_scramble(v, key)
    return np.uint64(v) & M32


@njit(cache=True, nogil=True, inline="always")
def finish_u32(v, mode, key):
    """Randomize and convert to float64 in [0, ONE_MINUS_EPS32].

    Cranley–Patterson adds a 53-bit random shift modulo 1 exactly in integers
    (the sum of the 32-bit value and the shift is formed on 53 bits)."""
    if mode == RAND_CRANLEY_PATTERSON:
        w = ((np.uint64(v) << np.uint64(21)) + (key >> np.uint64(11))) & _M53
        return clamp_unit(np.float64(w) * (1.0 / 9007199254740992.0))
    return clamp_unit(u32_to_unit(scramble_u32(v, mode, key)))


@njit(cache=True, nogil=True, inline="always")
def cp_shift_float(x, key):
    """(x + shift) mod 1 for a float64 x in [0, 1) and a 53-bit shift from ``key``."""
    s = np.float64(key >> np.uint64(11)) * (1.0 / 9007199254740992.0)
    y = x + s
    if y >= 1.0:
        y -= 1.0
    return clamp_unit(y)
