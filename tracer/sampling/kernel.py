"""Numba entry points the renderer and ``points()`` call: one compiled kernel
for every sampler.

``pixel_sample_index(ip, tu, tf, px, py, j)`` and
``sample_value(ip, tu, tf, px, py, index, dim)`` do what is common to all
samplers -- dimensions beyond the sampler's own and those of the option
``random_dims`` from :func:`hashed_uniform`, the set-size check, the pixel's
randomization key -- and call the sampler's own compiled entry through
:mod:`.dispatch`, the one place a sampler is chosen.  Everything here is
stateless, allocation-free and ``nogil``: a value depends only on (sampler
configuration, pixel, sample index, dimension).
"""
import numpy as np
from numba import njit

from .context import (IP_DECORRELATE, IP_FN_INDEX, IP_FN_VALUE, IP_J_LIMIT, IP_MAPPING, IP_MAX_DIMS, IP_N,
                      IP_RANDOM_DIMS_LEN, IP_SEED, IP_TU_RANDOM_DIMS, MAPPING_GLOBAL)
from .dispatch import call_index, call_value
from .hashing import clamp_unit, hash2, mix64, pixel_hash


@njit(cache=True, nogil=True, inline="always")
def _mix64(x):
    # SplitMix64 finaliser (Steele, Lea, Flood 2014).
    return mix64(x)


# Explicit signatures: the entry points compile once (eagerly, then from the
# cache), whatever integer types a caller passes; compiled callers convert.
_SIG_VALUE = "float64(int64[::1], uint32[::1], float64[::1], int64, int64, uint64, int64)"
_SIG_VALUE_KEYED = "float64(int64[::1], uint32[::1], float64[::1], int64, int64, uint64, int64, uint64)"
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

    ``j`` itself unless the sampler's configuration has its own index (the
    global mappings: the index of the pixel's j-th sample in the one
    image-wide sequence, pbrt's Halton CRT / Sobol' interval-to-index;
    ZSobol: the Morton code of the pixel followed by ``j``).  Raises
    ValueError for j at or beyond the configuration's limit (a set's N).
    """
    jj = np.uint64(j)
    lim = ip[IP_J_LIMIT]
    if lim > 0 and jj >= np.uint64(lim):
        raise ValueError("sample index at or beyond the set size N (or the index limit of this configuration)")
    fn = ip[IP_FN_INDEX]
    if fn == 0:
        return jj
    return call_index(fn, ip, tu, tf, np.int64(px), np.int64(py), jj)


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
    return call_value(ip[IP_FN_VALUE], ip, tu, tf, np.int64(px), np.int64(py), idx, d, np.uint64(key))


@njit(_SIG_VALUE, cache=True, nogil=True)
def sample_value(ip, tu, tf, px, py, index, dim):
    """Dimension ``dim`` of sample ``index`` of pixel (px, py), a float64 in [0, 1).

    Dimensions 0 and 1 are the position inside the pixel.  Values are clamped to
    the largest float32 below 1, so they stay < 1 after a float32 conversion.
    Dimensions >= max_dims return ``hashed_uniform`` (the renderer counts them).
    Raises ValueError for an index at or beyond a set's N.
    """
    return sample_value_keyed(ip, tu, tf, px, py, index, dim, randomization_key(ip, px, py))
