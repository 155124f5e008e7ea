"""Faure's (0, s)-sequence in a prime base b >= s, with digit randomizations.

Construction (Faure 1982, "Discrépance de suites associées à un système de
numération (en dimension s)", Acta Arith. 41, 337-351; Niederreiter 1992,
"Random Number Generation and Quasi-Monte Carlo Methods", §4.2): write the
index as i = sum_k a_k b^k.  Coordinate j (0 <= j < b) has the digits
y_r = sum_{k >= r} C_j[r, k] a_k mod b and the value sum_r y_r b^-(r+1), with
the generator matrix C_j = P^j, where P[r, k] = binom(k, r) mod b is the
upper-triangular Pascal matrix (the transpose of the lower-triangular one, so
C_j = (P^T)^j in that convention) and P^0 = I: coordinate 0 is the van der
Corput sequence in base b.  ``build`` forms P by Pascal's rule and its powers
by matrix products mod b (P^j[r, k] = binom(k, r) j^(k-r) mod b, which the tests
check independently).  For a prime b the b coordinates form a (0, b)-sequence:
for all k, m >= 0 the points k b^m .. (k+1) b^m - 1 are a (0, m, s)-net in base
b for every s <= b.

Base and dimensions (options): ``dimensions=s`` takes the smallest prime
b >= s (Faure's choice); ``base=b`` takes a prime b directly; with neither,
s = DEFAULT_DIMS = 5 (b = 5: pixel position plus one bounce, and the 2D and
4D integrand test bed).  Either way the sampler provides all b coordinates
of the base (ip[IP_MAX_DIMS] = b); dimensions >= b come from
``hashed_uniform``.  With both options, base must be a prime >= dimensions.
(``dimensions``, not ``dims``: ``points(name, n, dims, **options)`` takes
``dims`` itself.)

Digits: the index's digits are extracted exactly (integer division,
:func:`tracer.sampling.radical_inverse.divmod_u64`) once and packed into two
64-bit words (bit_length(b - 1) bits a digit); K output digits are
formed, b^K <= 2^53 the largest such power, and the value is R / b^K for the
integer R of those digits (exact while b^K <= 2^53, rounded once).  Unscrambled
values are therefore exact for indices below b^K (K = 53 for b = 2, 33 for
b = 3, 22 for b = 5); beyond, output digits past K are dropped (an error below
b^-K).  Indices up to 2^64 - 1 are accepted.

Global mapping (one sequence laid over the image, as pbrt's Sobol' sampler
does in base 2): the unit square is cut into b^ex x b^ey cells, b^ex >=
width and b^ey >= height (images up to 65536 pixels a side), and pixel
(x, y) is cell (x, y).  Coordinates 0 and 1 form a (0, m, 2)-net in every
block of b^m indices (m = ex + ey), so block j holds exactly one point per
cell: sample j of the pixel is the index j b^m + l, where the block offset
l (m base-b digits) solves A l = t - c_j mod b, A being the first ex rows of
C_0 and ey rows of C_1 restricted to the columns < m (invertible by the net
property; ``build`` stores A^-1 mod b), t the digits of x and y (most
significant first) and c_j what the digits of j contribute through the
columns >= m.  Dimensions 0 and 1 are then the unscrambled in-pixel offsets
frac(b^ex x_0) and frac(b^ey x_1) (as pbrt's Halton and Sobol' samplers),
dimensions >= 2 use one randomization for the whole image; j is limited to
b^(K-m) so that every index stays exact.

Randomizations, all applied to the output digits y_r of coordinate j with the
key of (pixel, j), and all keeping every (0, m, s)-net property except
Cranley-Patterson:

* ``owen``: nested uniform scrambling (Owen 1995, "Randomly permuted
  (t, m, s)-nets and (t, s)-sequences"): digit r is permuted by a uniformly
  random permutation of {0..b-1} chosen by its node of the tree, i.e. by r and
  the digits y_0 .. y_{r-1} above it (hashed per node like Halton's base-b
  Owen scrambling, :func:`tracer.sampling.radical_inverse.owen_node_key`).
* ``permute-digits``: one independent random permutation per coordinate and
  digit position (Matoušek 1998, "On the L2-discrepancy for anchored boxes");
  for b <= 12 several digits' Fisher-Yates shuffles share one accepted hash
  word, as Halton's (:mod:`tracer.sampling.radical_inverse`).
* ``digit-shift``: y_r + e_r mod b with independent uniform digits e_r.
* ``faure``: Faure's deterministic permutation sigma_b (Faure 1992; the one
  Halton uses, :mod:`tracer.sampling.faure`) at every digit; the same for
  every seed and pixel (not a randomization in the statistical sense).
* ``cranley-patterson``: a random toroidal shift (x + u mod 1); it does not
  keep the net property.
* ``none``: the plain sequence.

Random permutations are :func:`tracer.sampling.hashing.permutation_element`
(exactly uniform over S_b for b <= 8192, given ideal hash words).  Digits
beyond the index's leading digit are zero before scrambling and are scrambled
too (a random permutation does not fix 0), so every randomized value has K
random digits.
"""
import numpy as np
from numba import njit

from ..catalogue import SamplerInfo
from ..context import (IP_A, IP_B, IP_C, IP_D, IP_E, IP_F, IP_J_LIMIT, IP_MAPPING, IP_MAX_DIMS, IP_RANDOMIZE,
                       IP_SEED, IP_TU_AUX, IP_TU_AUX2, MAPPING_GLOBAL, RAND_CRANLEY_PATTERSON, RAND_DIGIT_SHIFT,
                       RAND_FAURE, RAND_NONE, RAND_OWEN, RAND_PERMUTE_DIGITS)
from ..base2 import cp_shift_float
from ..faure import faure_element
from ..hashing import (FY_PACK_MAX_N, FY_PACKED_PER_WORD, FY_PACKED_RANGE, accepted_word, clamp_unit, dim_key,
                       fisher_yates_from_word, mix64, permutation_element_mixed, uniform_below)
from ..kernel import hashed_uniform
from ..radical_inverse import digit_permutation_key, divmod_u64, owen_node_key

INFO = SamplerInfo(
    name="faure-sequence", family="faure-sequence", sid=16, kind="sequence",
    randomizations=("none", "cranley-patterson", "digit-shift", "permute-digits", "faure", "owen"),
    default="owen", mappings=("per-pixel", "global"), max_dims=1021, max_index=1 << 64,
    summary="Faure (0, s)-sequence in a prime base b >= s: generator matrices P^j (Pascal matrix mod b); "
            "option dimensions=s (b = smallest prime >= s, default s = 5) or base=b",
    padding="dimensions >= b (the base, 5 by default, at most 1021) come from hashed_uniform",
    label="Faure (0,s)-Sequence",
    description="Faure's (0, s)-sequence: powers of the Pascal matrix in a prime base b >= s",
    reference="Faure 1982, Discrepance de suites associees a un systeme de numeration (en dimension s), "
              "Acta Arith. 41; Niederreiter 1992, §4.2",
    options=("dimensions", "base"),
)

DEFAULT_DIMS = 5
DEFAULT_BASE = 5         # the smallest prime >= DEFAULT_DIMS
MAX_BASE = 1021          # the largest prime below 1024 (INFO.max_dims)

_SHIFT_SALT = np.uint64(0x2545F4914F6CDD1D)
_PERM_SALT = np.uint64(0x7C3F1A2B5D9E8F61)


def _is_prime(n: int) -> bool:
    return n >= 2 and all(n % p for p in range(2, int(n ** 0.5) + 1))


def _option_int(cfg, name, value, lo, hi):
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"sampler {cfg.name!r}: option {name} must be an integer, got {value!r}")
    if not lo <= int(value) <= hi:
        raise ValueError(f"sampler {cfg.name!r}: option {name} must be in [{lo}, {hi}], got {value}")
    return int(value)


def choose_base(cfg) -> int:
    """The prime base from the options ``dimensions`` / ``base`` (popped from cfg.options)."""
    dims = cfg.options.pop("dimensions", None)
    base = cfg.options.pop("base", None)
    if dims is not None:
        dims = _option_int(cfg, "dimensions", dims, 1, MAX_BASE)
    if base is None:
        base = max(DEFAULT_DIMS if dims is None else dims, 2)
        while not _is_prime(base):
            base += 1
        return base
    base = _option_int(cfg, "base", base, 2, MAX_BASE)
    if not _is_prime(base):
        raise ValueError(f"sampler {cfg.name!r}: option base must be a prime, got {base}")
    if dims is not None and base < dims:
        raise ValueError(f"sampler {cfg.name!r}: option base={base} must be >= dimensions={dims} "
                         f"(a (0, s)-sequence in base b needs s <= b)")
    return base


def digit_counts(b: int):
    """(K, D): K output digits (the largest K with b^K <= 2^53) and D index
    digits (the smallest D with b^D >= 2^64)."""
    k = 0
    while b ** (k + 1) <= 1 << 53:
        k += 1
    d = 0
    while b ** d < 1 << 64:
        d += 1
    return k, d


def pascal_matrix(b: int, size: int) -> np.ndarray:
    """P[r, k] = binom(k, r) mod b (size x size, upper triangular), by Pascal's
    rule binom(k, r) = binom(k-1, r-1) + binom(k-1, r)."""
    p = np.zeros((size, size), dtype=np.int64)
    p[0, :] = 1
    for k in range(1, size):
        p[1:k + 1, k] = (p[0:k, k - 1] + p[1:k + 1, k - 1]) % b
    return p


def generator_matrices(b: int, count: int, size: int) -> np.ndarray:
    """C_j = P^j mod b for j < count, shape (count, size, size) (C_0 = I)."""
    p = pascal_matrix(b, size)
    out = np.empty((count, size, size), dtype=np.int64)
    c = np.eye(size, dtype=np.int64)
    for j in range(count):
        out[j] = c
        c = (p @ c) % b        # entries < b <= 1021: sums of size products fit easily
    return out


def digit_base(dim, options=None):
    """Base of dimension ``dim``'s digits (the viewer's elementary-interval grids):
    the base the options ``dimensions`` / ``base`` choose (:func:`choose_base`), else the default."""
    if not options:
        return DEFAULT_BASE
    from types import SimpleNamespace
    return choose_base(SimpleNamespace(name=INFO.name, options=dict(options)))


def build(cfg, tables):
    """Generator matrices of all b coordinates: rows r < K (output digits),
    columns k < D (index digits), uint32[b, K, D] at IP_TU_AUX; ip[IP_A] = b,
    IP_B = K, IP_C = D, IP_D = bits of a packed index digit."""
    b = choose_base(cfg)
    k_out, d_in = digit_counts(b)
    mats = generator_matrices(b, b, max(k_out, d_in))[:, :k_out, :d_in]
    tables.ip[IP_A] = b
    tables.ip[IP_B] = k_out
    tables.ip[IP_C] = d_in
    bits = (b - 1).bit_length()
    assert d_in <= 2 * (64 // bits), b          # the index's digits fit two packed words
    tables.ip[IP_D] = bits
    tables.ip[IP_TU_AUX] = tables.add_u32(mats)
    tables.ip[IP_MAX_DIMS] = b
    tables.custom_index = False
    if cfg.mapping == "global":
        _global_tables(cfg, tables, b, mats, k_out)


@njit(cache=True, nogil=True, inline="always")
def _digit(lo, hi, k, bits, per_word):
    """Index digit a_k from the two packed words (``bits`` bits a digit)."""
    mask = (np.uint64(1) << np.uint64(bits)) - np.uint64(1)
    if k < per_word:
        return (lo >> np.uint64(k * bits)) & mask
    return (hi >> np.uint64((k - per_word) * bits)) & mask


@njit(cache=True, nogil=True)
def faure_digits(ip, tu, index, dim, mode, kd):
    """(R, B): coordinate ``dim`` of point ``index`` under randomization
    ``mode`` with the coordinate's key ``kd`` is R / B, B = b^(digits formed)."""
    b = np.uint64(ip[IP_A])
    n_out = ip[IP_B]
    n_in = ip[IP_C]
    bits = ip[IP_D]
    per_word = 64 // bits
    inv_b = 1.0 / np.float64(b)
    # the index's digits a_0 .. a_{n_dig-1}, packed into two words (build checks they fit)
    lo = np.uint64(0)
    hi = np.uint64(0)
    n_dig = 0
    a = np.uint64(index)
    while a != np.uint64(0):
        a, d = divmod_u64(a, b, inv_b)
        if n_dig < per_word:
            lo |= d << np.uint64(n_dig * bits)
        else:
            hi |= d << np.uint64((n_dig - per_word) * bits)
        n_dig += 1
    mat = ip[IP_TU_AUX] + dim * n_out * n_in
    kp = mix64(kd ^ _PERM_SALT)
    ks = mix64(kd ^ _SHIFT_SALT)
    r_int = np.uint64(0)       # the digits so far, as an integer
    q = np.uint64(0)           # unscrambled digits so far: the Owen-tree node
    big_b = np.uint64(1)       # b^r
    packed = b <= np.uint64(FY_PACK_MAX_N)
    per_perm_word = FY_PACKED_PER_WORD[np.int64(b)] if packed else 0
    word_range = FY_PACKED_RANGE[np.int64(b)] if packed else np.uint64(1)
    left = 0
    w = 0
    u = np.uint64(0)
    plain = mode != RAND_OWEN and mode != RAND_PERMUTE_DIGITS and mode != RAND_DIGIT_SHIFT
    for r in range(n_out):
        if r >= n_dig and plain:
            break              # y_r = 0 from here on, and sigma_b(0) = 0
        # y_r = sum_{k >= r} C_j[r, k] a_k mod b (< 64 * 1021^2 before the mod)
        acc = np.uint64(0)
        row = mat + r * n_in
        for k in range(r, n_dig):
            acc += np.uint64(tu[row + k]) * _digit(lo, hi, k, bits, per_word)
        _, y = divmod_u64(acc, b, inv_b)
        if mode == RAND_OWEN:
            z = permutation_element_mixed(y, b, owen_node_key(kp, r, q))
            q += y * big_b
        elif mode == RAND_PERMUTE_DIGITS:
            if packed:
                # b <= FY_PACK_MAX_N: several digits' Fisher-Yates shuffles per accepted word
                if left == 0:
                    u = accepted_word(kp, w, word_range)
                    w += 1
                    left = per_perm_word
                pz, u = fisher_yates_from_word(np.int64(y), np.int64(b), u)
                z = np.uint64(pz)
                left -= 1
            else:
                z = permutation_element_mixed(y, b, digit_permutation_key(kp, r))
        elif mode == RAND_DIGIT_SHIFT:
            z = y + uniform_below(ks, r, b)
            if z >= b:
                z -= b
        elif mode == RAND_FAURE:
            z = faure_element(b, y)
        else:
            z = y
        r_int = r_int * b + z
        big_b = big_b * b
    return r_int, big_b


@njit(cache=True, nogil=True, inline="always")
def faure_value(ip, tu, index, dim, mode, kd):
    """Coordinate ``dim`` of point ``index`` (float64 in [0, 1), before clamping)."""
    r_int, big_b = faure_digits(ip, tu, index, dim, mode, kd)
    return np.float64(r_int) / np.float64(big_b)


# ---------------------------------------------------------------------------
# Global mapping: one sequence over the image (as pbrt's Sobol'/Halton samplers)


def inverse_mod(a, b: int) -> np.ndarray:
    """Inverse of the square integer matrix ``a`` modulo the prime b (Gauss-Jordan)."""
    m = a.shape[0]
    aug = np.concatenate([np.asarray(a, dtype=np.int64) % b, np.eye(m, dtype=np.int64)], axis=1)
    for c in range(m):
        piv = next((r for r in range(c, m) if aug[r, c] % b), None)
        if piv is None:
            raise ValueError(f"matrix is singular modulo {b}")
        aug[[c, piv]] = aug[[piv, c]]
        aug[c] = aug[c] * pow(int(aug[c, c]), -1, b) % b
        for r in range(m):
            if r != c and aug[r, c]:
                aug[r] = (aug[r] - aug[r, c] * aug[c]) % b
    return aug[:, m:]


def _global_tables(cfg, tables, b, mats, k_out):
    """Pixel cells b^-ex x b^-ey of the unit square (b^ex >= width, b^ey >= height):
    in every block of b^m indices (m = ex + ey) each cell holds one point, because
    coordinates 0 and 1 form a (0, m, 2)-net.  The block offset l of pixel (x, y)
    in block s solves A l = t - (the digits of s's contribution) mod b, A = the
    first ex rows of C_0 and ey rows of C_1 (columns < m), t = the digits of x
    and y, most significant first; A^-1 mod b is stored (uint32[m, m])."""
    ex = ey = 0
    while b ** ex < cfg.width:
        ex += 1
    while b ** ey < cfg.height:
        ey += 1
    m = ex + ey
    bits = (b - 1).bit_length()
    if cfg.width > 65536 or cfg.height > 65536 or m * bits > 64 or m > k_out:
        raise ValueError(f"sampler {cfg.name!r}: the global mapping supports images up to 65536 pixels "
                         f"wide and high, got {cfg.width}x{cfg.height}")
    a = np.concatenate([mats[0][:ex, :m], mats[1][:ey, :m]], axis=0)
    ip = tables.ip
    ip[IP_E] = ex
    ip[IP_F] = ey
    ip[IP_TU_AUX2] = tables.add_u32(inverse_mod(a, b) if m else np.zeros(1))
    ip[IP_J_LIMIT] = min(b ** (k_out - m), 1 << 62)     # indices below b^K: exact values
    tables.custom_index = True


@njit(cache=True, nogil=True, inline="always")
def _pixel_target(ip, tu, r, x, y, s):
    """Row r of the system: target digit minus the contribution of the block number s."""
    b = np.uint64(ip[IP_A])
    inv_b = 1.0 / np.float64(b)
    ex = ip[IP_E]
    m = ex + ip[IP_F]
    if r < ex:
        c, row, v, nd = 0, r, x, ex
    else:
        c, row, v, nd = 1, r - ex, y, ip[IP_F]
    for _ in range(nd - 1 - row):          # digit nd-1-row of v (most significant first)
        v, _d = divmod_u64(v, b, inv_b)
    _, t = divmod_u64(v, b, inv_b)
    n_in = ip[IP_C]
    base = ip[IP_TU_AUX] + c * ip[IP_B] * n_in + row * n_in + m
    acc = np.uint64(0)
    col = base
    a = np.uint64(s)
    while a != np.uint64(0):
        a, d = divmod_u64(a, b, inv_b)
        acc += np.uint64(tu[col]) * d
        col += 1
    _, acc = divmod_u64(acc, b, inv_b)
    return t + b - acc if t < acc else t - acc


@njit(cache=True, nogil=True)
def sample_index(ip, tu, tf, px, py, j):
    """Index of sample j of pixel (px, py) under the global mapping: j b^m + l."""
    b = np.uint64(ip[IP_A])
    inv_b = 1.0 / np.float64(b)
    m = ip[IP_E] + ip[IP_F]
    bits = np.uint64(ip[IP_D])
    x = np.uint64(px)
    y = np.uint64(py)
    s = np.uint64(j)
    rhs = np.uint64(0)                       # the m target digits, packed (build checks m * bits <= 64)
    for r in range(m):
        rhs |= _pixel_target(ip, tu, r, x, y, s) << (np.uint64(r) * bits)
    mask = (np.uint64(1) << bits) - np.uint64(1)
    inv = ip[IP_TU_AUX2]
    l_int = np.uint64(0)
    big_b = np.uint64(1)
    for c in range(m):
        acc = np.uint64(0)
        for r in range(m):
            acc += np.uint64(tu[inv + c * m + r]) * ((rhs >> (np.uint64(r) * bits)) & mask)
        _, lc = divmod_u64(acc, b, inv_b)
        l_int += lc * big_b
        big_b *= b
    return s * big_b + l_int


@njit(cache=True, nogil=True)
def _in_pixel(ip, tu, index, dim):
    """Dimension 0/1 under the global mapping: frac(b^e x) of the unscrambled coordinate."""
    r_int, big_b = faure_digits(ip, tu, index, dim, RAND_NONE, np.uint64(0))
    cell = np.uint64(1)
    for _ in range(ip[IP_E] if dim == 0 else ip[IP_F]):
        cell *= np.uint64(ip[IP_A])
    if big_b <= cell:
        return 0.0
    q = big_b // cell
    return np.float64(r_int % q) / np.float64(q)


@njit(cache=True, nogil=True)
def value(ip, tu, tf, px, py, index, dim, key):
    if dim >= ip[IP_A]:
        return hashed_uniform(ip[IP_SEED], px, py, index, dim)     # beyond the base's b coordinates
    if dim < 2 and ip[IP_MAPPING] == MAPPING_GLOBAL:
        return clamp_unit(_in_pixel(ip, tu, index, dim))
    mode = ip[IP_RANDOMIZE]
    kd = dim_key(key, dim)
    x = faure_value(ip, tu, index, dim, mode, kd)
    if mode == RAND_CRANLEY_PATTERSON:
        return cp_shift_float(x, kd)
    return clamp_unit(x)
