"""Halton sequence: dimension d is the radical inverse in the d-th prime base
(dimension 0 is van der Corput in base 2), with digit randomizations
(``radical_inverse``) and pbrt's global image-plane mapping.

Global mapping (pbrt-v3 §7.4.2): choose 2^j >= min(width, 128) and
3^k >= min(height, 128); the sequence covers a 2^j × 3^k pixel tile (pixel
coordinates are taken modulo 128, like pbrt's ``kMaxResolution``).  The first
index of pixel (x, y) solves i ≡ InvRadInv_2(x, j) (mod 2^j) and
i ≡ InvRadInv_3(y, k) (mod 3^k) by the Chinese remainder theorem; sample s of
the pixel is that index plus s · 2^j 3^k.  Every index visited lies in the
pixel; indices whose points fall outside the image are never produced (they
are "skipped" by construction).  The in-pixel offsets are Phi_2(i >> j) and
Phi_3(i // 3^k); dimensions 0 and 1 stay unscrambled under global mapping
(as in pbrt), dimensions >= 2 use one randomization for the whole image.
"""
import numpy as np
from numba import njit

from .context import (IP_A, IP_B, IP_C, IP_D, IP_E, RAND_CRANLEY_PATTERSON,
                      RAND_DIGIT_SHIFT, RAND_FAURE, RAND_NONE, RAND_OWEN, RAND_OWEN_EXACT,
                      RAND_PERMUTE_DIGITS)
from .base2 import cp_shift_float
from .hashing import clamp_unit
from .radical_inverse import (PERM_FAURE, PERM_NONE, PERM_OWEN, PERM_RANDOM, PERM_SHIFT,
                              inverse_radical_inverse, radical_inverse, scrambled_radical_inverse)

HALTON_TILE = 128


@njit(cache=True, nogil=True, inline="always")
def perm_mode(randomize):
    if randomize == RAND_DIGIT_SHIFT:
        return PERM_SHIFT
    if randomize == RAND_PERMUTE_DIGITS:
        return PERM_RANDOM
    if randomize == RAND_FAURE:
        return PERM_FAURE
    if randomize == RAND_OWEN or randomize == RAND_OWEN_EXACT:
        return PERM_OWEN
    return PERM_NONE


@njit(cache=True, nogil=True)
def randomized_radical_inverse(base, index, randomize, key):
    """Phi_base(index) under the sampler-level randomization id."""
    if randomize == RAND_NONE:
        return clamp_unit(radical_inverse(base, index))
    if randomize == RAND_CRANLEY_PATTERSON:
        return cp_shift_float(radical_inverse(base, index), key)
    return clamp_unit(scrambled_radical_inverse(base, index, perm_mode(randomize), key))


@njit(cache=True, nogil=True, inline="always")
def halton_global_index(ip, px, py, j):
    """Index of sample j of pixel (px, py) (pbrt-v3 HaltonSampler::GetIndexForSample)."""
    exp2 = ip[IP_A]
    exp3 = ip[IP_B]
    stride = np.uint64(ip[IP_C])
    if stride == np.uint64(1):
        return np.uint64(j)
    scale2 = np.uint64(1) << np.uint64(exp2)
    scale3 = stride // scale2
    x = np.uint64(px % HALTON_TILE)
    y = np.uint64(py % HALTON_TILE)
    off2 = inverse_radical_inverse(2, x, exp2)
    off3 = inverse_radical_inverse(3, y, exp3)
    inv2 = np.uint64(ip[IP_D])     # (stride / scale2)^-1 mod scale2
    inv3 = np.uint64(ip[IP_E])     # (stride / scale3)^-1 mod scale3
    o = (off2 * (stride // scale2) % stride) * inv2 % stride
    o = (o + (off3 * (stride // scale3) % stride) * inv3 % stride) % stride
    return o + np.uint64(j) * stride


@njit(cache=True, nogil=True, inline="always")
def halton_global_in_pixel(ip, index, dim):
    exp2 = ip[IP_A]
    stride = np.uint64(ip[IP_C])
    scale2 = np.uint64(1) << np.uint64(exp2)
    if dim == 0:
        return clamp_unit(radical_inverse(2, np.uint64(index) >> np.uint64(exp2)))
    return clamp_unit(radical_inverse(3, np.uint64(index) // (stride // scale2)))


def halton_global_params(width: int, height: int):
    """(exp2, exp3, stride, inv2, inv3) for the global mapping of a width×height image."""
    exp2, scale2 = 0, 1
    while scale2 < min(width, HALTON_TILE):
        exp2 += 1
        scale2 *= 2
    exp3, scale3 = 0, 1
    while scale3 < min(height, HALTON_TILE):
        exp3 += 1
        scale3 *= 3
    stride = scale2 * scale3
    inv2 = pow(stride // scale2, -1, scale2) if scale2 > 1 else 0
    inv3 = pow(stride // scale3, -1, scale3) if scale3 > 1 else 0
    return exp2, exp3, stride, inv2, inv3
