"""Hammersley point set of N points (Hammersley 1960): x_i = (i / N, Phi_2(i),
Phi_3(i), Phi_5(i), ...).

Dimension 0 is i / N; dimension d >= 1 is Halton's dimension d - 1 (radical
inverse in the d-th prime base) with the same digit randomizations.  Dimension
0 is randomized in base 2 on its 32-bit fixed-point value floor(i · 2^32 / N)
(exact for N a power of two), so for N = 2^m the pair (0, 1) stays a
(0, m, 2)-net under digit-shift, permute-digits and owen; Faure's sigma_2 is
the identity.
"""
import numpy as np
from numba import njit

from ..base2 import cp_shift_float, finish_u32
from ..catalogue import SamplerInfo
from ..context import IP_N, IP_RANDOMIZE, IP_TU_PRIMES, RAND_CRANLEY_PATTERSON, RAND_FAURE, RAND_NONE
from ..halton import randomized_radical_inverse
from ..hashing import clamp_unit, dim_key
from ..primes import first_primes

INFO = SamplerInfo(
    name="hammersley", family="halton", sid=7, kind="set",
    randomizations=("none", "cranley-patterson", "digit-shift", "permute-digits", "faure", "owen"),
    default="permute-digits", mappings=("per-pixel",), max_dims=1001, max_index=1 << 32,
    summary="Hammersley set: i/N then radical inverses in the primes 2, 3, 5, ...",
    padding="native: 1001 dimensions (i/N plus 1000 prime bases)",
    label="Hammersley", description="Halton with the sample index as first coordinate (needs the sample count)",
    reference="Hammersley 1960; pbrt-v3 §7.4",
)


def digit_base(dim):
    """Base of dimension ``dim``'s digits: i/N is drawn in base 2, then the primes."""
    return 2 if dim == 0 else int(first_primes()[dim - 1])


def build(cfg, tables):
    tables.ip[IP_TU_PRIMES] = tables.add_u32(first_primes())
    tables.custom_index = False


@njit(cache=True, nogil=True)
def value(ip, tu, tf, px, py, index, dim, key):
    r = ip[IP_RANDOMIZE]
    dk = dim_key(key, np.uint64(dim))
    if dim == 0:
        n = np.uint64(ip[IP_N])
        if r == RAND_NONE or r == RAND_FAURE:
            return clamp_unit(np.float64(index) / np.float64(n))
        if r == RAND_CRANLEY_PATTERSON:
            return cp_shift_float(np.float64(index) / np.float64(n), dk)
        # index < n <= 2^32: index * 2^32 fits in 64 bits
        v = (np.uint64(index) << np.uint64(32)) // n
        return finish_u32(v, r, dk)
    base = np.uint64(tu[ip[IP_TU_PRIMES] + dim - 1])
    return randomized_radical_inverse(base, index, r, dk)


def net_matrices(cfg, m):
    """(dimensions 0 and 1 as m x m matrices: i / N and van der Corput in base 2, base 2), for
    :func:`tracer.sampling.net_quality.generator_matrices`."""
    return np.stack([np.eye(m, dtype=np.int64)[::-1], np.eye(m, dtype=np.int64)]), 2
