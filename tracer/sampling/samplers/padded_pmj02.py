"""Padded pmj02: every pair of dimensions reads one progressive multi-jittered (0, 2)
table at its own shuffled index, with its own scrambling (Burley 2020's padding, on
pmj02 instead of Sobol').

One pmj02 table of 2^ceil(log2 n) points is generated from the seed
(``tracer.sampling.pmj02``).  Pair p of dimensions (2p, 2p+1) has the key
k_p = hash(pixel key, p); its sample index is shuffled inside its octave
[2^h, 2^(h+1)) by a nested scramble of the low h bits seeded by k_p and h
(``prefix_shuffle.octave_shuffle``), which maps every power-of-two prefix onto
itself, so each pair's first 2^m points are the table's first 2^m points: a
(0, m, 2)-net, and for m = 2k stratified on the 2^k x 2^k grid.  (Burley's
shuffle of the whole index, as ``padded`` uses on Sobol', would move a prefix onto
another aligned block, which pmj02 does not promise to be a net.)  The two
coordinates are randomized with seeds from k_p: ``owen`` (default, hashed nested
scramble), ``owen-exact`` or ``digit-shift``; each keeps every elementary interval
count.

Reference: Burley 2020, "Practical Hash-based Owen Scrambling", JCGT 9(4);
Christensen, Kensler, Kilpatrick 2018, "Progressive Multi-Jittered Sample
Sequences", CGF 37(4).
"""
import numpy as np
from numba import njit

from ..base2 import finish_u32
from ..catalogue import SamplerInfo
from ..context import IP_A, IP_RANDOMIZE, IP_TU_AUX
from ..hashing import dim_key
from ..prefix_shuffle import octave_shuffle

INFO = SamplerInfo(
    name="padded-pmj02", family="sobol", sid=20, kind="set",
    randomizations=("owen", "owen-exact", "digit-shift"), default="owen",
    mappings=("per-pixel",),
    max_dims=65536, max_index=1 << 16,
    summary="padded pmj02: one pmj02 table (Christensen et al. 2018) per seed, every pair at a "
            "prefix-keeping shuffled index with its own scrambling, n <= 65536",
    padding="pairs (2p, 2p+1): the same pmj02 table, index shuffled within octaves [2^h, 2^(h+1)) "
            "and values scrambled per pair",
    label="Padded PMJ02",
    description="Pairs of dimensions from one progressive multi-jittered (0,2) table, each pair "
                "with its own index shuffle and scrambling",
    reference="Burley 2020, Practical Hash-based Owen Scrambling (JCGT 9(4)); Christensen, Kensler, "
              "Kilpatrick 2018, Progressive Multi-Jittered Sample Sequences",
    options=("construction_seed",),
)


def build(cfg, tables):
    from ..pmj02 import PMJ02_MAX_N, construction_seed, pmj02_tables
    n = int(cfg.n)
    if n > min(PMJ02_MAX_N, INFO.max_index):
        raise ValueError(f"padded-pmj02 supports n <= {min(PMJ02_MAX_N, INFO.max_index)} samples per "
                         f"pixel, got {n}")
    log2n = max(0, (n - 1).bit_length())
    tables.ip[IP_A] = log2n
    tables.ip[IP_TU_AUX] = tables.add_u32(pmj02_tables(log2n, construction_seed(cfg), 1)[0])


@njit(cache=True, nogil=True)
def value(ip, tu, tf, px, py, index, dim, key):
    pk = dim_key(key, np.uint64(dim >> 1))
    i = octave_shuffle(index, pk >> np.uint64(32))
    v = np.uint64(tu[ip[IP_TU_AUX] + (np.int64(i) << 1) + (dim & 1)])
    return finish_u32(v, ip[IP_RANDOMIZE], dim_key(pk, np.uint64(dim & 1)))
