"""The C standard's sample ``rand()`` (ISO C §7.22.2.2): 15-bit outputs of a
2^32 linear congruential generator, deliberately bad (for showing what a poor
generator does).  One stream per pixel (seeded by the pixel key); value d of
sample i is output i · max_dims + d.
"""
import numpy as np
from numba import njit

from ..catalogue import SamplerInfo
from ..context import IP_MAX_DIMS
from ..hashing import M32
from ..rand15 import rand15_at

INFO = SamplerInfo(
    name="rand15", sid=3, kind="sequence", randomizations=("none",), default="none",
    mappings=("per-pixel",), max_dims=256, max_index=1 << 24,
    summary="the C standard's sample rand(): 15-bit outputs of a 2^32 LCG (deliberately bad)",
    padding="native: number index * 256 + dim of one stream per pixel",
    label="Bad rand()", description="A 15-bit libc-style linear congruential rand(), shown for contrast",
    reference="ISO C99 §7.20.2.2 (sample implementation of rand)",
)


def build(cfg, tables):
    tables.custom_index = False


@njit(cache=True, nogil=True)
def value(ip, tu, tf, px, py, index, dim, key):
    pos = index * np.uint64(ip[IP_MAX_DIMS]) + np.uint64(dim)
    return np.float64(rand15_at(key & M32, pos)) * (1.0 / 32768.0)
