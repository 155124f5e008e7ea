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

import itertools

from ..base2 import finish_u32
from ..catalogue import SamplerInfo
from ..context import IP_A, IP_B, IP_J_LIMIT, IP_N, IP_RANDOMIZE, IP_SEED, IP_TU_AUX, IP_TU_SOBOL_BYTES
from ..hashing import M32, dim_key, hash2, mix64
from ..sobol import sobol_u32_tables
from ..sobol_matrices import sobol_byte_tables

INFO = SamplerInfo(
    name="zsobol", sid=13, kind="set", randomizations=("owen", "owen-exact", "digit-shift", "none"),
    default="owen", mappings=("per-pixel",), max_dims=1 << 16, max_index=1 << 32,
    summary="ZSobol (Ahmed & Wonka 2020): Morton-ordered Sobol' with per-level base-4 permutations",
    padding="pairs (2p, 2p+1): index permuted per pair, Sobol' dims 0/1 with per-pair seeds",
    label="Z-Sobol", description="Ahmed and Wonka's blue-noise Z-ordered Sobol (pbrt-v4 ZSobolSampler)",
    reference="Ahmed & Wonka 2020, Screen-Space Blue-Noise Diffusion of Monte Carlo Sampling Error via "
              "Hierarchical Ordering of Pixels; pbrt-v4 §8.7.7",
)


def build(cfg, tables):
    n, width, height = cfg.n, cfg.width, cfg.height
    if n & (n - 1):
        raise ValueError(f"zsobol needs n (samples per pixel) to be a power of two, got {n}")
    log2spp = n.bit_length() - 1
    res = 1
    while res < max(width, height):
        res *= 2
    log2res = res.bit_length() - 1
    if 2 * log2res + log2spp > 32:
        raise ValueError(f"zsobol: {width}x{height} pixels x {n} spp needs more than 32 index bits")
    ip = tables.ip
    ip[IP_A] = log2spp
    ip[IP_B] = log2res + (log2spp + 1) // 2
    ip[IP_N] = 0          # indices are image-wide Morton indices; j < n is checked by pixel_sample_index
    ip[IP_J_LIMIT] = n
    ip[IP_TU_SOBOL_BYTES] = tables.add_u32(sobol_byte_tables()[:2])
    ip[IP_TU_AUX] = tables.add_u32(np.array(list(itertools.permutations(range(4))), dtype=np.uint32))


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


@njit(cache=True, nogil=True)
def value(ip, tu, tf, px, py, index, dim, key):
    pair = dim >> 1
    i2 = zsobol_sample_index(ip, tu, np.uint64(index), 2 * pair)
    v = sobol_u32_tables(tu, ip[IP_TU_SOBOL_BYTES], dim & 1, i2 & M32)
    pk = hash2(np.uint64(ip[IP_SEED]), np.uint64(2 * pair + 0x2F0B))
    return finish_u32(v, ip[IP_RANDOMIZE], dim_key(pk, np.uint64(dim & 1)))


@njit(cache=True, nogil=True)
def sample_index(ip, tu, tf, px, py, j):
    return zsobol_morton_index(ip, px, py, j)
