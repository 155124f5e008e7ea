"""Sobol' (0, s)-sequence in base 2 (Sobol' 1967) with Joe–Kuo direction
numbers (Joe & Kuo 2008, derived from scipy's public API, see
:mod:`tracer.sampling.sobol_matrices`), and pbrt's global image-plane mapping
(pbrt-v3 §7.7, see :mod:`tracer.sampling.sobol`).

Sample index i is the Sobol' point of Gray code i ^ (i >> 1) (the XOR of the
columns of its set bits), scipy's order, in the renderer and in ``points()``
alike: ``points("sobol", n, d, randomize="none")`` equals
``scipy.stats.qmc.Sobol(d, scramble=False).random(n)`` bit for bit.  Every
aligned block of 2^m indices holds the same point set as in natural order.
The global mapping's ``sample_index`` returns the inverse Gray code of the
natural-order index pbrt's interval-to-index computes.
Randomizations act on the 32-bit integer (:func:`tracer.sampling.base2.finish_u32`).
"""
import numpy as np
from numba import njit, prange

from ..base2 import finish_u32
from ..catalogue import SamplerInfo
from ..context import IP_A, IP_J_LIMIT, IP_MAPPING, IP_RANDOMIZE, IP_TU_AUX, IP_TU_AUX2, IP_TU_SOBOL, \
    IP_TU_SOBOL_BYTES, MAPPING_GLOBAL, RAND_OWEN
from ..hashing import M32, clamp_unit, dim_key, reverse_bits32, u32_to_unit
from ..owen import owen_scramble_of_reversed
from ..sobol import (global_inverse_columns, gray_code, inverse_gray_code, sobol_global_index,
                     sobol_in_pixel_u32, sobol_u32_tables)
from ..sobol_matrices import sobol_byte_tables, sobol_byte_tables_reversed, sobol_matrices

INFO = SamplerInfo(
    name="sobol", family="sobol", sid=8, kind="sequence",
    randomizations=("none", "cranley-patterson", "digit-shift", "permute-digits", "owen", "owen-exact"),
    default="owen", mappings=("per-pixel", "global"), max_dims=1024, max_index=1 << 32,
    summary="Sobol' with Joe–Kuo direction numbers (derived from scipy), Gray-code order like scipy",
    padding="native: 1024 dimensions",
    label="Sobol", description="Sobol (0,2)-sequence with Joe-Kuo direction numbers",
    reference="Sobol' 1967; Joe & Kuo 2008; pbrt-v4 §8.7",
)


def build(cfg, tables):
    mats = sobol_matrices()
    ip = tables.ip
    ip[IP_TU_SOBOL] = tables.add_u32(mats)
    ip[IP_TU_SOBOL_BYTES] = tables.add_u32(sobol_byte_tables())
    if cfg.randomize == "owen":
        ip[IP_TU_AUX2] = tables.add_u32(sobol_byte_tables_reversed())     # block's Owen path
    tables.custom_index = cfg.mapping == "global"
    if cfg.mapping != "global":
        return
    width, height, n = cfg.width, cfg.height, cfg.n
    m = 0
    while (1 << m) < max(width, height):
        m += 1
    if m > 16:
        raise ValueError(f"global Sobol' mapping supports images up to 65536 pixels wide, got {width}x{height}")
    ip[IP_A] = m
    if m > 0:
        ip[IP_TU_AUX] = tables.add_u32(global_inverse_columns(mats, m))
    if n and (n - 1) >> (32 - 2 * m):
        raise ValueError(f"global Sobol' mapping on a {width}x{height} image supports at most "
                         f"{1 << (32 - 2 * m)} samples per pixel (indices < 2^32), got {n}")
    ip[IP_J_LIMIT] = 1 << (32 - 2 * m)


@njit(cache=True, nogil=True)
def value(ip, tu, tf, px, py, index, dim, key):
    v = sobol_u32_tables(tu, ip[IP_TU_SOBOL_BYTES], dim, gray_code(index))
    if ip[IP_MAPPING] == MAPPING_GLOBAL and dim < 2:
        return clamp_unit(u32_to_unit(sobol_in_pixel_u32(v, ip[IP_A])))
    return finish_u32(v, ip[IP_RANDOMIZE], dim_key(key, dim))


@njit(cache=True, nogil=True)
def block(ip, tu, tf, px, py, index, d0, count, key, out):
    g = gray_code(index)
    r = ip[IP_RANDOMIZE]
    glob = ip[IP_MAPPING] == MAPPING_GLOBAL
    if r == RAND_OWEN and not glob:
        # The renderer's default: the bit-reversed tables give reverse(v) directly, so
        # the scramble reverse(LK(reverse(v))) of finish_u32 needs one reversal, not two.
        rev = ip[IP_TU_AUX2]
        for k in range(count):
            d = d0 + k
            rv = sobol_u32_tables(tu, rev, d, g)
            out[k] = clamp_unit(u32_to_unit(owen_scramble_of_reversed(rv, dim_key(key, d) & M32)))
        return
    off = ip[IP_TU_SOBOL_BYTES]
    a = ip[IP_A]
    for k in range(count):
        d = d0 + k
        v = sobol_u32_tables(tu, off, d, g)
        if glob and d < 2:
            out[k] = clamp_unit(u32_to_unit(sobol_in_pixel_u32(v, a)))
        else:
            out[k] = finish_u32(v, r, dim_key(key, d))


@njit(cache=True, nogil=True)
def sample_index(ip, tu, tf, px, py, j):
    return inverse_gray_code(sobol_global_index(ip, tu, px, py, j))


# ---- points(): the Gray-code walk (scipy's order) -------------------------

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
    each is then finished by the same ``finish_u32`` as :func:`value`."""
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
                out[r, d] = clamp_unit(u32_to_unit(owen_scramble_of_reversed(v[d], keys[d])))
            i += np.uint64(1)
            if r + 1 < r1:
                c = _ctz(i)
                for d in range(dims):
                    v[d] ^= rcols[d * 32 + c]
        return
    for r in range(r0, r1):
        for d in range(dims):
            out[r, d] = finish_u32(v[d], rz, keys[d])
        i += np.uint64(1)
        if r + 1 < r1:
            c = _ctz(i)
            for d in range(dims):
                v[d] ^= np.uint64(tu[mat + d * 32 + c])


@njit(cache=True, nogil=True, parallel=True)
def _sobol_rows_parallel(ip, tu, start, key, out):
    """:func:`_sobol_rows` split over threads in chunks of 4096 rows (same values)."""
    n = out.shape[0]
    chunk = 4096
    for c in prange((n + chunk - 1) // chunk):
        _sobol_rows(ip, tu, start, c * chunk, min(n, (c + 1) * chunk), key, out)


def fill_points(ctx, px, py, start, out, pixel_given):
    """Per-pixel points by the Gray-code walk (scipy's order)."""
    if ctx.mapping != "per-pixel" or ctx.ip_random_dims or ctx.n:
        return False
    from ..kernel import randomization_key
    key = np.uint64(randomization_key(ctx.ip, np.int64(px), np.int64(py)))
    if out.size >= (1 << 16):
        _sobol_rows_parallel(ctx.ip, ctx.tu, np.uint64(start), key, out)
    else:
        _sobol_rows(ctx.ip, ctx.tu, np.uint64(start), 0, out.shape[0], key, out)
    return True


def net_matrices(cfg, m):
    """(the m x m leading blocks of the generator matrices, base 2), for
    :func:`tracer.sampling.net_quality.generator_matrices`: Joe-Kuo's, as ``digital-net``
    holds them (Gray-code order only permutes the points inside each aligned block of 2^m)."""
    from .digital_net import default_matrices
    return default_matrices()[:, :m, :m].copy(), 2
