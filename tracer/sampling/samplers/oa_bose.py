"""Orthogonal array sampling, Bose construction: strength-2 sets of n = q^2 points.

Jarosz, Enayet, Kensler, Kilpatrick, Christensen, "Orthogonal Array Sampling
for Monte Carlo Rendering", EGSR 2019 (§3 Bose OA, §4 offsets); Bose 1938,
"On the application of the properties of Galois fields to the problem of
construction of hyper-Graeco-Latin squares", Sankhya 3.

Points: row i of Bose's OA(q^2, q + 1, q, 2) over GF(q), q a prime or a prime
power (see :mod:`tracer.sampling.orthogonal_arrays`), so every pair of the
q + 1 dimensions of a group is stratified on the q x q grid (one point per cell).
Sample index i -> a random permutation of the rows per (pixel key, group).
Offsets inside the level strata (paper §4):
  none                      centred: (A + 1/2) / q, no randomization (same points in every pixel)
  cranley-patterson         centred plus one random toroidal shift per (pixel, dimension)
  jitter                    (pi_j(A) + xi) / q, levels relabelled by a random pi_j per dimension
  multi-jitter              (pi_j(A) q + tau_{j,A}(B) + xi) / q^2, B = level in the partner column
                            (pairs (0,1), (2,3), ...): also Latin (one point per 1/n) in every dimension
  correlated-multi-jitter   (default) as multi-jitter with one tau_j per dimension for all strata
                            (Kensler 2013; what Mitsuba 3's orthogonal sampler does); scripts/bench_oa.py
                            compares the variants
n must be q^2 with q a prime power (4, 9, 16, 25, 49, 64, 81, 121, ...); no rounding.
"""
from numba import njit

from ..catalogue import SamplerInfo
from ..orthogonal_arrays import integer_root, oa_block, oa_sizes_near, oa_value, prime_power, store_params

INFO = SamplerInfo(
    name="oa-bose", family="orthogonal-array", sid=14, kind="set",
    randomizations=("correlated-multi-jitter", "multi-jitter", "jitter", "cranley-patterson", "none"),
    default="correlated-multi-jitter",
    mappings=("per-pixel",),
    max_dims=1 << 16, max_index=1 << 21,
    summary="Bose orthogonal array (strength 2): n = q^2 (q a prime power), every pair of q + 1 "
            "dimensions q x q stratified",
    padding="groups of q + 1 dimensions (d div (q + 1)): independent copies of the array, each "
            "with its own random row permutation and level/offset permutations",
    label="Orthogonal Array (Bose)",
    description="Bose orthogonal array: N = q^2 (q prime power, e.g. 16, 25, 49, 64), every 2D "
                "projection of q + 1 dimensions stratified (Jarosz et al. 2019)",
    reference="Jarosz, Enayet, Kensler, Kilpatrick, Christensen 2019, Orthogonal Array Sampling for "
              "Monte Carlo Rendering (EGSR); Bose 1938",
    options=(),
)


def field_order(n: int) -> int:
    """q with n = q^2, q a prime power; ValueError naming n and the nearest valid sizes."""
    q = integer_root(n, 2)
    if q is None or prime_power(q) is None:
        lo, hi = oa_sizes_near(n, 2)
        near = " or ".join(str(v) for v in (lo, hi) if v is not None)
        raise ValueError(f"oa-bose needs n = q^2 with q a prime or prime power (4, 9, 16, 25, 49, 64, "
                         f"81, 121, ...), got n = {n}; nearest: {near}")
    return q


def build(cfg, tables):
    store_params(tables, field_order(cfg.n), 2)


@njit(cache=True, nogil=True)
def value(ip, tu, tf, px, py, index, dim, key):
    return oa_value(ip, tu, index, dim, key, False)


@njit(cache=True, nogil=True)
def block(ip, tu, tf, px, py, index, d0, count, key, out):
    oa_block(ip, tu, index, d0, count, key, False, out)
