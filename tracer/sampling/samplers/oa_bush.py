"""Orthogonal array sampling, Bush construction: strength-t sets of n = q^t points.

Jarosz, Enayet, Kensler, Kilpatrick, Christensen, "Orthogonal Array Sampling
for Monte Carlo Rendering", EGSR 2019 (§3 Bush OA, §4 offsets); Bush 1952,
"Orthogonal arrays of index unity", Ann. Math. Stat. 23.

Points: row i of Bush's OA(q^t, q + 1, q, t) over GF(q), q a prime or a prime
power (see :mod:`tracer.sampling.orthogonal_arrays`): the base-q digits of the
row are the coefficients of a polynomial of degree < t, column j < q is its
value at the field element e_j, column q its leading coefficient.  Every t of
the q + 1 dimensions of a group are stratified on the q^t grid (one point per
cell).  Option ``strength`` t (default 3; t = 2 gives the same arrays as
``oa-bose`` up to column order and level names), 2 <= t <= q + 1.
Sample index i -> a random permutation of the rows per (pixel key, group).
Offsets inside the level strata (paper §4):
  none                      centred: (A + 1/2) / q, no randomization (same points in every pixel)
  cranley-patterson         centred plus one random toroidal shift per (pixel, dimension)
  jitter                    (pi_j(A) + xi) / q, levels relabelled by a random pi_j per dimension
  multi-jitter              (pi_j(A) S + tau_{j,A}(B) + xi) / n, S = q^(t-1), B = row div q
                            (row mod S for column q): also Latin (one point per 1/n) in every dimension
  correlated-multi-jitter   (default) as multi-jitter with one tau_j per dimension for all strata
                            (Kensler 2013; what Mitsuba 3's orthogonal sampler does); scripts/bench_oa.py
                            compares the variants
n must be q^t (t = strength) with q a prime power; no rounding.
"""
import numpy as np
from numba import njit

from ..catalogue import SamplerInfo
from ..orthogonal_arrays import integer_root, oa_block, oa_sizes_near, oa_value, prime_power, store_params

INFO = SamplerInfo(
    name="oa-bush", sid=15, kind="set",
    randomizations=("correlated-multi-jitter", "multi-jitter", "jitter", "cranley-patterson", "none"),
    default="correlated-multi-jitter",
    mappings=("per-pixel",),
    max_dims=1 << 16, max_index=1 << 21,
    summary="Bush orthogonal array (strength t, option strength, default 3): n = q^t (q a prime "
            "power), every t of q + 1 dimensions stratified on the q^t grid",
    padding="groups of q + 1 dimensions (d div (q + 1)): independent copies of the array, each "
            "with its own random row permutation and level/offset permutations",
    label="Orthogonal Array (Bush)",
    description="Bush orthogonal array of strength t (default 3): N = q^t (q prime power, e.g. 8, "
                "27, 64, 125), every t-D projection of q + 1 dimensions stratified (Jarosz et al. 2019)",
    reference="Jarosz, Enayet, Kensler, Kilpatrick, Christensen 2019, Orthogonal Array Sampling for "
              "Monte Carlo Rendering (EGSR); Bush 1952",
    options=("strength",),
)

DEFAULT_STRENGTH = 3


def strength_of(options) -> int:
    """The option ``strength`` (popped): an integer >= 2."""
    t = options.pop("strength", DEFAULT_STRENGTH)
    if isinstance(t, str) and t.strip().isdigit():
        t = int(t)
    if isinstance(t, (bool, np.bool_)) or not isinstance(t, (int, np.integer)) or t < 2:
        raise ValueError(f"oa-bush option strength must be an integer >= 2, got {t!r}")
    return int(t)


def field_order(n: int, t: int) -> int:
    """q with n = q^t, q a prime power, q + 1 >= t; ValueError naming n and t otherwise."""
    q = integer_root(n, t)
    if q is None or prime_power(q) is None:
        lo, hi = oa_sizes_near(n, t, max(t - 1, 2))
        near = " or ".join(str(v) for v in (lo, hi) if v is not None)
        hint = ""
        pk = prime_power(n)
        if pk is not None and pk[1] >= 2 and pk[1] != t and pk[1] <= pk[0] + 1:
            hint = f" (or strength={pk[1]}: n = {pk[0]}^{pk[1]})"
        raise ValueError(f"oa-bush with strength {t} needs n = q^{t} with q a prime or prime power, "
                         f"got n = {n}; nearest: {near}{hint}")
    if t > q + 1:
        raise ValueError(f"oa-bush strength {t} needs q >= {t - 1} levels (the array has q + 1 = {q + 1} "
                         f"columns), got n = {n} = {q}^{t}")
    return q


def build(cfg, tables):
    t = strength_of(cfg.options)
    store_params(tables, field_order(cfg.n, t), t)


@njit(cache=True, nogil=True)
def value(ip, tu, tf, px, py, index, dim, key):
    return oa_value(ip, tu, index, dim, key, True)


@njit(cache=True, nogil=True)
def block(ip, tu, tf, px, py, index, d0, count, key, out):
    oa_block(ip, tu, index, d0, count, key, True, out)
