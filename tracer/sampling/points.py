"""Python-facing API: ``points`` and ``samplers``, built on the renderer's kernels."""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from .base2 import finish_u32
from .context import (IP_MAPPING, IP_MAX_DIMS, IP_N, IP_RANDOM_DIMS_LEN, IP_RANDOMIZE, IP_SAMPLER, IP_TU_SOBOL,
                      IP_TU_SOBOL_BYTES, MAPPING_GLOBAL, RAND_OWEN, S_HALTON, S_SOBOL)
from .hashing import M32, clamp_unit, dim_key, reverse_bits32, u32_to_unit
from .owen import lk_hash_vegdahl
from .sobol import gray_code, sobol_u32_tables
from .kernel import _halton_value, pixel_sample_index, randomization_key, sample_value
from .registry import SPECS, get_spec, make_context, _check_int


@njit(cache=True, nogil=True, inline="always")
def _ctz(i):
    c = 0
    t = np.uint64(i)
    while (t & np.uint64(1)) == np.uint64(0):
        t >>= np.uint64(1)
        c += 1
    return c


@njit(cache=True, nogil=True)
def _sobol_rows(ip, tu, start, r0, r1, key, out):
    """Rows r0..r1-1 of per-pixel Sobol' points: the Gray-code index walk
    (point i+1 = point i XOR column ctz(i+1), as scipy does) gives the same
    32-bit integers as ``sobol_u32_tables(gray(i))``, which starts the walk;
    each is then finished by the same ``finish_u32`` as ``_sobol_value``."""
    dims = out.shape[1]
    rz = ip[IP_RANDOMIZE]
    mat = ip[IP_TU_SOBOL]
    tab = ip[IP_TU_SOBOL_BYTES]
    v = np.empty(dims, dtype=np.uint64)
    keys = np.empty(dims, dtype=np.uint64)
    i = start + np.uint64(r0)
    g = gray_code(i)
    for d in range(dims):
        v[d] = sobol_u32_tables(tu, tab, d, g)
        keys[d] = dim_key(key, np.uint64(d))
    if rz == RAND_OWEN:
        # Walk the bit-reversed integers (reversal commutes with XOR), so the
        # scramble rev(LK(rev(v))) needs one reversal per value instead of two.
        rcols = np.empty(dims * 32, dtype=np.uint64)
        for d in range(dims):
            v[d] = reverse_bits32(v[d])
            keys[d] = keys[d] & M32
            for k in range(32):
                rcols[d * 32 + k] = reverse_bits32(np.uint64(tu[mat + d * 32 + k]))
        for r in range(r0, r1):
            for d in range(dims):
                out[r, d] = clamp_unit(u32_to_unit(reverse_bits32(lk_hash_vegdahl(v[d], keys[d]))))
            i += np.uint64(1)
            if r + 1 < r1:
                c = _ctz(i)
                for d in range(dims):
                    v[d] ^= rcols[d * 32 + c]
        return
    for r in range(r0, r1):
        for d in range(dims):
            out[r, d] = finish_u32(v[d], rz, keys[d])
        # advance to index i + 1
        i += np.uint64(1)
        if r + 1 < r1:
            c = _ctz(i)
            for d in range(dims):
                v[d] ^= np.uint64(tu[mat + d * 32 + c])


@njit(cache=True, nogil=True)
def _fill(ip, tu, tf, px, py, start, out):
    # Exactly sample_value(ip, tu, tf, px, py, idx, d) for every element; for
    # sobol and halton the dispatch and the pixel's key are hoisted out of the
    # loops (the same inlined _sobol_value/_halton_value sample_value runs).
    n, dims = out.shape
    key = randomization_key(ip, px, py)
    if (ip[IP_SAMPLER] == S_SOBOL and ip[IP_MAPPING] != MAPPING_GLOBAL and dims <= ip[IP_MAX_DIMS]
            and ip[IP_N] == 0):
        # The dispatch of sample_value resolved once; the Gray-code walk gives the
        # same integers as _sobol_value (tested), finished by the same finish_u32.
        _sobol_rows(ip, tu, np.uint64(start), 0, n, key, out)
        return
    if (ip[IP_SAMPLER] == S_HALTON and ip[IP_MAPPING] != MAPPING_GLOBAL and dims <= ip[IP_MAX_DIMS]):
        rz = ip[IP_RANDOMIZE]
        for r in range(n):
            idx = np.uint64(start) + np.uint64(r)
            for d in range(dims):
                out[r, d] = _halton_value(ip, tu, idx, d, rz, key)
        return
    _fill_values(ip, tu, tf, px, py, start, out)


@njit(cache=True, nogil=True)
def _fill_values(ip, tu, tf, px, py, start, out):
    n, dims = out.shape
    for r in range(n):
        idx = pixel_sample_index(ip, tu, tf, px, py, np.uint64(start) + np.uint64(r))
        for d in range(dims):
            out[r, d] = sample_value(ip, tu, tf, px, py, idx, d)


@njit(cache=True, nogil=True, parallel=True)
def _fill_parallel(ip, tu, tf, px, py, start, out):
    """:func:`_fill` for per-pixel sobol and halton, rows split over threads
    (chunks of 4096 rows; every element is computed exactly as in _fill)."""
    n, dims = out.shape
    key = randomization_key(ip, px, py)
    sid = ip[IP_SAMPLER]
    rz = ip[IP_RANDOMIZE]
    chunk = 4096
    nchunks = (n + chunk - 1) // chunk
    for c in prange(nchunks):
        r1 = min(n, (c + 1) * chunk)
        for r in range(c * chunk, r1):
            idx = np.uint64(start) + np.uint64(r)
            if sid == S_SOBOL:
                if r == c * chunk:
                    _sobol_rows(ip, tu, np.uint64(start), c * chunk, r1, key, out)
            else:
                for d in range(dims):
                    out[r, d] = _halton_value(ip, tu, idx, d, rz, key)


def _fill_any(ctx, px, py, start, out):
    ip = ctx.ip
    if ip[IP_RANDOM_DIMS_LEN] > 0:      # option random_dims: value by value, as the renderer draws them
        _fill_values(ctx.ip, ctx.tu, ctx.tf, np.int64(px), np.int64(py), np.uint64(start), out)
        return
    big = out.size >= (1 << 16)
    if (big and ip[IP_SAMPLER] in (S_SOBOL, S_HALTON) and ip[IP_MAPPING] != MAPPING_GLOBAL
            and ip[IP_N] == 0 and out.shape[1] <= ip[IP_MAX_DIMS]):
        _fill_parallel(ctx.ip, ctx.tu, ctx.tf, np.int64(px), np.int64(py), np.uint64(start), out)
    else:
        _fill(ctx.ip, ctx.tu, ctx.tf, np.int64(px), np.int64(py), np.uint64(start), out)


def points(sampler, n, dims, *, seed=0, randomize=None, start=0, **options):
    """Points of a sampler, computed by the same Numba kernels the renderer calls.

    Parameters
    ----------
    sampler : str
        Sampler name (see :func:`samplers`).
    n : int
        Number of points (> 0).
    dims : int
        Dimensions per point, 1 <= dims <= the sampler's maximum.
    seed : int, default 0
        Non-negative seed of the randomization.
    randomize : str or None
        Randomization; None = the sampler's default (see :func:`samplers`).
    start : int, default 0
        Index of the first point (like scipy's ``fast_forward``).  For a set,
        ``start + n`` must not exceed the set size.
    **options
        ``pixel=(x, y)`` (default (0, 0)), ``width``, ``height``, ``mapping``
        reproduce what the renderer consumed for that pixel: row j is the
        pixel's j-th sample, ``pixel_sample_index`` then ``sample_value``
        (dimensions 0, 1 are in-pixel offsets).  ``set_size`` (sets; default
        ``start + n``).  Other options go to :func:`make_context`.

    Returns
    -------
    ndarray of shape (n, dims), float64, every value in [0, 1) (and < 1 in float32).

    Raises
    ------
    ValueError
        Bad sampler/randomization/option, n <= 0, dims out of range, negative
        seed or start, indices beyond the sampler's range or the set size.
    """
    spec = get_spec(sampler)
    n = _check_int("n", n, 1)
    dims = _check_int("dims", dims, 1)
    start = _check_int("start", start, 0)
    pixel = options.pop("pixel", None)
    mapping = options.pop("mapping", "per-pixel")
    width = options.pop("width", None)
    height = options.pop("height", None)
    if pixel is None:
        px, py = 0, 0
    else:
        try:
            px, py = (int(pixel[0]), int(pixel[1]))
        except (TypeError, ValueError, IndexError):
            raise ValueError(f"pixel must be a pair of integers (x, y), got {pixel!r}") from None
    if px < 0 or py < 0:
        raise ValueError(f"pixel coordinates must be >= 0, got {(px, py)}")
    width = px + 1 if width is None else width
    height = py + 1 if height is None else height
    if px >= width or py >= height:
        raise ValueError(f"pixel {(px, py)} lies outside the {width}x{height} image")

    if spec.name == "mt19937" and pixel is None and mapping == "per-pixel":
        # The numpy.random.RandomState(seed) stream (see mt19937.py).
        from .mt19937 import mt19937_fill
        make_context(sampler, randomize, seed=seed, **options)   # validation only
        out = np.empty((n, dims), dtype=np.float64)
        mt19937_fill(np.uint64(seed), start, out)
        return out

    if dims > spec.max_dims:
        raise ValueError(f"sampler {spec.name!r} supports at most {spec.max_dims} dimensions, got {dims}")
    set_n = 0
    if spec.kind == "set" or (spec.name == "lattice" and options.get("vector") == "fibonacci"):
        set_n = _check_int("set_size", options.pop("set_size", start + n), 1)
        if start + n > set_n:
            raise ValueError(f"sampler {spec.name!r} is a set of N = {set_n} points: indices "
                             f"{start}..{start + n - 1} reach beyond N")
    else:
        options.pop("set_size", None)
        if start + n > spec.max_index:
            raise ValueError(f"sampler {spec.name!r} supports sample indices below {spec.max_index}, "
                             f"got start + n = {start + n}")
    ctx = make_context(sampler, randomize, mapping=mapping, seed=seed, n=set_n, width=width,
                       height=height, **options)
    out = np.empty((n, dims), dtype=np.float64)
    _fill_any(ctx, px, py, start, out)
    return out


def samplers():
    """Every sampler with its valid randomizations, mappings and limits.

    Returns
    -------
    list of dict
        Keys: ``name``, ``kind`` ("sequence" or "set"), ``randomizations``,
        ``default_randomization``, ``mappings``, ``max_dims``, ``max_index``
        (exclusive bound on sample indices; sets: N), ``summary``,
        ``padding`` (how dimensions beyond the construction are produced).
    """
    return [dict(name=s.name, kind=s.kind, is_set=s.kind == "set", randomizations=list(s.randomizations),
                 default_randomization=s.default, mappings=list(s.mappings), max_dims=s.max_dims,
                 max_index=s.max_index, summary=s.summary, padding=s.padding)
            for s in SPECS.values()]
