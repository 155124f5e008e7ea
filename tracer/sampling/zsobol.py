"""ZSobol (Ahmed & Wonka 2020, "Screen-Space Blue-Noise Diffusion of Monte Carlo
Sampling Error via Hierarchical Ordering of Pixels", SIGGRAPH Asia; pbrt-v4
§8.7.7 ZSobolSampler).

One Sobol' sequence over the whole image: the sample index of sample j of pixel
(x, y) starts from the Morton code M = (Morton(x, y) << log2 spp) | j.  Its
base-4 digits, from the most significant, are each replaced by one of the 24
permutations of {0, 1, 2, 3}, chosen by a hash of the higher digits and the
dimension (an odd log2 spp ends with one binary digit flipped by a hash bit).
Neighbouring pixels so get different but complementary parts of the sequence,
which spreads the error as blue noise.  Pair p of dimensions evaluates Sobol'
dimensions 0 and 1 at the permuted index with per-pair, per-coordinate Owen
seeds.  A set: n (spp) must be a power of two; the index (2·log2 res + log2 spp
bits, res = max(width, height) rounded up to a power of two) must fit 32 bits.
Randomizations: ``owen`` (default), ``owen-exact``, ``digit-shift``, ``none``.
"""
import numpy as np
from numba import njit

from .base2 import finish_u32
from .context import IP_A, IP_B, IP_SEED, IP_TU_AUX, IP_TU_SOBOL_BYTES
from .hashing import M32, dim_key, hash2, mix64
from .sobol import sobol_u32_tables


@njit(cache=True, nogil=True, inline="always")
def morton2(x, y):
    """Interleave the low 16 bits of x (even bits) and y (odd bits)."""
    x = np.uint64(x) & np.uint64(0xFFFF)
    y = np.uint64(y) & np.uint64(0xFFFF)
    x = (x | (x << np.uint64(8))) & np.uint64(0x00FF00FF)
    x = (x | (x << np.uint64(4))) & np.uint64(0x0F0F0F0F)
    x = (x | (x << np.uint64(2))) & np.uint64(0x33333333)
    x = (x | (x << np.uint64(1))) & np.uint64(0x55555555)
    y = (y | (y << np.uint64(8))) & np.uint64(0x00FF00FF)
    y = (y | (y << np.uint64(4))) & np.uint64(0x0F0F0F0F)
    y = (y | (y << np.uint64(2))) & np.uint64(0x33333333)
    y = (y | (y << np.uint64(1))) & np.uint64(0x55555555)
    return x | (y << np.uint64(1))


@njit(cache=True, nogil=True, inline="always")
def zsobol_morton_index(ip, px, py, j):
    return (morton2(px, py) << np.uint64(ip[IP_A])) | np.uint64(j)


@njit(cache=True, nogil=True, inline="always")
def zsobol_sample_index(ip, tu, morton_index, dimension):
    """pbrt-v4 ZSobolSampler::GetSampleIndex for the given dimension counter."""
    log2spp = ip[IP_A]
    n_digits = ip[IP_B]
    perms = ip[IP_TU_AUX]
    pow2 = log2spp & 1
    dmix = np.uint64(0x55555555) * np.uint64(dimension)
    out = np.uint64(0)
    for i in range(n_digits - 1, pow2 - 1, -1):
        shift = 2 * i - pow2
        digit = (morton_index >> np.uint64(shift)) & np.uint64(3)
        higher = morton_index >> np.uint64(shift + 2)
        p = (mix64(higher ^ dmix) >> np.uint64(24)) % np.uint64(24)
        digit = np.uint64(tu[perms + p * np.uint64(4) + digit])
        out |= digit << np.uint64(shift)
    if pow2:
        digit = morton_index & np.uint64(1)
        out |= digit ^ (mix64((morton_index >> np.uint64(1)) ^ dmix) & np.uint64(1))
    return out


@njit(cache=True, nogil=True, inline="always")
def zsobol_value(ip, tu, idx, d, r):
    pair = d >> 1
    i2 = zsobol_sample_index(ip, tu, np.uint64(idx), 2 * pair)
    v = sobol_u32_tables(tu, ip[IP_TU_SOBOL_BYTES], d & 1, i2 & M32)
    pk = hash2(np.uint64(ip[IP_SEED]), np.uint64(2 * pair + 0x2F0B))
    return finish_u32(v, r, dim_key(pk, np.uint64(d & 1)))
