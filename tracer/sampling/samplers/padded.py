"""Padded, shuffled, Owen-scrambled 2D Sobol' (Burley 2020, "Practical Hash-based
Owen Scrambling", JCGT 9(4); Cycles "Sobol-Burley", pbrt-v4 PaddedSobolSampler).

Dimensions come in pairs (2p, 2p+1).  Pair p has its own key k_p =
hash(pixel, seed, p); its sample index is Owen-scrambled as a reversed-bit
integer (``shuffle_index``), which permutes indices but maps every aligned
block of 2^m indices onto an aligned block — so every power-of-two prefix of
every pair is still a (0, m, 2)-net, while different pairs are decorrelated.
The pair's two coordinates are Sobol' dimensions 0 and 1 (natural order) at
that index, each scrambled with its own seed.  Randomizations: ``owen``
(default, hash-based), ``owen-exact``, ``digit-shift``.
"""
import numpy as np
from numba import njit

from ..base2 import finish_u32
from ..catalogue import SamplerInfo
from ..context import IP_RANDOMIZE, IP_TU_SOBOL_BYTES
from ..hashing import M32, dim_key
from ..owen import shuffle_index
from ..sobol import sobol_u32_tables
from ..sobol_matrices import sobol_byte_tables

INFO = SamplerInfo(
    name="padded", sid=12, kind="sequence", randomizations=("owen", "owen-exact", "digit-shift"),
    default="owen", mappings=("per-pixel",), max_dims=1 << 16, max_index=1 << 32,
    summary="padded 2D Owen-scrambled Sobol' (Burley 2020; Cycles Sobol-Burley, pbrt PaddedSobol)",
    padding="pairs (2p, 2p+1): Sobol' dims 0/1 at an Owen-shuffled index, per-pair seeds",
    label="Padded 2D", description="2D sets shuffled independently per dimension pair",
    reference="Burley 2020, Practical Hash-based Owen Scrambling (JCGT 9(4)); pbrt-v4 §8.7.6",
)


def build(cfg, tables):
    tables.ip[IP_TU_SOBOL_BYTES] = tables.add_u32(sobol_byte_tables()[:2])
    tables.custom_index = False


@njit(cache=True, nogil=True)
def value(ip, tu, tf, px, py, index, dim, key):
    pk = dim_key(key, np.uint64(dim >> 1))
    i2 = shuffle_index(index, pk >> np.uint64(32), M32)
    v = sobol_u32_tables(tu, ip[IP_TU_SOBOL_BYTES], dim & 1, i2)
    return finish_u32(v, ip[IP_RANDOMIZE], dim_key(pk, np.uint64(dim & 1)))
