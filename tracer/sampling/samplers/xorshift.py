"""Marsaglia's xorshift32 (Marsaglia 2003, "Xorshift RNGs", J. Stat. Softw. 8(14)),
shifts (13, 17, 5): one generator per (pixel, sample) seeded from a hash of the
pixel key and the index (a zero state is remapped); dimension d is output d + 1.
"""
from numba import njit

from ..catalogue import SamplerInfo
from ..hashing import clamp_unit, u32_to_unit
from ..xorshift import xorshift32_at, xorshift32_seed, xorshift32_step

INFO = SamplerInfo(
    name="xorshift", sid=1, kind="sequence", randomizations=("none",), default="none",
    mappings=("per-pixel",), max_dims=4096, max_index=1 << 64,
    summary="Marsaglia xorshift32 (13, 17, 5), seeded per (pixel, sample); zero state remapped",
    padding="native: dimension d = output d + 1 of the sample's stream (4096 at most)",
    label="Xorshift", description="Marsaglia's xorshift pseudo-random generator",
    reference="Marsaglia 2003, Xorshift RNGs",
)


def build(cfg, tables):
    tables.custom_index = False


@njit(cache=True, nogil=True)
def value(ip, tu, tf, px, py, index, dim, key):
    return clamp_unit(u32_to_unit(xorshift32_at(key, index, dim)))


@njit(cache=True, nogil=True)
def block(ip, tu, tf, px, py, index, d0, count, key, out):
    x = xorshift32_seed(key, index)
    for _ in range(d0):
        x = xorshift32_step(x)
    for k in range(count):
        x = xorshift32_step(x)
        out[k] = clamp_unit(u32_to_unit(x))
