"""Halton sequence: dimension d is the radical inverse in the d-th prime base
(dimension 0 is van der Corput in base 2; Halton 1960), with the digit
randomizations of :mod:`tracer.sampling.radical_inverse` and pbrt's global
image-plane mapping (pbrt-v3 §7.4.2, see :mod:`tracer.sampling.halton`).

Under the global mapping dimensions 0 and 1 are the unscrambled in-pixel
offsets of the image-wide sequence (as in pbrt) and dimensions >= 2 use one
randomization for the whole image.
"""
import numpy as np
from numba import njit, prange

from ..catalogue import SamplerInfo
from ..context import IP_A, IP_B, IP_C, IP_D, IP_E, IP_MAPPING, IP_RANDOMIZE, IP_TU_PRIMES, MAPPING_GLOBAL
from ..halton import halton_global_in_pixel, halton_global_index, halton_global_params, randomized_radical_inverse
from ..hashing import dim_key
from ..primes import first_primes

INFO = SamplerInfo(
    name="halton", sid=6, kind="sequence",
    randomizations=("none", "cranley-patterson", "digit-shift", "permute-digits", "faure", "owen"),
    default="permute-digits", mappings=("per-pixel", "global"), max_dims=1000, max_index=1 << 64,
    summary="radical inverse in the d-th prime base (dimension 0 = van der Corput)",
    padding="native: 1000 prime bases (2 .. 7919)",
    label="Halton", description="Radical inverses in successive prime bases",
    reference="Halton 1960; pbrt-v4 §8.6 HaltonSampler",
)


def digit_base(dim):
    """Base of dimension ``dim``'s digits (the viewer's elementary-interval grids)."""
    return int(first_primes()[dim])


def build(cfg, tables):
    tables.ip[IP_TU_PRIMES] = tables.add_u32(first_primes())
    tables.custom_index = cfg.mapping == "global"
    if cfg.mapping == "global":
        ip = tables.ip
        ip[IP_A], ip[IP_B], ip[IP_C], ip[IP_D], ip[IP_E] = halton_global_params(cfg.width, cfg.height)


@njit(cache=True, nogil=True, inline="always")
def _value(ip, tu, index, dim, r, key):
    if ip[IP_MAPPING] == MAPPING_GLOBAL and dim < 2:
        return halton_global_in_pixel(ip, index, dim)
    base = np.uint64(tu[ip[IP_TU_PRIMES] + dim])
    return randomized_radical_inverse(base, index, r, dim_key(key, dim))


@njit(cache=True, nogil=True)
def value(ip, tu, tf, px, py, index, dim, key):
    return _value(ip, tu, index, dim, ip[IP_RANDOMIZE], key)


@njit(cache=True, nogil=True)
def block(ip, tu, tf, px, py, index, d0, count, key, out):
    r = ip[IP_RANDOMIZE]
    if ip[IP_MAPPING] == MAPPING_GLOBAL and d0 < 2:
        for k in range(count):
            out[k] = _value(ip, tu, index, d0 + k, r, key)
        return
    primes = ip[IP_TU_PRIMES]
    for k in range(count):
        d = d0 + k
        out[k] = randomized_radical_inverse(np.uint64(tu[primes + d]), index, r, dim_key(key, d))


@njit(cache=True, nogil=True)
def sample_index(ip, tu, tf, px, py, j):
    return halton_global_index(ip, px, py, j)


@njit(cache=True, nogil=True)
def _fill_rows(ip, tu, key, start, out):
    n, dims = out.shape
    r = ip[IP_RANDOMIZE]
    for row in range(n):
        idx = np.uint64(start) + np.uint64(row)
        for d in range(dims):
            out[row, d] = _value(ip, tu, idx, d, r, key)


@njit(cache=True, nogil=True, parallel=True)
def _fill_rows_parallel(ip, tu, key, start, out):
    """:func:`_fill_rows` with the rows split over threads (same values)."""
    n, dims = out.shape
    r = ip[IP_RANDOMIZE]
    for row in prange(n):
        idx = np.uint64(start) + np.uint64(row)
        for d in range(dims):
            out[row, d] = _value(ip, tu, idx, d, r, key)


def fill_points(ctx, px, py, start, out, pixel_given):
    """Per-pixel points without the per-value dispatch (same values)."""
    if ctx.mapping != "per-pixel" or ctx.ip_random_dims:
        return False
    from ..kernel import randomization_key
    key = np.uint64(randomization_key(ctx.ip, np.int64(px), np.int64(py)))
    fill = _fill_rows_parallel if out.size >= (1 << 16) else _fill_rows
    fill(ctx.ip, ctx.tu, key, np.uint64(start), out)
    return True
