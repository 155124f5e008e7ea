"""Base-2 randomizations of 32-bit fixed-point values (digits = bits).

``v`` is the 32-bit integer whose bits are the first 32 binary digits of a
coordinate (bit 31 = the 1/2 digit).  Nested uniform (Owen 1995) scrambling
permutes digit ``k`` by a random permutation chosen by the digits above it; in
base 2 a permutation of {0, 1} is "flip or not", so the scramble is "flip bit
``k`` iff a hash of the higher bits (and the seed) says so".
"""
import numpy as np
from numba import njit

from .hashing import M32, mix64, reverse_bits32


@njit(cache=True, nogil=True, inline="always")
def lk_hash_vegdahl(x, seed):
    """Laine–Karras-style hash with Vegdahl's constants ("Building a Better LK Hash",
    psychopath.io, 2021, fixed version).  Every operation (x*even constant xor,
    add, odd multiply) only lets a bit depend on itself and lower bits."""
    x = np.uint64(x) & M32
    s = np.uint64(seed) & M32
    x ^= (x * np.uint64(0x3D20ADEA)) & M32
    x = (x + s) & M32
    x = (x * ((s >> np.uint64(16)) | np.uint64(1))) & M32
    x ^= (x * np.uint64(0x05526C56)) & M32
    x ^= (x * np.uint64(0x53A22864)) & M32
    return x


@njit(cache=True, nogil=True, inline="always")
def fast_owen_scramble(v, seed):
    """Hash-based nested uniform scramble (Burley 2020, "Practical Hash-based Owen
    Scrambling", JCGT 9(4)): reverse the bits so that "higher digits" become
    "lower bits", apply the LK hash, reverse back."""
    return owen_scramble_of_reversed(reverse_bits32(v), seed)


@njit(cache=True, nogil=True, inline="always")
def owen_scramble_of_reversed(rv, seed):
    """:func:`fast_owen_scramble` of v given rv = reverse_bits32(v): for callers
    that hold the bit-reversed integer already (reversal commutes with XOR, so a
    Sobol' point can be built reversed), one reversal instead of two."""
    return reverse_bits32(lk_hash_vegdahl(rv, seed))


@njit(cache=True, nogil=True)
def exact_owen_scramble(v, seed):
    """Reference nested uniform scramble, one hash per bit (pbrt-v4 ``OwenScrambler``,
    §8.7.3): bit 31 flips iff a seed hash is odd; bit 31-b flips iff bit 0 of
    hash(top b bits of v, seed, b) is set.  Each bit's flip depends only on the
    bits above it, with an independent-looking hash per tree node."""
    v = np.uint64(v) & M32
    s = np.uint64(seed)
    if mix64(s ^ np.uint64(0x5851F42D4C957F2D)) & np.uint64(1):
        v ^= np.uint64(1) << np.uint64(31)
    for b in range(1, 32):
        mask = (M32 << np.uint64(32 - b)) & M32
        node = (v & mask) | (np.uint64(b) << np.uint64(32))
        if mix64(node ^ mix64(s)) & np.uint64(1):
            v ^= np.uint64(1) << np.uint64(31 - b)
    return v


@njit(cache=True, nogil=True, inline="always")
def shuffle_index(i, seed, mask):
    """Owen-scramble an index (Burley 2020 §4): bit k of the result depends on bits
    >= k of ``i`` only, so every aligned block of 2^k indices maps onto an aligned
    block of 2^k indices.  ``mask`` = 2^m - 1 keeps the result inside [0, 2^m)."""
    return fast_owen_scramble(i, seed) & mask
