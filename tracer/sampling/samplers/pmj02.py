"""Progressive multi-jittered (0, 2) sequence (Christensen, Kensler, Kilpatrick
2018, "Progressive Multi-Jittered Sample Sequences", EGSR): every power-of-two
prefix is stratified in every elementary interval of base 2 and is Latin
(multi-jittered).  Tables are generated per context by this project's own
generator (:mod:`tracer.sampling.pmj02`), 8 independent ones; pair p of
dimensions uses one of them (chosen by the pair's key) with the index shuffled
inside each octave [2^h, 2^(h+1)), which keeps every power-of-two prefix the
same set.  Randomizations act on the 32-bit integers.
"""
from numba import njit

from ..catalogue import SamplerInfo
from ..context import IP_A, IP_B, IP_RANDOMIZE, IP_TU_AUX
from ..pmj02 import PMJ02_MAX_N, PMJ02_TABLES, construction_seed, pmj02_tables, pmj02_value

INFO = SamplerInfo(
    name="pmj02", family="sobol", sid=11, kind="set",
    randomizations=("digit-shift", "owen", "cranley-patterson", "none"),
    default="digit-shift", mappings=("per-pixel",), max_dims=1 << 16, max_index=1 << 16,
    summary="progressive multi-jittered (0,2) sequence (Christensen et al. 2018), n <= 65536 (tables generated lazily)",
    padding="pairs (2p, 2p+1): one of 8 independent tables, index shuffled within octaves [2^h, 2^(h+1))",
    label="Progressive Multi-Jittered (0,2)",
    description="Christensen et al.'s progressive multi-jittered (0,2) sequence",
    reference="Christensen, Kensler, Kilpatrick 2018, Progressive Multi-Jittered Sample Sequences",
    options=("construction_seed",),
)


def build(cfg, tables):
    n = cfg.n
    if n > PMJ02_MAX_N:
        raise ValueError(f"pmj02 supports n <= {PMJ02_MAX_N} samples per pixel, got {n}")
    log2n = max(0, (n - 1).bit_length())
    tables.ip[IP_A] = log2n
    tables.ip[IP_B] = PMJ02_TABLES
    tables.ip[IP_TU_AUX] = tables.add_u32(pmj02_tables(log2n, construction_seed(cfg)))
    tables.custom_index = False


@njit(cache=True, nogil=True)
def value(ip, tu, tf, px, py, index, dim, key):
    return pmj02_value(ip, tu, index, dim, ip[IP_RANDOMIZE], key)
