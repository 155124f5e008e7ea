"""Stratified (jittered) and Latin hypercube sets, and the shared in-stratum value.

``stratified`` (a set of N = kx·ky samples per pixel, kx·ky the most square
factorisation of N, kx <= ky): dimensions come in pairs (2p, 2p+1); pair p
maps the sample index through its own random permutation of {0..N-1} (keyed
by pixel, pair and seed) to a stratum (sx, sy) of the kx×ky grid and jitters
inside it, each sample and each of its two coordinates with its own uniform
jitter (pbrt-v4 StratifiedSampler, §8.5).  So every pair is a jittered grid, and pairs are decorrelated by the
independent shuffles ("padding", as pbrt's StratifiedSampler does).
Randomizations: ``jitter`` (default: uniform jitter inside the stratum),
``cranley-patterson`` (stratum centres plus one random torus shift per pixel
and dimension), ``none`` (stratum centres, identity shuffles — the same
pattern in every pair and pixel, for showing aliasing).

``latin-hypercube`` (McKay, Beckman, Conover 1979): each dimension on its own
permutation of N strata of width 1/N, same randomizations.
"""
import numpy as np
from numba import njit

from .base2 import cp_shift_float
from .context import IP_A, IP_B, IP_N, RAND_CRANLEY_PATTERSON, RAND_NONE
from .hashing import M32, clamp_unit, dim_key, hash2, permutation_element

_HALF = np.uint64(1) << np.uint64(31)


@njit(cache=True, nogil=True, inline="always")
def stratum_value(k, count, u32):
    """(k + u32 / 2^32) / count, strictly inside stratum k of ``count`` (k < 2^21)."""
    return clamp_unit((np.float64(k) * 4294967296.0 + np.float64(u32))
                      / (np.float64(count) * 4294967296.0))


@njit(cache=True, nogil=True, inline="always")
def jittered(k, count, r, key, sample):
    """Stratum k of ``count`` under randomization r: jitter (uniform in the
    stratum, drawn from a hash of (key, sample), so every sample of a set has
    its own jitter), centre, or centre + one Cranley–Patterson shift per key."""
    if r == RAND_NONE:
        return stratum_value(k, count, _HALF)
    if r == RAND_CRANLEY_PATTERSON:
        return cp_shift_float(stratum_value(k, count, _HALF), key)
    return stratum_value(k, count, hash2(key, np.uint64(sample)) & M32)


@njit(cache=True, nogil=True, inline="always")
def stratified_value(ip, idx, d, r, key):
    n = ip[IP_N]
    kx = ip[IP_A]
    ky = ip[IP_B]
    pk = dim_key(key, np.uint64(d >> 1))
    s = np.uint64(idx)
    if r != RAND_NONE:
        s = permutation_element(s, n, pk)
    ck = dim_key(pk, np.uint64(d & 1))
    # the jitter is keyed by the sample's stratum s (one per sample), not by
    # its column or row, so no two samples share a jitter (pbrt-v4 §8.5)
    if d & 1:
        return jittered(s // np.uint64(kx), ky, r, ck, s)
    return jittered(s % np.uint64(kx), kx, r, ck, s)


@njit(cache=True, nogil=True, inline="always")
def latin_hypercube_value(ip, idx, d, r, key):
    n = ip[IP_N]
    dk = dim_key(key, np.uint64(d))
    s = np.uint64(idx)
    if r != RAND_NONE:
        s = permutation_element(s, n, dk)
    return jittered(s, n, r, dim_key(dk, np.uint64(0x1A7)), s)


def most_square_factors(n: int):
    """(kx, ky) with kx * ky = n, kx <= ky, kx as large as possible."""
    kx = int(n ** 0.5)
    while kx > 1 and n % kx:
        kx -= 1
    return max(kx, 1), n // max(kx, 1)
