"""Stratified (jittered) sampling: a set of N = kx·ky samples per pixel on a
kx×ky grid (the most square factorisation, kx <= ky), pbrt-v4 §8.5
StratifiedSampler.

Dimensions come in pairs (2p, 2p+1); pair p maps the sample index through its
own uniformly random permutation of {0..N-1} (keyed by pixel, pair and seed)
to a stratum (sx, sy) and jitters inside it, each sample and each of its two
coordinates with its own uniform jitter.  So every pair is a jittered grid,
and pairs are decorrelated by the independent shuffles ("padding").
Randomizations: ``jitter`` (default), ``cranley-patterson`` (stratum centres
plus one torus shift per pixel and dimension), ``none`` (stratum centres,
identity shuffles: the same pattern in every pair and pixel, for aliasing).
"""
import numpy as np
from numba import njit

from ..catalogue import SamplerInfo
from ..context import IP_A, IP_B, IP_N, IP_RANDOMIZE, RAND_NONE
from ..hashing import dim_key, permutation_element
from ..stratified import jittered, most_square_factors

INFO = SamplerInfo(
    name="stratified", sid=4, kind="set", randomizations=("jitter", "cranley-patterson", "none"),
    default="jitter", mappings=("per-pixel",), max_dims=1 << 16, max_index=1 << 21,
    summary="jittered kx×ky grid per pixel (kx·ky = n, most square)",
    padding="pairs (2p, 2p+1): the same construction on an independent shuffle of the strata",
    label="Stratified", description="Jittered stratification of each 2D pair of dimensions",
    reference="pbrt-v4 §8.5 StratifiedSampler",
)


def build(cfg, tables):
    if cfg.n >= 1 << 21:
        raise ValueError(f"sampler {cfg.name!r} supports n < 2^21 samples per pixel, got {cfg.n}")
    tables.ip[IP_A], tables.ip[IP_B] = most_square_factors(cfg.n)
    tables.custom_index = False


@njit(cache=True, nogil=True)
def value(ip, tu, tf, px, py, index, dim, key):
    r = ip[IP_RANDOMIZE]
    n = ip[IP_N]
    kx = ip[IP_A]
    ky = ip[IP_B]
    pk = dim_key(key, np.uint64(dim >> 1))
    s = np.uint64(index)
    if r != RAND_NONE:
        s = permutation_element(s, n, pk)
    ck = dim_key(pk, np.uint64(dim & 1))
    # the jitter is keyed by the sample's stratum s (one per sample), not by
    # its column or row, so no two samples share a jitter (pbrt-v4 §8.5)
    if dim & 1:
        return jittered(s // np.uint64(kx), ky, r, ck, s)
    return jittered(s % np.uint64(kx), kx, r, ck, s)
