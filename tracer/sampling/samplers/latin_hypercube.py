"""Latin hypercube (N-rooks) sampling (McKay, Beckman, Conover 1979, "A
Comparison of Three Methods for Selecting Values of Input Variables in the
Analysis of Output from a Computer Code", Technometrics 21(2)): every
dimension is an independent uniformly random permutation of N strata of width
1/N, jittered inside the stratum.  Randomizations as for ``stratified``.
"""
import numpy as np
from numba import njit

from ..catalogue import SamplerInfo
from ..context import IP_N, IP_RANDOMIZE, RAND_NONE
from ..hashing import dim_key, permutation_element
from ..stratified import jittered

INFO = SamplerInfo(
    name="latin-hypercube", sid=5, kind="set", randomizations=("jitter", "cranley-patterson", "none"),
    default="jitter", mappings=("per-pixel",), max_dims=1 << 16, max_index=1 << 21,
    summary="Latin hypercube (N-rooks): each dimension an independent permutation of n strata",
    padding="native: every dimension independently permuted",
    label="Latin Hypercube", description="One sample per row and column in every dimension",
    reference="McKay, Beckman, Conover 1979",
)


def build(cfg, tables):
    if cfg.n >= 1 << 21:
        raise ValueError(f"sampler {cfg.name!r} supports n < 2^21 samples per pixel, got {cfg.n}")
    tables.custom_index = False


@njit(cache=True, nogil=True)
def value(ip, tu, tf, px, py, index, dim, key):
    r = ip[IP_RANDOMIZE]
    n = ip[IP_N]
    dk = dim_key(key, np.uint64(dim))
    s = np.uint64(index)
    if r != RAND_NONE:
        s = permutation_element(s, n, dk)
    return jittered(s, n, r, dim_key(dk, np.uint64(0x1A7)), s)
