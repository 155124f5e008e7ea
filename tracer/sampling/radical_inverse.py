"""Radical inverses in base b, plain and digit-scrambled, exact on 64-bit integers.

Phi_b(i) = sum_k d_k(i) b^-(k+1) for the base-b digits d_k of i (the van der
Corput sequence in base 2; Halton's coordinates in the i-th prime base).

The index is never routed through a float.  Digits are extracted with integer
division (a float reciprocal only *estimates* the quotient, which is then
corrected in integers, so the digits are exact).  The digits are accumulated
into the integer R = sum_k d_k b^(K-1-k) and B = b^K; while B <= 2^53 both are
exact doubles and R / B is the exact rational rounded once (always the case for
indices below 2^53 / b, i.e. everything a renderer or test draws).  For larger
indices (up to 2^64 - 1) the first J digits (b^J <= 2^53) give R exactly and
the remaining digits give the tail t = Phi_b(i // b^J) < 1, also exact; the
result (R + t) / B is rounded twice (within one ulp).

Scrambled radical inverses permute each digit position k with a permutation
pi_k of {0..b-1} and keep permuting the (zero) digits above the index's
leading digit, because pi_k(0) != 0 in general (pbrt-v2#52): digits are
generated until b^K would exceed 2^53, so every value is R / B rounded once.
"""
import numpy as np
from numba import njit

from .hashing import (FY_PACK_MAX_N, FY_PACKED_PER_WORD, FY_PACKED_RANGE, M32, STREAM_STRIDE, accepted_word,
                      fisher_yates_from_word, mix64, permutation_element_mixed, reverse_bits32)
from .faure import faure_element

TWO53 = np.uint64(1) << np.uint64(53)

# Digit-permutation modes (shared by halton, hammersley and the base-2 paths).
PERM_NONE = 0
PERM_SHIFT = 1      # digit-wise addition of a random digit mod b (XOR in base 2)
PERM_RANDOM = 2     # an independent random permutation per digit position
PERM_FAURE = 3      # Faure's sigma_b at every digit
PERM_OWEN = 4       # nested: permutation chosen by the higher digits


@njit(cache=True, nogil=True, inline="always")
def divmod_u64(a, b, inv_b):
    """Exact (a // b, a % b) for uint64 a and small b, via a corrected float estimate."""
    if a < TWO53:
        q = np.uint64(np.float64(a) * inv_b)
        # the estimate is off by at most one either way
        qb = q * b
        if qb > a:
            q -= np.uint64(1)
        elif a - qb >= b:
            q += np.uint64(1)
        return q, a - q * b
    q = a // b
    return q, a - q * b


@njit(cache=True, nogil=True)
def radical_inverse(base, i):
    """Phi_base(i) for uint64 ``i`` (see module doc for the rounding)."""
    b = np.uint64(base)
    a = np.uint64(i)
    inv_b = 1.0 / np.float64(base)
    r = np.uint64(0)
    B = np.uint64(1)
    limit = TWO53 // b
    while a != np.uint64(0) and B <= limit:
        a, d = divmod_u64(a, b, inv_b)
        r = r * b + d
        B = B * b
    if a == np.uint64(0):
        return np.float64(r) / np.float64(B)
    # More digits than fit: value = (r + Phi_b(a)) / B, Phi_b(a) < 1; here
    # a < 2^64 / b^J < 2^11 b, so the tail's own digits fit exactly.
    r2 = np.uint64(0)
    B2 = np.uint64(1)
    while a != np.uint64(0):
        a, d = divmod_u64(a, b, inv_b)
        r2 = r2 * b + d
        B2 = B2 * b
    tail = np.float64(r2) / np.float64(B2)
    return (np.float64(r) + tail) / np.float64(B)


@njit(cache=True, nogil=True)
def inverse_radical_inverse(base, inverse, n_digits):
    """The index i < base^n_digits whose n_digits-digit radical inverse is
    inverse / base^n_digits (pbrt-v3 §7.4.2 ``InverseRadicalInverse``)."""
    b = np.uint64(base)
    inv = np.uint64(inverse)
    index = np.uint64(0)
    for _ in range(n_digits):
        d = inv % b
        inv = inv // b
        index = index * b + d
    return index


@njit(cache=True, nogil=True, inline="always")
def _base2_mask(key):
    """53 random bits: in base 2 digit k (k = 0 the 1/2 digit) of a shift or a
    per-digit permutation is "flip iff bit 52 - k of this mask is set"."""
    return mix64(key ^ np.uint64(0xA0761D6478BD642F)) >> np.uint64(11)


_DIGIT_SALT = np.uint64(0x7C3F1A2B5D9E8F61)
_NODE_MUL = np.uint64(0xC2B2AE3D27D4EB4F)


@njit(cache=True, nogil=True, inline="always")
def digit_permutation_key(kd, k):
    """Key of the permutation of digit position ``k`` (permute-digits): the
    stream of ``kd`` from word k * 2^16 on (see ``permutation_element_mixed``)."""
    return np.uint64(kd) + np.uint64(k) * STREAM_STRIDE


@njit(cache=True, nogil=True, inline="always")
def owen_node_key(kd, k, q):
    """Key of the Owen-tree node at digit position ``k`` reached by the input
    digits ``q`` = i mod b^k (< 2^53): distinct nodes give distinct keys
    ((q << 6) | k is injective for k < 64, the odd multiply and the mixer are
    bijections)."""
    node = (np.uint64(q) << np.uint64(6)) | np.uint64(k)
    return mix64(np.uint64(kd) ^ (node * _NODE_MUL))


@njit(cache=True, nogil=True)
def _ri_packed(b, a, kd):
    """Permute-digits in a base b <= FY_PACK_MAX_N: digit k's Fisher–Yates
    shuffle takes its b - 1 draws from the shared stream of ``kd``,
    FY_PACKED_PER_WORD[b] digits per accepted word (independent, exactly
    uniform permutations)."""
    inv_b = 1.0 / np.float64(b)
    limit = TWO53 // b
    nb = np.int64(b)
    per_word = FY_PACKED_PER_WORD[nb]
    word_range = FY_PACKED_RANGE[nb]
    left = 0
    w = 0
    u = np.uint64(0)
    r = np.uint64(0)
    B = np.uint64(1)
    d = np.uint64(0)
    while B <= limit:
        if a != np.uint64(0):
            a, d = divmod_u64(a, b, inv_b)
        else:
            d = np.uint64(0)
        if left == 0:
            u = accepted_word(kd, w, word_range)
            w += 1
            left = per_word
        pd, u = fisher_yates_from_word(np.int64(d), nb, u)
        left -= 1
        r = r * b + np.uint64(pd)
        B = B * b
    return np.float64(r) / np.float64(B)


@njit(cache=True, nogil=True)
def _ri_permuted(b, a, kd):
    """Permute-digits in a base b > FY_PACK_MAX_N: digit k permuted by its own
    permutation, key ``digit_permutation_key(kd, k)``."""
    inv_b = 1.0 / np.float64(b)
    limit = TWO53 // b
    r = np.uint64(0)
    B = np.uint64(1)
    k = 0
    d = np.uint64(0)
    while B <= limit:
        if a != np.uint64(0):
            a, d = divmod_u64(a, b, inv_b)
        else:
            d = np.uint64(0)
        r = r * b + permutation_element_mixed(d, b, digit_permutation_key(kd, k))
        B = B * b
        k += 1
    return np.float64(r) / np.float64(B)


@njit(cache=True, nogil=True)
def _ri_owen(b, a, kd):
    """Nested (Owen) scrambling: digit k permuted by the permutation of its
    Owen-tree node, ``owen_node_key(kd, k, i mod b^k)``."""
    inv_b = 1.0 / np.float64(b)
    limit = TWO53 // b
    r = np.uint64(0)
    q = np.uint64(0)            # the input digits consumed so far: i mod b^k
    B = np.uint64(1)
    k = 0
    d = np.uint64(0)
    while B <= limit:
        if a != np.uint64(0):
            a, d = divmod_u64(a, b, inv_b)
        else:
            d = np.uint64(0)
        r = r * b + permutation_element_mixed(d, b, owen_node_key(kd, k, q))
        q += d * B
        B = B * b
        k += 1
    return np.float64(r) / np.float64(B)


@njit(cache=True, nogil=True)
def _ri_shift_or_faure(b, a, mode, key):
    """Digit-shift (digit k plus a hashed digit mod b; the shift is a 64-bit
    hash mod b, bias < b / 2^64), Faure's sigma_b, or no permutation."""
    inv_b = 1.0 / np.float64(b)
    limit = TWO53 // b
    r = np.uint64(0)
    B = np.uint64(1)
    k = 0
    d = np.uint64(0)
    while B <= limit:
        if a != np.uint64(0):
            a, d = divmod_u64(a, b, inv_b)
        else:
            if mode != PERM_SHIFT:
                break                       # sigma(0) = 0: the rest is zero
            d = np.uint64(0)
        if mode == PERM_SHIFT:
            t = d + mix64(key ^ (np.uint64(k) * np.uint64(0xD6E8FEB86659FD93))) % b
            d = t - b if t >= b else t
        elif mode == PERM_FAURE:
            d = faure_element(b, d)
        r = r * b + d
        B = B * b
        k += 1
    return np.float64(r) / np.float64(B)


@njit(cache=True, nogil=True)
def scrambled_radical_inverse(base, i, mode, key):
    """Phi_base(i) with each digit position permuted according to ``mode``.

    ``key`` selects the random permutations (derived from seed, dimension and
    pixel by the caller).  Every random permutation is uniform over S_b, and
    those of different digit positions (permute-digits) or Owen-tree nodes
    (owen) are independent, given ideal hash words
    (:func:`tracer.sampling.hashing.permutation_element`).  Owen (nested) mode
    keys the permutation of digit k by its node of the Owen tree, i.e. by k
    and the input digits d_0 .. d_{k-1} above it (Owen 1995); pbrt-v4 (§8.6.3,
    ``OwenScrambledRadicalInverse``) keys by the already permuted digits,
    which name the same node because each node's permutation is a bijection.
    Each mode has its own digit loop (a shared loop with a per-digit mode
    switch ran several times slower in Numba).
    """
    b = np.uint64(base)
    a = np.uint64(i)
    key = np.uint64(key)
    if b == np.uint64(2) and (mode == PERM_SHIFT or mode == PERM_RANDOM):
        # Same digits as the loop below, all 53 at once: the reversed index
        # (digit k of i at bit 52 - k) XOR the flip mask.
        rev = (reverse_bits32(a & M32) << np.uint64(32)) | reverse_bits32(a >> np.uint64(32))
        return np.float64((rev >> np.uint64(11)) ^ _base2_mask(key)) * (1.0 / 9007199254740992.0)
    if mode == PERM_RANDOM:
        if b <= np.uint64(FY_PACK_MAX_N):
            return _ri_packed(b, a, mix64(key ^ _DIGIT_SALT))
        return _ri_permuted(b, a, mix64(key ^ _DIGIT_SALT))
    if mode == PERM_OWEN:
        return _ri_owen(b, a, mix64(key ^ _DIGIT_SALT))
    return _ri_shift_or_faure(b, a, mode, key)
