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

``vector=FILE`` (a generating vector given as data, read by
:mod:`tracer.sampling.lattice_files`; option ``format``: ``lattice`` (LDData /
LatNet Builder: s, n and a_1..a_s), ``kuo`` (Frances Kuo's lines ``j a_j``),
or detected from the first line), or from Python an integer array
(a_1, .., a_s); the option ``modulus`` gives n for an array or a ``kuo`` file
(default 2^32).  The s components give dimensions 0..s-1 (at most the first
1024 are used), higher ones come from ``hashed_uniform``.

* n a power of 2: an extensible lattice sequence in
  radical-inverse order, as the Korobov vector: x_{i,j} = frac(Phi_2(i) · a_j)
  computed as (rev32(i) · a_j mod 2^32) / 2^32, so that the first 2^k points
  are the rule {k a / 2^k} for every 2^k <= n (Hickernell et al. 2000; Kuo's
  and LDData's embedded vectors); indices below min(n, 2^32).
* any other n: the rule's set of n points in natural order,
  x_{i,j} = (i · a_j mod n) / n in exact integers (n = the sample count).

``shiftmod1=FILE`` (an LDData ``shiftmod1`` file: s, then s reals u_j in
[0, 1), read by :func:`tracer.sampling.lattice_files.read_shiftmod1`): a
stored shift modulo 1, x_j -> frac(x_j + u_j) rounded once (:func:`shift_mod1`;
exact before the rounding: the extensible points are exact multiples of
2^-32, a set's points the float64 nearest to (i a_j mod n) / n).  It comes
before the randomization, so ``randomize=none`` gives the published shift
alone (the default ``cranley-patterson`` adds a random shift on top).  The
file needs a shift for each of the lattice's dimensions (s for a vector given
as data, 1024 for the built-in vectors; it may give more).

Randomizations: ``cranley-patterson`` (default: the random shift modulo 1
that makes lattice rules unbiased), ``none``.
"""
import os

import numpy as np
from numba import njit

from ..base2 import cp_shift_float
from ..catalogue import SamplerInfo
from ..context import (IP_A, IP_J_LIMIT, IP_MAX_DIMS, IP_N, IP_RANDOMIZE, IP_TF_AUX, IP_TU_AUX,
                       RAND_CRANLEY_PATTERSON)
from ..hashing import M32, clamp_unit, dim_key, reverse_bits32
from ..lattice_files import MAX_MODULUS, VECTOR_FORMATS, read_shiftmod1, read_vector

INFO = SamplerInfo(
    name="lattice", family="lattice", sid=9, kind="sequence", randomizations=("cranley-patterson", "none"),
    default="cranley-patterson", mappings=("per-pixel",), max_dims=1024, max_index=1 << 32,
    summary="rank-1 lattice: extensible Korobov (a = 233) in radical-inverse order, Fibonacci set "
            "(option vector='fibonacci', n a Fibonacci number), or a generating vector as data: vector=FILE "
            "(LDData/LatNet Builder 'lattice', Kuo's 'j z_j'; format=lattice|kuo) or an integer array "
            "(modulus=n, default 2^32); shiftmod1=FILE: a stored LDData shift modulo 1",
    padding="native: generating vector of 1024 components (vector=FILE: s components, then hashed_uniform)",
    label="Rank-1 Lattice", description="Rank-1 lattice rule with a Korobov-type generating vector",
    reference="Korobov 1959; Hickernell, Hong, L'Ecuyer, Lemieux 2000 (extensible lattices)",
    options=("vector", "format", "modulus", "shiftmod1"),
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


@njit(cache=True, nogil=True, inline="always")
def shift_mod1(x, u):
    """frac(x + u) rounded once to float64, for float64 x and u in [0, 1).  Without a wrap
    x + u rounds the exact sum; with one, (a - 1) + c (a = max(x, u) >= 1/2, c = the other)
    rounds the exact frac, a - 1 being exact (Sterbenz's lemma), and its sign (rounding keeps
    the sign and zero) says whether the exact sum reached 1."""
    if x < 0.5 and u < 0.5:
        return x + u                      # exact sum <= 1 - 2^-53
    d = (max(x, u) - 1.0) + min(x, u)
    if d >= 0.0:
        return d
    return x + u


@njit(cache=True, nogil=True)
def value(ip, tu, tf, px, py, index, dim, key):
    z = np.uint64(tu[ip[IP_TU_AUX] + dim])
    if ip[IP_A] == 1:   # fibonacci set
        x = lattice_point(index, z, np.uint64(ip[IP_N]))
    else:
        x = np.float64((reverse_bits32(index) * z) & M32) * (1.0 / 4294967296.0)
    if ip[IP_TF_AUX] != 0:                # option shiftmod1
        x = shift_mod1(x, tf[ip[IP_TF_AUX] + dim])
    if ip[IP_RANDOMIZE] == RAND_CRANLEY_PATTERSON:
        return cp_shift_float(x, dim_key(key, np.uint64(dim)))
    return clamp_unit(x)


NAMED_VECTORS = ("korobov", "fibonacci")
EXTENSIBLE_MAX = 1 << 32          # radical-inverse order with 32-bit indices


def _fail(text):
    raise ValueError(f"sampler 'lattice': {text}")


def _is_power_of_two(n):
    return n >= 1 and n & (n - 1) == 0


def given_vector(options):
    """(z, n) of a generating vector given as data (the options ``vector`` (a file or an
    integer array), ``format``, ``modulus``; not popped), or None for the named vectors."""
    src = options.get("vector", "korobov")
    fmt = options.get("format")
    modulus = options.get("modulus")
    if isinstance(src, str) and src in NAMED_VECTORS:
        if fmt is not None or modulus is not None:
            _fail(f"option {'format' if fmt is not None else 'modulus'} needs the option vector=FILE or an "
                  f"integer array (vector={src!r} is built in)")
        return None
    if modulus is not None:
        if isinstance(modulus, (bool, np.bool_)) or not isinstance(modulus, (int, np.integer)) \
                or not 2 <= int(modulus) <= MAX_MODULUS:
            _fail(f"option modulus (the number of points n) must be an integer in [2, 2^63], got {modulus!r}")
        modulus = int(modulus)
    if isinstance(src, (str, os.PathLike)):
        if not os.path.isfile(src):
            _fail(f"option vector: {os.fspath(src)!r} is neither a built-in vector ({', '.join(NAMED_VECTORS)}) "
                  f"nor a file")
        if fmt not in (None, "auto") + VECTOR_FORMATS:
            _fail(f"option format must be one of {', '.join(VECTOR_FORMATS)} or auto, got {fmt!r}")
        z, n = read_vector(src, fmt, modulus)
        n = EXTENSIBLE_MAX if n is None else n
        if np.any(z >= n):                       # Kuo's text without modulus: the default 2^32
            j = int(np.argmax(z >= n))
            _fail(f"{os.fspath(src)}: a_{j + 1} = {int(z[j])} is not below the modulus n = {n} (option modulus)")
        return z, n
    if fmt is not None:
        _fail("option format applies to a vector file, not to an array")
    arr = np.asarray(src)
    if arr.dtype == object or not np.issubdtype(arr.dtype, np.integer) or arr.ndim != 1 or arr.size == 0:
        _fail(f"option vector must be korobov, fibonacci, a file, or a 1-D integer array (a_1, .., a_s); "
              f"got {src!r:.60}")
    n = EXTENSIBLE_MAX if modulus is None else modulus
    if np.any(arr < 0) or np.any(arr.astype(np.float64) >= n):
        j = int(np.argmax((arr < 0) | (arr.astype(np.float64) >= n)))
        _fail(f"option vector: a_{j + 1} = {int(arr[j])} is not in [0, n) for the modulus n = {n}")
    return arr.astype(np.int64), n


def is_set_for(options):
    """The Fibonacci lattice and a given vector whose modulus is not a power of 2 are sets of
    n points (``points()`` asks for its size)."""
    v = options.get("vector")
    if isinstance(v, str) and v == "fibonacci":
        return True
    given = given_vector(options)
    return given is not None and not _is_power_of_two(given[1])


def build(cfg, tables):
    tables.custom_index = False
    n = cfg.n
    given = given_vector(cfg.options)
    vector = cfg.options.pop("vector", "korobov")
    cfg.options.pop("format", None)
    cfg.options.pop("modulus", None)
    shift = cfg.options.pop("shiftmod1", None)
    if given is not None:
        _build_given(cfg, tables, *given)
    elif vector == "korobov":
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
    if shift is not None:
        tables.ip[IP_TF_AUX] = tables.add_f64(stored_shift(shift, int(tables.ip[IP_MAX_DIMS])))


def stored_shift(path, dims):
    """float64[dims]: the first ``dims`` shifts of the LDData ``shiftmod1`` file ``path``."""
    if not isinstance(path, (str, os.PathLike)):
        _fail(f"option shiftmod1 must be an LDData shiftmod1 file, got {path!r:.60}")
    u = read_shiftmod1(path)
    if u.size < dims:
        _fail(f"{os.fspath(path)}: {u.size} shift(s) for the lattice's {dims} dimensions (one per dimension; "
              f"the built-in vectors have {LATTICE_MAX_DIMS})")
    return u[:dims]


def _build_given(cfg, tables, z, n):
    """A generating vector as data (see the module doc): s = len(z) dimensions."""
    z = z[:LATTICE_MAX_DIMS]                     # published vectors have thousands of components
    s = len(z)
    if _is_power_of_two(n):
        tables.ip[IP_A] = 0                      # radical-inverse order, a_j mod 2^32
        tables.ip[IP_J_LIMIT] = n if n < EXTENSIBLE_MAX else 0
        words = (np.asarray(z, dtype=np.uint64) % np.uint64(EXTENSIBLE_MAX)).astype(np.uint32)
        tables.ip[IP_TU_AUX] = tables.add_u32(words)
    else:
        if cfg.n != n:
            _fail(f"the generating vector's modulus n = {n} makes a set of {n} points (n not a power of 2); "
                  f"asked for {cfg.n} (the sample count must equal the modulus)")
        if n >= 1 << 32:
            _fail(f"a lattice set of n = {n} points: n must be below 2^32 (or a power of 2 up to 2^32)")
        tables.ip[IP_A] = 1
        tables.ip[IP_N] = n
        tables.ip[IP_TU_AUX] = tables.add_u32(np.asarray(z, dtype=np.uint64).astype(np.uint32))
    tables.ip[IP_MAX_DIMS] = s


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
