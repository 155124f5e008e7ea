"""Numba entry points the renderer calls: one compiled kernel for every sampler.

``pixel_sample_index(ip, tu, tf, px, py, j)`` and
``sample_value(ip, tu, tf, px, py, index, dim)`` dispatch on the sampler id in
``ip[IP_SAMPLER]``; all samplers share the (ip, tu, tf) representation of
``SamplerContext`` so the render kernel compiles once.  Everything here is
stateless, allocation-free and ``nogil``: a value depends only on (sampler
configuration, pixel, sample index, dimension).
"""
import numpy as np
from numba import njit

from .base2 import finish_u32
from .context import (IP_A, IP_DECORRELATE, IP_MAPPING, IP_MAX_DIMS, IP_N, IP_RANDOM_DIMS_LEN, IP_RANDOMIZE,
                      IP_SAMPLER, IP_SEED, IP_TU_RANDOM_DIMS, IP_TU_PRIMES, IP_TU_SOBOL_BYTES, MAPPING_GLOBAL, S_CMJ,
                      S_HALTON, S_HAMMERSLEY, S_LATIN_HYPERCUBE, S_LATTICE, S_MT19937, S_PADDED,
                      S_PMJ02, S_RAND15, S_RANDOM, S_SOBOL, S_STRATIFIED, S_XORSHIFT, S_ZSOBOL)
from .halton import (halton_global_in_pixel, halton_global_index, randomized_radical_inverse)
from .hashing import M32, clamp_unit, dim_key, hash2, mix64, pixel_hash, u32_to_unit
from .mt19937 import mt19937_at
from .pcg32 import pcg32_at
from .rand15 import rand15_at
from .sobol import (gray_code, inverse_gray_code, sobol_global_index, sobol_in_pixel_u32,
                    sobol_u32_tables)
from .xorshift import xorshift32_at
from .stratified import latin_hypercube_value, stratified_value
from .cmj import cmj_value
from .lattice import lattice_value
from .hammersley import hammersley_value
from .padded import padded_value
from .pmj02 import pmj02_value
from .zsobol import zsobol_morton_index, zsobol_value


@njit(cache=True, nogil=True, inline="always")
def _mix64(x):
    # SplitMix64 finaliser (Steele, Lea, Flood 2014).
    return mix64(x)


# Explicit signatures: the entry points compile once (eagerly, then from the
# cache), whatever integer types a caller passes; compiled callers convert.
_SIG_VALUE = "float64(int64[::1], uint32[::1], float64[::1], int64, int64, uint64, int64)"
_SIG_INDEX = "uint64(int64[::1], uint32[::1], float64[::1], int64, int64, uint64)"
_SIG_HASH = "float64(int64, int64, int64, uint64, int64)"


@njit(_SIG_HASH, cache=True, nogil=True)
def hashed_uniform(seed, px, py, index, dim):
    """Counter-based uniform in [0, 1) for (seed, pixel, index, dimension).

    The fallback the renderer uses for dimensions >= ``max_dims``: SplitMix64
    rounds over the five counters, top 53 bits as the fraction (clamped so it
    stays < 1 in float32 too).
    """
    h = _mix64(np.uint64(seed) * np.uint64(0x9E3779B97F4A7C15) + np.uint64(px))
    h = _mix64(h ^ (np.uint64(py) * np.uint64(0xC2B2AE3D27D4EB4F)))
    h = _mix64(h ^ np.uint64(index))
    h = _mix64(h ^ (np.uint64(dim) * np.uint64(0x165667B19E3779F9)))
    return clamp_unit(np.float64(h >> np.uint64(11)) * (1.0 / 9007199254740992.0))


@njit(cache=True, nogil=True, inline="always")
def randomization_key(ip, px, py):
    """64-bit key of the randomization of pixel (px, py): hash(seed, px, py) for the
    per-pixel mapping (unless decorrelation is off), hash(seed) for global."""
    seed = np.uint64(ip[IP_SEED])
    if ip[IP_MAPPING] != MAPPING_GLOBAL and ip[IP_DECORRELATE] != 0:
        return pixel_hash(seed, px, py)
    return hash2(seed, np.uint64(0x5EED5EED))


@njit(_SIG_INDEX, cache=True, nogil=True)
def pixel_sample_index(ip, tu, tf, px, py, j):
    """Sampler-wide index of the j-th sample of pixel (px, py) (uint64).

    Per-pixel mapping: ``j`` itself (ZSobol: the Morton code of the pixel
    followed by ``j``).  Global mapping: the index of the pixel's j-th sample in
    the one image-wide sequence (pbrt's Halton CRT / Sobol' interval-to-index).
    """
    s = ip[IP_SAMPLER]
    jj = np.uint64(j)
    if ip[IP_MAPPING] == MAPPING_GLOBAL:
        if s == S_SOBOL:
            if jj >> np.uint64(32 - 2 * ip[IP_A]) != np.uint64(0):
                raise ValueError("global Sobol' mapping: sample index beyond 2^32 for this image size")
            return inverse_gray_code(sobol_global_index(ip, tu, px, py, jj))
        if s == S_HALTON:
            return halton_global_index(ip, px, py, jj)
    if s == S_ZSOBOL:
        if jj >> np.uint64(ip[IP_A]) != np.uint64(0):
            raise ValueError("sample index at or beyond the set size N")
        return zsobol_morton_index(ip, px, py, jj)
    return jj


@njit(cache=True, nogil=True, inline="always")
def _sobol_value(ip, tu, idx, d, r, key):
    v = sobol_u32_tables(tu, ip[IP_TU_SOBOL_BYTES], d, gray_code(idx))
    if ip[IP_MAPPING] == MAPPING_GLOBAL and d < 2:
        return clamp_unit(u32_to_unit(sobol_in_pixel_u32(v, ip[IP_A])))
    return finish_u32(v, r, dim_key(key, d))


@njit(cache=True, nogil=True, inline="always")
def _halton_value(ip, tu, idx, d, r, key):
    if ip[IP_MAPPING] == MAPPING_GLOBAL and d < 2:
        return halton_global_in_pixel(ip, idx, d)
    base = np.uint64(tu[ip[IP_TU_PRIMES] + d])
    return randomized_radical_inverse(base, idx, r, dim_key(key, d))


@njit("float64(int64[::1], uint32[::1], float64[::1], int64, int64, uint64, int64, uint64)",
      cache=True, nogil=True)
def _other_value(ip, tu, tf, px, py, idx, d, key):
    """Every sampler but sobol and halton (a regular call: keeps sample_value small)."""
    s = ip[IP_SAMPLER]
    r = ip[IP_RANDOMIZE]
    if s == S_HALTON:
        return _halton_value(ip, tu, idx, d, r, key)
    if s == S_PADDED:
        return padded_value(ip, tu, idx, d, r, key)
    if s == S_PMJ02:
        return pmj02_value(ip, tu, idx, d, r, key)
    if s == S_ZSOBOL:
        return zsobol_value(ip, tu, idx, d, r)
    if s == S_STRATIFIED:
        return stratified_value(ip, idx, d, r, key)
    if s == S_LATIN_HYPERCUBE:
        return latin_hypercube_value(ip, idx, d, r, key)
    if s == S_CMJ:
        return cmj_value(ip, idx, d, r, key)
    if s == S_LATTICE:
        return lattice_value(ip, tu, idx, d, r, key)
    if s == S_HAMMERSLEY:
        return hammersley_value(ip, tu, idx, d, r, key)
    if s == S_RANDOM:
        return clamp_unit(u32_to_unit(pcg32_at(key, (idx << np.uint64(16)) + np.uint64(d))))
    if s == S_XORSHIFT:
        return clamp_unit(u32_to_unit(xorshift32_at(key, idx, d)))
    if s == S_MT19937:
        return clamp_unit(mt19937_at(hash2(key, idx) & M32, d))
    if s == S_RAND15:
        pos = idx * np.uint64(ip[IP_MAX_DIMS]) + np.uint64(d)
        return np.float64(rand15_at(key & M32, pos)) * (1.0 / 32768.0)
    return hashed_uniform(ip[IP_SEED], px, py, idx, d)


_SIG_VALUE_KEYED = "float64(int64[::1], uint32[::1], float64[::1], int64, int64, uint64, int64, uint64)"


@njit(_SIG_VALUE_KEYED, cache=True, nogil=True)
def sample_value_keyed(ip, tu, tf, px, py, index, dim, key):
    """:func:`sample_value` with the pixel's ``randomization_key(ip, px, py)``
    computed once by the caller (the renderer hoists it out of its path loop)."""
    d = np.int64(dim)
    idx = np.uint64(index)
    if d < 0 or d >= ip[IP_MAX_DIMS]:
        return hashed_uniform(ip[IP_SEED], px, py, idx, d)
    if d < ip[IP_RANDOM_DIMS_LEN] and tu[ip[IP_TU_RANDOM_DIMS] + d] != 0:
        return hashed_uniform(ip[IP_SEED], px, py, idx, d)     # option random_dims
    n = ip[IP_N]
    if n > 0 and idx >= np.uint64(n):
        raise ValueError("sample index at or beyond the set size N")
    s = ip[IP_SAMPLER]
    if s == S_SOBOL:
        return _sobol_value(ip, tu, idx, d, ip[IP_RANDOMIZE], key)
    if s == S_HALTON:
        return _halton_value(ip, tu, idx, d, ip[IP_RANDOMIZE], key)
    return _other_value(ip, tu, tf, px, py, idx, d, key)


@njit(_SIG_VALUE, cache=True, nogil=True)
def sample_value(ip, tu, tf, px, py, index, dim):
    """Dimension ``dim`` of sample ``index`` of pixel (px, py), a float64 in [0, 1).

    Dimensions 0 and 1 are the position inside the pixel.  Values are clamped to
    the largest float32 below 1, so they stay < 1 after a float32 conversion.
    Dimensions >= max_dims return ``hashed_uniform`` (the renderer counts them).
    Raises ValueError for an index at or beyond a set's N.
    """
    return sample_value_keyed(ip, tu, tf, px, py, index, dim, randomization_key(ip, px, py))
