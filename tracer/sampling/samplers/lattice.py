"""Rank-1 lattices (Korobov 1959; Hickernell et al. 2001 for extensible ones).

``vector="korobov"`` (default; a sequence): z_j = a^j mod 2^32 with a = 233,
x_{i,j} = frac(Phi_2(i) · z_j), computed exactly as (rev32(i) · z_j mod 2^32) / 2^32.
Ordering the points by the van der Corput radical inverse makes the lattice
extensible in n: the first 2^m points are exactly the rank-1 lattice
{k z / 2^m : k < 2^m}.  a = 233 was chosen by :func:`korobov_search`
(odd a < 2^13, P_2 figure of merit with weights 0.8^j in 8 dimensions, summed
in log over n = 2^8, 2^10, 2^12, 2^14); rerun it to reproduce.

``vector="fibonacci"`` (a set of n = F_k points, F the Fibonacci numbers):
z = (1, F_{k-1}) — the Fibonacci lattice, the best 2D rank-1 lattice — and
z_j = F_{k-1}^j mod n beyond 2D (a Korobov vector with the same generator),
x_{i,j} = (i · z_j mod n) / n in exact integers, natural order.

Randomizations: ``cranley-patterson`` (default: the random shift modulo 1
that makes lattice rules unbiased), ``none``.
"""
import numpy as np
from numba import njit

from ..base2 import cp_shift_float
from ..catalogue import SamplerInfo
from ..context import IP_A, IP_N, IP_RANDOMIZE, IP_TU_AUX, RAND_CRANLEY_PATTERSON
from ..hashing import M32, clamp_unit, dim_key, reverse_bits32

INFO = SamplerInfo(
    name="lattice", sid=9, kind="sequence", randomizations=("cranley-patterson", "none"),
    default="cranley-patterson", mappings=("per-pixel",), max_dims=1024, max_index=1 << 32,
    summary="rank-1 lattice: extensible Korobov (a = 233) in radical-inverse order, or Fibonacci set "
            "(option vector='fibonacci', n a Fibonacci number)",
    padding="native: generating vector of 1024 components",
    label="Rank-1 Lattice", description="Rank-1 lattice rule with a Korobov-type generating vector",
    reference="Korobov 1959; Hickernell, Hong, L'Ecuyer, Lemieux 2000 (extensible lattices)",
    options=("vector",),
)

KOROBOV_A = 233
LATTICE_MAX_DIMS = 1024


@njit(cache=True, nogil=True)
def mulmod(a, b, n):
    """(a · b) mod n for uint64 a, b < n without overflow (double-and-add when needed)."""
    a = np.uint64(a) % np.uint64(n)
    b = np.uint64(b) % np.uint64(n)
    n = np.uint64(n)
    if a < (np.uint64(1) << np.uint64(32)) and b < (np.uint64(1) << np.uint64(32)):
        return (a * b) % n
    r = np.uint64(0)
    while b != np.uint64(0):
        if b & np.uint64(1):
            r = r + a if r < n - a else r - (n - a)
        a = a + a if a < n - a else a - (n - a)
        b >>= np.uint64(1)
    return r


@njit(cache=True, nogil=True)
def lattice_point(i, z, n):
    """(i · z mod n) / n exactly in integers, rounded once."""
    return np.float64(mulmod(i, z, n)) / np.float64(n)


@njit(cache=True, nogil=True)
def value(ip, tu, tf, px, py, index, dim, key):
    z = np.uint64(tu[ip[IP_TU_AUX] + dim])
    if ip[IP_A] == 1:   # fibonacci set
        x = lattice_point(index, z, np.uint64(ip[IP_N]))
    else:
        x = np.float64((reverse_bits32(index) * z) & M32) * (1.0 / 4294967296.0)
    if ip[IP_RANDOMIZE] == RAND_CRANLEY_PATTERSON:
        return cp_shift_float(x, dim_key(key, np.uint64(dim)))
    return clamp_unit(x)


def is_set_for(options):
    """The Fibonacci lattice is a set of n points (``points()`` asks for its size)."""
    return options.get("vector") == "fibonacci"


def build(cfg, tables):
    tables.custom_index = False
    n = cfg.n
    vector = cfg.options.pop("vector", "korobov")
    if vector == "korobov":
        tables.ip[IP_A] = 0
        tables.ip[IP_TU_AUX] = tables.add_u32(korobov_vector(LATTICE_MAX_DIMS).astype(np.uint32))
    elif vector == "fibonacci":
        fk = fibonacci_index(n) if n else None
        if fk is None or n < 2:
            raise ValueError(f"lattice vector='fibonacci' needs n = a Fibonacci number >= 2 "
                             f"(2, 3, 5, 8, 13, ..., 987, ...), got n={n}")
        tables.ip[IP_A] = 1
        tables.ip[IP_N] = n          # a set of n points
        g = fk[1]
        tables.ip[IP_TU_AUX] = tables.add_u32(np.array([1] + [pow(g, j, n) for j in range(1, LATTICE_MAX_DIMS)],
                                                       dtype=np.uint64).astype(np.uint32))
    else:
        raise ValueError(f"unknown lattice vector {vector!r}; valid: korobov, fibonacci")


def korobov_vector(dims: int, a: int = KOROBOV_A, modulus: int = 1 << 32) -> np.ndarray:
    return np.array([pow(a, j, modulus) for j in range(dims)], dtype=np.uint64)


def fibonacci_index(n: int):
    """k with F_k = n (F_1 = F_2 = 1), or None."""
    a, b, k = 1, 1, 2
    while b < n:
        a, b, k = b, a + b, k + 1
    return (k, a) if b == n else None


def korobov_search(candidates, dims=8, log2ns=(8, 10, 12, 14), weight=0.8):
    """Figure of merit (sum over n of log P_2, weights weight^j) for each odd a:
    returns the list of (merit, a) sorted best first (see module doc)."""
    gam = weight ** np.arange(1, dims + 1)
    out = []
    for a in candidates:
        z = korobov_vector(dims, a)
        merit = 0.0
        for m in log2ns:
            n = 1 << m
            k = np.arange(n, dtype=np.uint64)
            prod = np.ones(n)
            for j in range(dims):
                x = ((k * (z[j] % np.uint64(n))) % np.uint64(n)).astype(np.float64) / n
                prod *= 1 + gam[j] * 2 * np.pi ** 2 * (x * x - x + 1.0 / 6)
            merit += np.log(prod.mean() - 1)
        out.append((merit, int(a)))
    out.sort()
    return out
