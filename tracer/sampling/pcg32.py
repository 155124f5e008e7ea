"""PCG32 (O'Neill 2014, "PCG: A Family of Simple Fast Space-Efficient Statistically
Good Algorithms for Random Number Generation"): 64-bit LCG state, XSH-RR output.

The renderer needs random access, so the ``random`` sampler is stateless like
pbrt-v4's ``IndependentSampler``: stream (sequence) = hash(pixel, seed),
position = sample_index * 65536 + dimension, reached with the O(log n) LCG
jump-ahead (Brown 1994).  Dimensions >= 65536 would overlap the next sample's
stream, so ``random`` reports 65536 as its maximum.
"""
import numpy as np
from numba import njit

from .hashing import M32, mix64

PCG_MULT = np.uint64(6364136223846793005)
PCG_DEFAULT_STATE = np.uint64(0x853C49E6748FEA9B)


@njit(cache=True, nogil=True, inline="always")
def pcg32_output(old):
    """XSH-RR output function of a 64-bit state (uint32 result in a uint64)."""
    old = np.uint64(old)
    xorshifted = (((old >> np.uint64(18)) ^ old) >> np.uint64(27)) & M32
    rot = old >> np.uint64(59)
    return ((xorshifted >> rot) | (xorshifted << ((np.uint64(32) - rot) & np.uint64(31)))) & M32


@njit(cache=True, nogil=True, inline="always")
def pcg32_step(state, inc):
    return np.uint64(state) * PCG_MULT + np.uint64(inc)


@njit(cache=True, nogil=True)
def pcg32_seed(initstate, initseq):
    """``pcg32_srandom_r``: returns (state, inc)."""
    inc = (np.uint64(initseq) << np.uint64(1)) | np.uint64(1)
    state = pcg32_step(np.uint64(0), inc)
    state = state + np.uint64(initstate)
    state = pcg32_step(state, inc)
    return state, inc


@njit(cache=True, nogil=True)
def pcg32_advance(state, inc, delta):
    """State after ``delta`` steps (uint64 delta), O(log delta)."""
    state = np.uint64(state)
    acc_mult = np.uint64(1)
    acc_plus = np.uint64(0)
    cur_mult = PCG_MULT
    cur_plus = np.uint64(inc)
    d = np.uint64(delta)
    while d > np.uint64(0):
        if d & np.uint64(1):
            acc_mult = acc_mult * cur_mult
            acc_plus = acc_plus * cur_mult + cur_plus
        cur_plus = (cur_mult + np.uint64(1)) * cur_plus
        cur_mult = cur_mult * cur_mult
        d = d >> np.uint64(1)
    return acc_mult * state + acc_plus


@njit(cache=True, nogil=True)
def pcg32_at(key, position):
    """32-bit output number ``position`` of the stream selected by ``key``."""
    key = np.uint64(key)
    state, inc = pcg32_seed(mix64(key), key)
    state = pcg32_advance(state, inc, position)
    return pcg32_output(state)
