"""Orthogonal array sampling, Bush construction: strength-t sets of n = q^t points.

Jarosz, Enayet, Kensler, Kilpatrick, Christensen, "Orthogonal Array Sampling
for Monte Carlo Rendering", EGSR 2019 (§3 Bush OA, §4 offsets); Bush 1952,
"Orthogonal arrays of index unity", Ann. Math. Stat. 23.

Points: row i of Bush's OA(q^t, q + 1, q, t) over GF(q), q a prime or a prime
power (see :mod:`tracer.sampling.orthogonal_arrays`): the base-q digits of the
row are the coefficients of a polynomial of degree < t, column j < q is its
value at the field element e_j, column q its leading coefficient.  Every t of
the q + 1 dimensions of a group are stratified on the q^t grid (one point per
cell).  Option ``strength`` t, 2 <= t <= q + 1; by default 3 where n is the
cube of a prime power (8, 27, 64, 125, 343, 512, ...), else 2 (n = q^2, the
arrays of ``oa-bose`` up to column order and level names), so every size
``oa-bose`` takes is valid here too.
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
    name="oa-bush", family="orthogonal-array", sid=15, kind="set",
    randomizations=("correlated-multi-jitter", "multi-jitter", "jitter", "cranley-patterson", "none"),
    default="correlated-multi-jitter",
    mappings=("per-pixel",),
    max_dims=1 << 16, max_index=1 << 21,
    summary="Bush orthogonal array (option strength t; default 3 where n is a cube q^3, else 2): "
            "n = q^t (q a prime power), every t of q + 1 dimensions stratified on the q^t grid",
    padding="groups of q + 1 dimensions (d div (q + 1)): independent copies of the array, each "
            "with its own random row permutation and level/offset permutations",
    label="Orthogonal Array (Bush)",
    description="Bush orthogonal array of strength t: N = q^t (q prime power; strength 3 for N = 8, "
                "27, 64, 125, ..., else 2), every t-D projection of q + 1 dimensions stratified "
                "(Jarosz et al. 2019)",
    reference="Jarosz, Enayet, Kensler, Kilpatrick, Christensen 2019, Orthogonal Array Sampling for "
              "Monte Carlo Rendering (EGSR); Bush 1952",
    options=("strength",),
)

def default_strength(n: int) -> int:
    """3 where n is the cube of a prime power, else 2 (the error for other n names strength 2)."""
    q = integer_root(n, 3)
    return 3 if q is not None and prime_power(q) is not None else 2


def strength_of(options, n) -> int:
    """The option ``strength`` (popped): an integer >= 2; :func:`default_strength` when absent."""
    if "strength" not in options:
        return default_strength(n)
    t = options.pop("strength")
    if isinstance(t, str) and t.strip().isdigit():
        t = int(t)
    if isinstance(t, (bool, np.bool_)) or not isinstance(t, (int, np.integer)) or t < 2:
        raise ValueError(f"oa-bush option strength must be an integer >= 2, got {t!r}")
    return int(t)


def field_order(n: int, t: int, explicit: bool = True) -> int:
    """q with n = q^t, q a prime power, q + 1 >= t; ValueError naming n and t otherwise
    (``explicit``: the strength was given; else it is the default and the message names both)."""
    q = integer_root(n, t)
    if q is None or prime_power(q) is None:
        if not explicit:
            near = "; ".join(f"{w}: " + " or ".join(str(v) for v in oa_sizes_near(n, e) if v is not None)
                             for w, e in (("cubes", 3), ("squares", 2)))
            raise ValueError(f"oa-bush needs n = q^3 or q^2 with q a prime or prime power (default strength "
                             f"3 or 2; option strength=t for n = q^t), got n = {n}; nearest {near}"
                             f"{_strength_hint(n, t)}")
        lo, hi = oa_sizes_near(n, t, max(t - 1, 2))
        near = " or ".join(str(v) for v in (lo, hi) if v is not None)
        raise ValueError(f"oa-bush with strength {t} needs n = q^{t} with q a prime or prime power, "
                         f"got n = {n}; nearest: {near}{_strength_hint(n, t)}")
    if t > q + 1:
        raise ValueError(f"oa-bush strength {t} needs q >= {t - 1} levels (the array has q + 1 = {q + 1} "
                         f"columns), got n = {n} = {q}^{t}")
    return q


def _strength_hint(n, t):
    """' (or strength=k: n = p^k)' where n = p^k is a valid Bush size of another strength."""
    pk = prime_power(n)
    if pk is not None and pk[1] >= 2 and pk[1] != t and pk[1] <= pk[0] + 1:
        return f" (or strength={pk[1]}: n = {pk[0]}^{pk[1]})"
    return ""


def build(cfg, tables):
    explicit = "strength" in cfg.options
    t = strength_of(cfg.options, cfg.n)
    store_params(tables, field_order(cfg.n, t, explicit), t)


@njit(cache=True, nogil=True)
def value(ip, tu, tf, px, py, index, dim, key):
    return oa_value(ip, tu, index, dim, key, True)


@njit(cache=True, nogil=True)
def block(ip, tu, tf, px, py, index, d0, count, key, out):
    oa_block(ip, tu, index, d0, count, key, True, out)
