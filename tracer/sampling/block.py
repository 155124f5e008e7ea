"""`sample_block`: consecutive dimensions of one sample in a single call.

The renderer asks for a bounce's whole block of dimensions at once.  Besides
saving the per-call dispatch, this matters in Numba: a function that calls other
compiled functions pays reference-count traffic on its array arguments per
call (~40 ns here), which dwarfs a Sobol' value (~10 ns).  Each branch below is
a call-free loop (the dispatch happens once per block), and the sequential
generators step from one dimension to the next instead of jumping to each one:
the values are identical to :func:`tracer.sampling.kernel.sample_value_keyed`.
"""
import numpy as np
from numba import njit

from .base2 import finish_u32
from .context import (IP_A, IP_MAPPING, IP_MAX_DIMS, IP_RANDOM_DIMS_LEN, IP_RANDOMIZE, IP_SAMPLER, IP_SEED,
                      IP_TU_PRIMES, IP_TU_RANDOM_DIMS, IP_TU_SOBOL_BYTES, MAPPING_GLOBAL, S_HALTON, S_RANDOM, S_SOBOL, S_XORSHIFT)
from .halton import randomized_radical_inverse
from .hashing import clamp_unit, dim_key, mix64, u32_to_unit
from .kernel import hashed_uniform, sample_value_keyed
from .pcg32 import pcg32_advance, pcg32_output, pcg32_seed, pcg32_step
from .sobol import gray_code, sobol_in_pixel_u32, sobol_u32_tables
from .xorshift import xorshift32_seed, xorshift32_step

_SIG = "void(int64[::1], uint32[::1], float64[::1], int64, int64, uint64, int64, int64, uint64, float64[::1])"


@njit(cache=True, nogil=True)
def _sobol_block(ip, tu, idx, d0, count, key, out):
    g = gray_code(idx)
    r = ip[IP_RANDOMIZE]
    off = ip[IP_TU_SOBOL_BYTES]
    glob = ip[IP_MAPPING] == MAPPING_GLOBAL
    a = ip[IP_A]
    for k in range(count):
        d = d0 + k
        v = sobol_u32_tables(tu, off, d, g)
        if glob and d < 2:
            out[k] = clamp_unit(u32_to_unit(sobol_in_pixel_u32(v, a)))
        else:
            out[k] = finish_u32(v, r, dim_key(key, d))


@njit(cache=True, nogil=True)
def _halton_block(ip, tu, idx, d0, count, key, out):
    r = ip[IP_RANDOMIZE]
    primes = ip[IP_TU_PRIMES]
    for k in range(count):
        d = d0 + k
        out[k] = randomized_radical_inverse(np.uint64(tu[primes + d]), idx, r, dim_key(key, d))


@njit(cache=True, nogil=True)
def _pcg32_block(idx, d0, count, key, out):
    # Stream selected by the pixel key, position (index << 16) + dimension (pbrt's layout).
    state, inc = pcg32_seed(mix64(key), key)
    state = pcg32_advance(state, inc, (idx << np.uint64(16)) + np.uint64(d0))
    for k in range(count):
        out[k] = clamp_unit(u32_to_unit(pcg32_output(state)))
        state = pcg32_step(state, inc)


@njit(cache=True, nogil=True)
def _xorshift_block(idx, d0, count, key, out):
    x = xorshift32_seed(key, idx)
    for _ in range(d0):
        x = xorshift32_step(x)
    for k in range(count):
        x = xorshift32_step(x)
        out[k] = clamp_unit(u32_to_unit(x))


@njit(cache=True, nogil=True)
def _random_dims(ip, tu, px, py, idx, d0, count, out):
    # The masked dimensions, as sample_value_keyed returns them.
    off = ip[IP_TU_RANDOM_DIMS]
    for k in range(min(count, ip[IP_RANDOM_DIMS_LEN] - d0)):
        if tu[off + d0 + k] != 0:
            out[k] = hashed_uniform(ip[IP_SEED], px, py, idx, d0 + k)


@njit(_SIG, cache=True, nogil=True)
def sample_block(ip, tu, tf, px, py, index, d0, count, key, out):
    """Fill ``out[:count]`` with dimensions d0 .. d0+count-1 of sample ``index``
    of pixel (px, py); ``key`` = ``randomization_key(ip, px, py)``.

    Equal, value for value, to ``sample_value_keyed``; dimensions at or beyond
    the sampler's ``max_dims``, and those of the option ``random_dims``, come
    from ``hashed_uniform``.  The caller keeps
    ``index`` below a set's N (no check here: this is the renderer's hot path).
    """
    idx = np.uint64(index)
    n_own = min(count, max(0, ip[IP_MAX_DIMS] - d0))
    s = ip[IP_SAMPLER]
    if s == S_SOBOL:
        _sobol_block(ip, tu, idx, d0, n_own, key, out)
    elif s == S_HALTON and (ip[IP_MAPPING] != MAPPING_GLOBAL or d0 >= 2):
        _halton_block(ip, tu, idx, d0, n_own, key, out)
    elif s == S_RANDOM:
        _pcg32_block(idx, d0, n_own, key, out)
    elif s == S_XORSHIFT:
        _xorshift_block(idx, d0, n_own, key, out)
    else:
        for k in range(n_own):
            out[k] = sample_value_keyed(ip, tu, tf, px, py, idx, d0 + k, key)
    for k in range(n_own, count):
        out[k] = hashed_uniform(ip[IP_SEED], px, py, idx, d0 + k)
    if ip[IP_RANDOM_DIMS_LEN] > d0:        # option random_dims (off: one comparison per block)
        _random_dims(ip, tu, px, py, idx, d0, n_own, out)
