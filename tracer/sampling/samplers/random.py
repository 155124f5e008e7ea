"""Independent pseudo-random numbers: PCG32 (O'Neill 2014, "PCG: A Family of
Simple Fast Space-Efficient Statistically Good Algorithms for Random Number
Generation").  The pixel's key selects the stream; dimension d of sample i is
output number i · 2^16 + d of that stream (pbrt-v4 IndependentSampler's layout),
so values are stateless: the generator is advanced to the position in O(log n).
"""
import numpy as np
from numba import njit

from ..catalogue import SamplerInfo
from ..hashing import clamp_unit, mix64, u32_to_unit
from ..pcg32 import pcg32_advance, pcg32_at, pcg32_output, pcg32_seed, pcg32_step

INFO = SamplerInfo(
    name="random", sid=0, kind="sequence", randomizations=("none",), default="none",
    mappings=("per-pixel",), max_dims=65536, max_index=1 << 48,
    summary="PCG32 (O'Neill 2014); stream = hash(seed, pixel), position = index * 65536 + dim",
    padding="native: 65536 dimensions per sample",
    label="Random (PCG)", description="Independent pseudo-random numbers from a hashed PCG stream",
    reference="O'Neill 2014, PCG; pbrt-v4 §8.3 IndependentSampler",
)


def build(cfg, tables):
    tables.custom_index = False


@njit(cache=True, nogil=True)
def value(ip, tu, tf, px, py, index, dim, key):
    return clamp_unit(u32_to_unit(pcg32_at(key, (index << np.uint64(16)) + np.uint64(dim))))


@njit(cache=True, nogil=True)
def block(ip, tu, tf, px, py, index, d0, count, key, out):
    # Stream selected by the pixel key, then stepped from one dimension to the next.
    state, inc = pcg32_seed(mix64(key), key)
    state = pcg32_advance(state, inc, (index << np.uint64(16)) + np.uint64(d0))
    for k in range(count):
        out[k] = clamp_unit(u32_to_unit(pcg32_output(state)))
        state = pcg32_step(state, inc)
