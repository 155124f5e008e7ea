"""The Mersenne Twister MT19937 (Matsumoto & Nishimura 1998).  In the renderer,
one generator per (pixel, sample), seeded with a 32-bit hash of the pixel key
and the index; dimension d is its output d (the first 113 outputs need only a
partial twist, see :mod:`tracer.sampling.mt19937`).  ``points()`` without a
pixel returns numpy.random.RandomState(seed)'s stream, bit for bit.
"""
import numpy as np
from numba import njit

from ..catalogue import SamplerInfo
from ..hashing import M32, clamp_unit, hash2
from ..mt19937 import mt19937_at, mt19937_fill

INFO = SamplerInfo(
    name="mt19937", sid=2, kind="sequence", randomizations=("none",), default="none",
    mappings=("per-pixel",), max_dims=113, max_index=1 << 64,
    summary="Mersenne Twister; points() without pixel= is numpy.random.RandomState(seed)'s stream",
    padding="native: renderer mode seeds one generator per (pixel, sample), 113 dimensions",
    label="Mersenne Twister", description="MT19937 pseudo-random generator",
    reference="Matsumoto & Nishimura 1998, Mersenne Twister",
)

MAX_SEED = (1 << 32) - 1


def build(cfg, tables):
    if cfg.seed > MAX_SEED:
        raise ValueError(f"seed must be in [0, {MAX_SEED}], got {cfg.seed}")
    tables.custom_index = False


@njit(cache=True, nogil=True)
def value(ip, tu, tf, px, py, index, dim, key):
    return clamp_unit(mt19937_at(hash2(key, index) & M32, dim))


def fill_points(ctx, px, py, start, out, pixel_given):
    """numpy.random.RandomState(seed)'s stream when no pixel is asked for."""
    if pixel_given or ctx.mapping != "per-pixel":
        return False
    mt19937_fill(np.uint64(ctx.seed), start, out)
    return True
