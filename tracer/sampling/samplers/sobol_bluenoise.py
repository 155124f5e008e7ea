"""Blue-noise screen-space Sobol': Owen-scrambled Sobol' (0, 2) pairs whose per-pixel
scrambling and ranking keys come from an optimized tile, so that neighbouring pixels'
errors are negatively correlated (blue noise in screen space).

Pair p of dimensions (2p, 2p+1) of pixel (x, y) reads the key K and rank r of the
tile entry at the pair's toroidal shift (``tracer.sampling.bluenoise``); sample i
is Sobol' dimensions 0/1 (natural order) at the index shuffle_K(i XOR r) (Burley's
nested index shuffle), each coordinate Owen-scrambled (hashed, Burley 2020) with
a seed derived from K; randomization ``owen`` (default) then applies one more
nested scramble per (seed, dimension), the same in every pixel, and moves the
tile with the seed (unbiased over seeds), ``none`` uses the tile as it is.
Every power-of-two prefix of every pair of every pixel is a (0, m, 2)-net (XOR
and the nested shuffle map [0, 2^m) onto an aligned block).  The keys were
placed by ``scripts/optimize_bluenoise_keys.py`` (random keys, greedy pixel swaps
minimizing the Gaussian-weighted correlation of neighbouring pixels' N-sample
error vectors over oriented Heaviside test integrands); the ranks are random;
one key/rank tile per target sample count N (1, 2, 4, 8, 16; the sampler takes
the smallest N >= spp, blue for exactly N samples).

Reference: Heitz, Belcour, Ostromoukhov, Coeurjolly, Iehl 2019, "A Low-Discrepancy
Sampler that Distributes Monte Carlo Errors as a Blue Noise in Screen Space",
SIGGRAPH Talks; key/rank tables with per-domain shifts as in OpenQMC
(AcademySoftwareFoundation/openqmc, sobolbn); Burley 2020, JCGT 9(4).
"""
import numpy as np
from numba import njit

from ..bluenoise import (beyond_levels, global_scramble_seed, level_for, load_tables, seed_shift_base, shift_stride,
                         sobol_bn_u32, tile_entry)
from ..catalogue import SamplerInfo
from ..context import (IP_A, IP_C, IP_D, IP_DECORRELATE, IP_RANDOMIZE, IP_SEED, IP_TU_AUX, IP_TU_AUX2,
                       IP_TU_SOBOL_BYTES, RAND_NONE)
from ..hashing import clamp_unit, u32_to_unit
from ..owen import fast_owen_scramble

INFO = SamplerInfo(
    name="sobol-bluenoise", family="sobol", sid=18, kind="set",
    randomizations=("owen", "none"), default="owen",
    mappings=("per-pixel",),
    max_dims=8192, max_index=1 << 32,
    summary="Owen-scrambled Sobol' pairs with optimized per-pixel scrambling keys (and random ranking keys) "
            "(errors as blue noise in screen space; tiles for N = 1, 2, 4, 8, 16 spp)",
    padding="pairs (2p, 2p+1): the key/rank tile read at a distinct toroidal shift per pair "
            "(4096 pairs), Sobol' dims 0/1 at a shuffled index",
    label="Sobol' Blue Noise",
    description="Owen-scrambled Sobol' with per-pixel keys optimized so that errors form a "
                "blue noise in screen space (Heitz et al. 2019)",
    reference="Heitz, Belcour, Ostromoukhov, Coeurjolly, Iehl 2019, A Low-Discrepancy Sampler that "
              "Distributes Monte Carlo Errors as a Blue Noise in Screen Space (SIGGRAPH Talks)",
    options=(),
)


def build(cfg, tables):
    """Tile of the level for cfg.n (smallest optimized N >= n) and Sobol' dims 0/1."""
    from ..sobol_matrices import sobol_byte_tables
    data = load_tables()
    t = int(data["tile"])
    if 2 * t * t < INFO.max_dims:
        raise ValueError(f"blue-noise tile {t}x{t} gives {t * t} distinct pair shifts, fewer than "
                         f"max_dims / 2 = {INFO.max_dims // 2}: regenerate the tables")
    note = beyond_levels(INFO.name, int(cfg.n), data["levels"])
    if note:
        tables.warnings.append(note)
    k = level_for(int(cfg.n), data["levels"])
    tables.ip[IP_A] = t.bit_length() - 1
    tables.ip[IP_C] = shift_stride(t)
    tables.ip[IP_D] = int(data["levels"][k])
    tables.ip[IP_TU_AUX] = tables.add_u32(data["sobol_keys"][k])
    tables.ip[IP_TU_AUX2] = tables.add_u32(data["sobol_ranks"][k].astype(np.uint32))
    tables.ip[IP_TU_SOBOL_BYTES] = tables.add_u32(sobol_byte_tables()[:2])


@njit(cache=True, nogil=True, inline="always")
def _base(ip):
    """Start of the pairs' tile shifts: hash(seed) for ``owen``, 0 for ``none``."""
    if ip[IP_RANDOMIZE] == RAND_NONE:
        return np.int64(0)
    return seed_shift_base(ip[IP_SEED], ip[IP_A])


@njit(cache=True, nogil=True)
def value(ip, tu, tf, px, py, index, dim, key):
    e = tile_entry(ip[IP_A], _base(ip), ip[IP_C], px, py, dim >> 1,
                   ip[IP_DECORRELATE])
    k = tu[ip[IP_TU_AUX] + e]
    r = tu[ip[IP_TU_AUX2] + e]
    v = sobol_bn_u32(tu, ip[IP_TU_SOBOL_BYTES], k, r, index, dim & 1)
    if ip[IP_RANDOMIZE] != RAND_NONE:
        v = fast_owen_scramble(v, global_scramble_seed(ip[IP_SEED], dim))
    return clamp_unit(u32_to_unit(v))
