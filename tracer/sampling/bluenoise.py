"""Screen-space blue-noise error: per-pixel key/rank tiles shared by ``sobol-bluenoise``
and ``pmj02-bluenoise``.

Heitz, Belcour, Ostromoukhov, Coeurjolly, Iehl 2019, "A Low-Discrepancy Sampler
that Distributes Monte Carlo Errors as a Blue Noise in Screen Space" (SIGGRAPH
Talks), in the form OpenQMC's blue-noise variants use (one key and one rank
table, read at a toroidally shifted pixel per dimension pair):

* every pixel of a T x T tile holds a 32-bit *key*, the whole randomization of
  its point set (scramble seeds, index shuffle, pmj02 table choice), and a
  *rank* r < N that is XOR-ed into the sample index (it chooses which aligned
  sub-block of the pixel's N points comes first; random, see the script);
* the keys are a permutation of random keys, arranged by
  ``scripts/optimize_bluenoise_keys.py`` so that the per-pixel errors of test
  integrands are negatively correlated between neighbouring pixels (blue
  noise) for N samples;
* pair p of dimensions of pixel (x, y) reads the tile at ((x + dx_p) mod T,
  (y + dy_p) mod T): the shift o_p = (base + p * SHIFT_STRIDE) mod T^2, dx_p =
  o_p mod T, dy_p = o_p div T, base = hash(seed).  The stride is odd, so pairs
  p < T^2 get distinct shifts (distinct keys) for every seed; a shifted tile is
  as blue as the tile.
* randomization ``owen`` (default): base = hash(seed), and every coordinate is
  then nested-scrambled once more with a seed of (seed, dimension) that is the
  same for all pixels (Owen 1995 scrambling composed with the pixel's own keeps
  every (0, m, 2)-net).  Over seeds a pixel's points are then uniformly
  distributed (an RQMC randomization, unbiased), while neighbouring pixels
  still differ by the optimized keys: measured on held-out Heavisides, the
  neighbour anticorrelation keeps about 70% of its value at 1 and 4 spp.  ``none``: base = 0 and no extra scramble, the optimized tile as it is
  (deterministic; the strongest blue noise).

The tables (``data/bluenoise_keys.npz``) hold one key tile (and, for Sobol',
one rank tile) per target sample count N in ``LEVELS``; a sampler built for n
samples per pixel uses the smallest level >= n (the last for larger n); the
blue noise is optimized for exactly N = n samples (shorter prefixes are not).
"""
from __future__ import annotations

import os
import zlib

import numpy as np
from numba import njit

from .hashing import M32, mix64
from .owen import fast_owen_scramble, shuffle_index
from .sobol import sobol_u32_tables

TABLE_PATH = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data", "bluenoise_keys.npz")
# Seeds of the key derivation (any fixed odd-looking constants; changing them invalidates the tables).
_SOBOL_KEY_MIX = np.uint64(0x6A09E667F3BCC909)
_PMJ_KEY_MIX = np.uint64(0xBB67AE8584CAA73B)
_AXIS_MIX = np.uint64(0x3C6EF372FE94F82B)
_SHIFT_MIX = np.uint64(0xA54FF53A5F1D36F1)
_GLOBAL_MIX = np.uint64(0x510E527FADE682D1)
_cache = {}


def shift_stride(tile: int) -> int:
    """Odd stride of the per-pair tile shifts: about (sqrt(5) - 1) / 2 of the T^2 pixels,
    so consecutive pairs land far apart on the torus."""
    s = int(round(tile * tile * 0.6180339887498949)) | 1
    return s % (tile * tile) if tile > 1 else 0


@njit(cache=True, nogil=True, inline="always")
def seed_shift_base(seed, log2t):
    """Seed-dependent start of the shift sequence in [0, T^2) (SplitMix64 of the seed);
    computed from ip[IP_SEED] at run time, so the seed acts like every sampler's."""
    return np.int64(mix64(np.uint64(seed) ^ _SHIFT_MIX) & np.uint64((np.int64(1) << (2 * log2t)) - 1))


def shift_base(seed: int, tile: int) -> int:
    """:func:`seed_shift_base` for a tile side ``tile`` (Python)."""
    return int(seed_shift_base(np.uint64(seed), int(tile).bit_length() - 1))


def load_tables(path: str = TABLE_PATH) -> dict:
    """The optimized tiles (cached per path); ValueError naming the file if it is unusable."""
    if path not in _cache:
        try:
            with np.load(path, allow_pickle=False) as z:
                data = {k: z[k] for k in z.files}
        except (OSError, ValueError) as e:
            raise ValueError(f"{path}: cannot read the blue-noise key tables ({e}); "
                             f"regenerate them with scripts/optimize_bluenoise_keys.py") from None
        need = ("tile", "levels", "sobol_keys", "sobol_ranks", "pmj02_keys", "pmj02_seed", "pmj02_tables",
                "pmj02_crc")
        missing = [k for k in need if k not in data]
        if missing:
            raise ValueError(f"{path}: blue-noise key tables lack {', '.join(missing)}")
        t = int(data["tile"])
        lv = data["levels"]
        if t < 1 or t & (t - 1) or any(data[k].shape != (lv.size, t, t) for k in
                                       ("sobol_keys", "sobol_ranks", "pmj02_keys")):
            raise ValueError(f"{path}: blue-noise tables have inconsistent shapes")
        _cache[path] = data
    return _cache[path]


def level_for(n: int, levels) -> int:
    """Index of the smallest level >= n (the last level for larger n)."""
    for k, lv in enumerate(levels):
        if n <= int(lv):
            return k
    return len(levels) - 1


def beyond_levels(name: str, n: int, levels):
    """The one-line warning for ``n`` samples per pixel beyond the largest level the tiles were
    optimized for (None within them): the points stay as stratified, their errors stop being
    blue noise in screen space."""
    top = int(max(int(v) for v in levels))
    if n <= top:
        return None
    return (f"{name} at {n} samples per pixel: its blue-noise tiles were optimized for at most {top}, so the "
            f"blue-noise property of the error ends there (the points stay as well stratified; "
            f"use <= {top} spp for blue-noise error)")


def pmj02_prefix_crc(tables: np.ndarray) -> int:
    """CRC-32 of the first 16 points of every pmj02 table (uint32[count, >=16, 2]): the
    tables the pmj02 keys were optimized for must be the ones the sampler generates."""
    return zlib.crc32(np.ascontiguousarray(tables[:, :16, :], dtype="<u4").tobytes())


@njit(cache=True, nogil=True, inline="always")
def global_scramble_seed(seed, dim):
    """Seed of the per-seed nested scramble of dimension ``dim`` (the same for every
    pixel): the randomization ``owen`` on top of the tile (see module doc)."""
    return mix64(mix64(np.uint64(seed) ^ _GLOBAL_MIX) + np.uint64(dim) * np.uint64(0x9E3779B97F4A7C15)) & M32


@njit(cache=True, nogil=True, inline="always")
def tile_entry(ip_log2t, base, stride, px, py, pair, decorrelate):
    """Offset (y * T + x) of the tile entry pair ``pair`` of pixel (px, py) reads."""
    mask = (np.int64(1) << (2 * ip_log2t)) - 1
    tmask = (np.int64(1) << ip_log2t) - 1
    o = (base + np.int64(pair) * stride) & mask
    dx = o & tmask
    dy = o >> ip_log2t
    if decorrelate == 0:
        return (dy << ip_log2t) | dx
    x = (np.int64(px) + dx) & tmask
    y = (np.int64(py) + dy) & tmask
    return (y << ip_log2t) | x


@njit(cache=True, nogil=True, inline="always")
def sobol_key_seeds(key):
    """(index-shuffle seed, scramble seed of axis 0, of axis 1) of a 32-bit pixel key."""
    h = mix64(np.uint64(key) ^ _SOBOL_KEY_MIX)
    g = mix64(h ^ _AXIS_MIX)
    return h & M32, h >> np.uint64(32), g & M32


@njit(cache=True, nogil=True, inline="always")
def sobol_bn_u32(tu, sobol_bytes_off, key, rank, index, axis):
    """Axis ``axis`` (0/1) of point ``index`` of the pixel configuration (key, rank),
    unscrambled-value stage excluded: Sobol' dims 0/1 (natural order) at the index
    shuffle(index XOR rank).  The XOR maps [0, 2^m) onto an aligned block of 2^m
    indices; the nested index shuffle (Burley 2020) maps aligned blocks onto aligned
    blocks; Sobol' dims 0/1 over an aligned block of 2^m indices are a (0, m, 2)-net."""
    s0, s1, s2 = sobol_key_seeds(key)
    j = (np.uint64(index) ^ np.uint64(rank)) & M32
    i2 = shuffle_index(j, s0, M32)
    v = sobol_u32_tables(tu, sobol_bytes_off, axis, i2)
    return fast_owen_scramble(v, s1 if axis == 0 else s2)


@njit(cache=True, nogil=True, inline="always")
def pmj_key_parts(key, ntab):
    """(table, scramble seed of axis 0, of axis 1) of a 32-bit pixel key."""
    h = mix64(np.uint64(key) ^ _PMJ_KEY_MIX)
    g = mix64(h ^ _AXIS_MIX)
    return np.int64((h >> np.uint64(40)) % np.uint64(ntab)), h & M32, g & M32


@njit(cache=True, nogil=True, inline="always")
def pmj_bn_u32(tu, tab_off, log2n, ntab, key, index, axis):
    """Axis ``axis`` of point ``index`` (already shuffled, < 2^log2n) of pmj02 table
    key-chosen among ``ntab`` tables (uint32[ntab, 2^log2n, 2] at ``tab_off``),
    Owen-scrambled with the key's seeds (nested scrambling keeps every (0, m, 2)-net)."""
    t, s1, s2 = pmj_key_parts(key, ntab)
    n = np.int64(1) << log2n
    v = np.uint64(tu[tab_off + ((t * n + np.int64(index)) << 1) + axis])
    return fast_owen_scramble(v, s1 if axis == 0 else s2)
