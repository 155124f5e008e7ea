"""Integer hashes, bit tricks and hash-based permutations shared by all samplers.

Every function is exact on ``uint64`` (32-bit results are masked explicitly,
because Numba widens sub-64-bit arithmetic), allocation-free and ``nogil``.
"""
import numpy as np
from numba import njit

M32 = np.uint64(0xFFFFFFFF)


@njit(cache=True, nogil=True, inline="always")
def mix64(x):
    """SplitMix64 finaliser (Steele, Lea, Flood 2014): a 64-bit bijective mixer."""
    x = np.uint64(x)
    x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


@njit(cache=True, nogil=True, inline="always")
def hash2(a, b):
    """Hash of two 64-bit words (order matters)."""
    return mix64(mix64(np.uint64(a) * np.uint64(0x9E3779B97F4A7C15) + np.uint64(0x632BE59BD9B4E019))
                 ^ np.uint64(b))


@njit(cache=True, nogil=True, inline="always")
def hash3(a, b, c):
    """Hash of three 64-bit words."""
    return hash2(hash2(a, b), c)


@njit(cache=True, nogil=True, inline="always")
def pixel_hash(seed, px, py):
    """Per-pixel decorrelation key: hash of (seed, px, py) (two SplitMix64 rounds)."""
    p = ((np.uint64(py) & M32) << np.uint64(32)) | (np.uint64(px) & M32)
    return mix64(mix64(p) ^ (np.uint64(seed) * np.uint64(0x9E3779B97F4A7C15) + np.uint64(0x632BE59BD9B4E019)))


@njit(cache=True, nogil=True, inline="always")
def dim_key(key, dim):
    """Key of dimension ``dim`` under the (already hashed) key ``key``: one round."""
    return mix64(np.uint64(key) ^ (np.uint64(dim) * np.uint64(0xD1B54A32D192ED03) + np.uint64(0x8CB92BA72F3D8DD7)))


@njit(cache=True, nogil=True, inline="always")
def reverse_bits32(v):
    """Reverse the 32 low bits of ``v`` (result < 2**32)."""
    v = np.uint64(v) & M32
    v = ((v >> np.uint64(1)) & np.uint64(0x55555555)) | ((v & np.uint64(0x55555555)) << np.uint64(1))
    v = ((v >> np.uint64(2)) & np.uint64(0x33333333)) | ((v & np.uint64(0x33333333)) << np.uint64(2))
    v = ((v >> np.uint64(4)) & np.uint64(0x0F0F0F0F)) | ((v & np.uint64(0x0F0F0F0F)) << np.uint64(4))
    v = ((v >> np.uint64(8)) & np.uint64(0x00FF00FF)) | ((v & np.uint64(0x00FF00FF)) << np.uint64(8))
    v = ((v >> np.uint64(16)) & np.uint64(0x0000FFFF)) | ((v & np.uint64(0x0000FFFF)) << np.uint64(16))
    return v & M32


@njit(cache=True, nogil=True)
def permutation_element(i, n, key):
    """Element ``i`` of a pseudo-random permutation of ``{0, ..., n-1}`` chosen by ``key``.

    A bijective hash on the smallest power-of-two range ``>= n`` followed by
    cycle walking until the result is ``< n`` (the construction of Kensler 2013,
    "Correlated Multi-Jittered Sampling", §3; pbrt-v4 ``PermutationElement``).
    The hash rounds here are our own: xorshift/odd-multiply steps restricted to
    the mask, each a bijection on ``[0, mask]``.
    """
    i = np.uint64(i)
    n = np.uint64(n)
    if n <= np.uint64(1):
        return np.uint64(0)
    w = n - np.uint64(1)
    w |= w >> np.uint64(1)
    w |= w >> np.uint64(2)
    w |= w >> np.uint64(4)
    w |= w >> np.uint64(8)
    w |= w >> np.uint64(16)
    w |= w >> np.uint64(32)
    k = mix64(np.uint64(key))
    k1 = k & w
    k2 = (k >> np.uint64(20)) | np.uint64(1)
    k3 = (k >> np.uint64(41)) & w
    while True:
        i = (i ^ k1) & w
        i = (i * k2) & w
        i ^= i >> np.uint64(3)
        i = (i * np.uint64(0x9E3779B1)) & w
        i ^= (i & w) >> np.uint64(5)
        i = (i + k3) & w
        i = (i * np.uint64(0xA3B195354A39B70D)) & w
        i ^= i >> np.uint64(7)
        if i < n:
            break
    return i


@njit(cache=True, nogil=True, inline="always")
def u32_to_unit(v):
    """32-bit integer -> float64 in [0, 1), exactly ``v / 2**32``."""
    return np.float64(np.uint64(v) & M32) * (1.0 / 4294967296.0)


# Largest float32 below 1 (0x1.fffffep-1): every sample value is clamped to it so
# that a float64 value stays < 1 when the renderer converts it to float32.
ONE_MINUS_EPS32 = 0.99999994039535522


@njit(cache=True, nogil=True, inline="always")
def clamp_unit(x):
    """Clamp to [0, ONE_MINUS_EPS32] (float32-safe below 1)."""
    if x > ONE_MINUS_EPS32:
        return ONE_MINUS_EPS32
    return x
