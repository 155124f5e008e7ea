"""`sample_block`: consecutive dimensions of one sample in a single call.

The renderer asks for a bounce's whole block of dimensions at once: one call
into the sampler's compiled block entry (:mod:`.dispatch`) per block instead of
one per value, and the sequential generators step from one dimension to the
next instead of jumping to each one.  The values are identical to
:func:`tracer.sampling.kernel.sample_value_keyed`.
"""
import numpy as np
from numba import njit

from .context import IP_FN_BLOCK, IP_MAX_DIMS, IP_RANDOM_DIMS_LEN, IP_SEED, IP_TU_RANDOM_DIMS
from .dispatch import call_block
from .kernel import hashed_uniform

_SIG = "void(int64[::1], uint32[::1], float64[::1], int64, int64, uint64, int64, int64, uint64, float64[::1])"


@njit(cache=True, nogil=True)
def _random_dims(ip, tu, px, py, idx, d0, count, out):
    # The masked dimensions, as sample_value_keyed returns them.
    off = ip[IP_TU_RANDOM_DIMS]
    for k in range(min(count, ip[IP_RANDOM_DIMS_LEN] - d0)):
        if tu[off + d0 + k] != 0:
            out[k] = hashed_uniform(ip[IP_SEED], px, py, idx, d0 + k)


@njit(cache=True, nogil=True, inline="always")
def sample_block_inline(ip, tu, tf, px, py, index, d0, count, key, out):
    """:func:`sample_block` inlined into the caller (the renderer's path loop:
    a call of the compiled entry costs about 11 ns more, and a path makes two
    or three).

    Fill ``out[:count]`` with dimensions d0 .. d0+count-1 of sample ``index``
    of pixel (px, py); ``key`` = ``randomization_key(ip, px, py)``.

    Equal, value for value, to ``sample_value_keyed``; dimensions at or beyond
    the sampler's ``max_dims``, and those of the option ``random_dims``, come
    from ``hashed_uniform``.  The caller keeps
    ``index`` below a set's N (no check here: this is the renderer's hot path).
    """
    idx = np.uint64(index)
    n_own = min(count, max(0, ip[IP_MAX_DIMS] - d0))
    if n_own > 0:
        call_block(ip[IP_FN_BLOCK], ip, tu, tf, np.int64(px), np.int64(py), idx, np.int64(d0), np.int64(n_own),
                   np.uint64(key), out)
    for k in range(n_own, count):
        out[k] = hashed_uniform(ip[IP_SEED], px, py, idx, d0 + k)
    if ip[IP_RANDOM_DIMS_LEN] > d0:        # option random_dims (off: one comparison per block)
        _random_dims(ip, tu, px, py, idx, d0, n_own, out)


@njit(_SIG, cache=True, nogil=True)
def sample_block(ip, tu, tf, px, py, index, d0, count, key, out):
    """Fill ``out[:count]`` with dimensions d0 .. d0+count-1 of sample ``index``
    of pixel (px, py) (see :func:`sample_block_inline`); compiled once, with
    explicit types, for any caller."""
    sample_block_inline(ip, tu, tf, px, py, index, d0, count, key, out)
