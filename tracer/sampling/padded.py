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

from .base2 import finish_u32
from .context import IP_TU_SOBOL_BYTES
from .hashing import M32, dim_key
from .owen import shuffle_index
from .sobol import sobol_u32_tables


@njit(cache=True, nogil=True, inline="always")
def padded_value(ip, tu, idx, d, r, key):
    pk = dim_key(key, np.uint64(d >> 1))
    i2 = shuffle_index(idx, pk >> np.uint64(32), M32)
    v = sobol_u32_tables(tu, ip[IP_TU_SOBOL_BYTES], d & 1, i2)
    return finish_u32(v, r, dim_key(pk, np.uint64(d & 1)))
