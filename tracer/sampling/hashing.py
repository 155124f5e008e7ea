"""Integer hashes, bit tricks and hash-based permutations shared by all samplers.

Every function is exact on ``uint64`` (32-bit results are masked explicitly,
because Numba widens sub-64-bit arithmetic), allocation-free and ``nogil``.
``permutation_element`` (below) is uniform over all n! permutations given
ideal hash words: exactly for n <= 8192, within a stated distance above.
"""
import numpy as np
from numba import njit
from numba.cpython.unsafe.numbers import leading_zeros

M32 = np.uint64(0xFFFFFFFF)


@njit(cache=True, nogil=True, inline="always")
def mix64(x):
    """SplitMix64 finaliser (Steele, Lea, Flood 2014): a 64-bit bijective mixer."""
    x = np.uint64(x)
    x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


@njit(cache=True, nogil=True, inline="always")
def hash2(a, b):
    """Hash of two 64-bit words (order matters)."""
    return mix64(mix64(np.uint64(a) * np.uint64(0x9E3779B97F4A7C15) + np.uint64(0x632BE59BD9B4E019))
                 ^ np.uint64(b))


@njit(cache=True, nogil=True, inline="always")
def pixel_hash(seed, px, py):
    """Per-pixel decorrelation key: hash of (seed, px, py) (two SplitMix64 rounds)."""
    p = ((np.uint64(py) & M32) << np.uint64(32)) | (np.uint64(px) & M32)
    return mix64(mix64(p) ^ (np.uint64(seed) * np.uint64(0x9E3779B97F4A7C15) + np.uint64(0x632BE59BD9B4E019)))


@njit(cache=True, nogil=True, inline="always")
def dim_key(key, dim):
    """Key of dimension ``dim`` under the (already hashed) key ``key``: one round."""
    return mix64(np.uint64(key) ^ (np.uint64(dim) * np.uint64(0xD1B54A32D192ED03) + np.uint64(0x8CB92BA72F3D8DD7)))


@njit(cache=True, nogil=True, inline="always")
def reverse_bits32(v):
    """Reverse the 32 low bits of ``v`` (result < 2**32)."""
    v = np.uint64(v) & M32
    v = ((v >> np.uint64(1)) & np.uint64(0x55555555)) | ((v & np.uint64(0x55555555)) << np.uint64(1))
    v = ((v >> np.uint64(2)) & np.uint64(0x33333333)) | ((v & np.uint64(0x33333333)) << np.uint64(2))
    v = ((v >> np.uint64(4)) & np.uint64(0x0F0F0F0F)) | ((v & np.uint64(0x0F0F0F0F)) << np.uint64(4))
    v = ((v >> np.uint64(8)) & np.uint64(0x00FF00FF)) | ((v & np.uint64(0x00FF00FF)) << np.uint64(8))
    v = ((v >> np.uint64(16)) & np.uint64(0x0000FFFF)) | ((v & np.uint64(0x0000FFFF)) << np.uint64(16))
    return v & M32


# ---------------------------------------------------------------------------
# Random permutations, one element at a time
#
# ``permutation_element(i, n, key)`` is element i of a random permutation of
# {0, ..., n-1} chosen by ``key``: stateless and allocation-free.  Its random
# input is the SplitMix64 stream of the mixed key (word w = mix64(k + (w + 1) *
# golden); Steele, Lea, Flood 2014).  *If those words were ideal* (independent
# and uniform) the permutation is
#
#   n <= FY_MAX_N (32): exactly uniform over S_n.  Fisher–Yates (Durstenfeld
#       1964; Knuth, TAOCP vol. 2, Algorithm 3.4.2P) evaluated for one position
#       by tracing it back through the swaps.
#   n <= RS_MAX_N (8192): exactly uniform over S_n.  Fisher–Yates' first step
#       (entry 0 gets a uniform j_0, so digit 0 costs one draw), then the other
#       entries by Rao–Sandelius recursive random bisection (Rao 1961,
#       Sandelius 1962; evaluated per element as in Stefanov & Shi's FastPRP,
#       2012): one random bit per element, the 0s before the 1s, each part
#       shuffled the same way with its own words, Fisher–Yates once a part has
#       <= RS_LEAF_N (16) elements.  For a part of m elements every split has
#       probability 2^-m, so P(sigma) = sum_c 2^-m / (c! (m - c)!) = 1 / m!.
#   n >  RS_MAX_N: swap-or-not (Hoang, Morris, Rogaway, CRYPTO 2012) with
#       SON_ROUNDS = 48 rounds, *statistically* uniform: the image of one
#       element is within total variation 2^-48 of uniform (in each round it
#       moves, with probability 1/2, to K_r - x with K_r uniform); a pair of
#       images is within about 5 * 2^-48 (1.7e-14) of a uniform pair of distinct
#       values (the pair chain, computed exactly for n = 40 and 64, loses a
#       factor 2 per round); the joint law of more elements is not bounded.
#
# Every bounded draw is exact, not merely unbiased up to 2^-64: a word carries
# the draws of several Fisher–Yates steps as the mixed-radix digits of
# floor(u * P / 2^64), P <= 2^FY_WORD_BITS the product of their ranges, and a
# word is accepted only if (u * P mod 2^64) >= 2^64 mod P (Lemire 2019, "Fast
# random integer generation in an interval"), otherwise the block's next word
# is tried (probability < P / 2^64 <= 2^-8).  Then floor(u * P / 2^64) is
# exactly uniform on [0, P), i.e. the digits are independent and uniform.
# Swap-or-not's K_r are drawn the same way.
# ---------------------------------------------------------------------------

GOLDEN64 = np.uint64(0x9E3779B97F4A7C15)
FY_MAX_N = 32
RS_MAX_N = 8192
RS_LEAF_N = 16
SON_ROUNDS = 48
FY_WORD_BITS = 56
_RETRY = np.uint64(1) << np.uint64(40)      # word index step of a rejected block's next try
_BITKEY = np.uint64(0xA24BAED4963EE407)
_PEELKEY = np.uint64(0x3C79AC492BA7B653)
# 2^16 * golden: permutation j of a family keyed k0 + j * STREAM_STRIDE reads
# the stream of k0 from word j * 2^16 on (distinct counters for j, w < 2^16).
STREAM_STRIDE = np.uint64((0x9E3779B97F4A7C15 << 16) & 0xFFFFFFFFFFFFFFFF)


@njit(cache=True, nogil=True, inline="always")
def stream_word(k, w):
    """Word ``w`` (>= 0) of the SplitMix64 stream seeded ``k``."""
    return mix64(np.uint64(k) + (np.uint64(w) + np.uint64(1)) * GOLDEN64)


@njit(cache=True, nogil=True, inline="always")
def mul_split(u, r):
    """(floor(u * r / 2^64), u * r mod 2^64) for uint64 ``u`` and ``r < 2^32``,
    exact (the 96-bit product from two 32 x 32-bit products)."""
    u = np.uint64(u)
    r = np.uint64(r)
    lo = (u & M32) * r
    hi = (u >> np.uint64(32)) * r + (lo >> np.uint64(32))
    return hi >> np.uint64(32), ((hi & M32) << np.uint64(32)) | (lo & M32)


@njit(cache=True, nogil=True, inline="always")
def accepts(u, p):
    """True iff floor(u * p / 2^64) is an accepted, exactly uniform draw in [0, p)
    (Lemire 2019: the low word of u * p at least 2^64 mod p; 1 <= p < 2^64)."""
    low = np.uint64(u) * np.uint64(p)
    if low >= np.uint64(p):
        return True
    return low >= (np.uint64(0) - np.uint64(p)) % np.uint64(p)


@njit(cache=True, nogil=True, inline="always")
def accepted_word(k, w, p):
    """The first word of block ``w`` of the stream of ``k`` (words w, w + 2^40,
    w + 2 * 2^40, ...) that :func:`accepts` for the range ``p``."""
    idx = np.uint64(w)
    u = stream_word(k, idx)
    while not accepts(u, p):
        idx += _RETRY
        u = stream_word(k, idx)
    return u


@njit(cache=True, nogil=True, inline="always")
def uniform_below(k, w, n):
    """Exactly uniform integer in [0, n) (n < 2^32) from block ``w`` of the stream of ``k``."""
    d, _ = mul_split(accepted_word(k, w, n), n)
    return d


@njit(cache=True, nogil=True, inline="always")
def popcount64(x):
    """Number of set bits of a uint64 (SWAR)."""
    x = np.uint64(x)
    x = x - ((x >> np.uint64(1)) & np.uint64(0x5555555555555555))
    x = (x & np.uint64(0x3333333333333333)) + ((x >> np.uint64(2)) & np.uint64(0x3333333333333333))
    x = (x + (x >> np.uint64(4))) & np.uint64(0x0F0F0F0F0F0F0F0F)
    return np.int64((x * np.uint64(0x0101010101010101)) >> np.uint64(56))


@njit(cache=True, nogil=True, inline="always")
def bit_length(v):
    """Number of bits of the uint64 ``v`` (0 for 0)."""
    return np.int64(64 - leading_zeros(np.uint64(v)))


# Steps per full Fisher–Yates block and number of doubling blocks before them,
# by bits(m - 1) (tables instead of two integer divisions per call).
FY_BLOCK_STEPS = np.array([1] + [FY_WORD_BITS // b for b in range(1, 65)], dtype=np.int64)
FY_LEAD_BLOCKS = np.array([max(int(g) - 1, 0).bit_length() for g in FY_BLOCK_STEPS], dtype=np.int64)


@njit(cache=True, nogil=True, inline="always")
def _fy_block(w, lead, g):
    """[start, end) of the steps whose draws block ``w`` carries: sizes 1, 2, 4,
    ... (``lead`` doubling blocks, all smaller than ``g``), then ``g``."""
    if w < lead:
        return (np.int64(1) << w) - 1, (np.int64(2) << w) - 1
    start = ((np.int64(1) << lead) - 1) + (w - lead) * g
    return start, start + g


@njit(cache=True, nogil=True, inline="always")
def fisher_yates_element(x, m, k):
    """Entry ``x`` of the array [0, 1, ..., m-1] after the Fisher–Yates shuffle
    "for s = 0 .. m-2: swap entries s and j_s, j_s uniform in [s, m-1]" drawn
    from the stream of ``k`` (int64 0 <= x < m <= 2^32).

    Entry x is final after step x (later steps touch entries > x), when it takes
    what entry j_x held; tracing that entry back through steps x-1 .. 0 (step s
    brought it from entry s iff j_s is where it is) gives the original value.
    The draws of a block of steps come from one accepted word, the highest
    step's first; blocks hold 1, 2, 4, ... steps, then g = FY_WORD_BITS //
    bits(m - 1), so entry x costs at most about 2x + 1 draws and
    log2(x) + x / g + 1 words (entry 0: one word, one draw).
    """
    if m <= 1:
        return np.int64(0)
    last = m - 1
    beta = bit_length(last)
    g = FY_BLOCK_STEPS[beta]
    lead = FY_LEAD_BLOCKS[beta]
    if x >= last:
        p = last
        s = last - 1
        have = True
    else:
        p = np.int64(0)
        s = x
        have = False
    if s < (np.int64(1) << lead) - 1:
        w = bit_length(s + 1) - 1
    else:
        w = lead + (s - ((np.int64(1) << lead) - 1)) // g
    while w >= 0:
        start, end = _fy_block(w, lead, g)
        end = min(end, last)
        idx = np.uint64(w)
        p0 = p
        have0 = have
        while True:
            u = stream_word(k, idx)
            rng = np.uint64(1)
            for t in range(end - 1, start - 1, -1):
                r = np.uint64(m - t)
                rng *= r
                d, u = mul_split(u, r)
                if t > s:
                    continue
                j = t + np.int64(d)
                if not have:
                    p = j
                    have = True
                elif j == p:
                    p = t
            # u is now the low word of (word * rng): Lemire's acceptance test
            if u >= rng or u >= (np.uint64(0) - rng) % rng:
                break
            p = p0
            have = have0
            idx += _RETRY
        w -= 1
    return p


def _packed_per_word(m):
    f = 1
    for v in range(2, m + 1):
        f *= v
    c = 1
    while f ** (c + 1) <= 1 << FY_WORD_BITS:
        c += 1
    return c, f ** c


# Fisher–Yates shuffles of m <= FY_PACK_MAX_N elements, several to a word
# (a family of independent shuffles read from one stream, see
# fisher_yates_from_word): FY_PACKED_PER_WORD[m] shuffles, whose draws have the
# range product FY_PACKED_RANGE[m] = (m!)^FY_PACKED_PER_WORD[m] <= 2^56.
FY_PACK_MAX_N = 12
_PACK = [(1, 1), (1, 1)] + [_packed_per_word(m) for m in range(2, FY_PACK_MAX_N + 1)]
FY_PACKED_PER_WORD = np.array([c for c, _ in _PACK], dtype=np.int64)
FY_PACKED_RANGE = np.array([p for _, p in _PACK], dtype=np.uint64)


@njit(cache=True, nogil=True, inline="always")
def fisher_yates_from_word(x, m, u):
    """(entry x of a Fisher–Yates shuffle of [0, m), rest of u): the shuffle of
    :func:`fisher_yates_element`, all m - 1 draws taken from the running word
    ``u`` (highest step first).  Consecutive shuffles of a family share one
    accepted word (:func:`accepted_word` with range FY_PACKED_RANGE[m]), so
    their draws are independent and exactly uniform."""
    last = m - 1
    p = last
    have = x >= last
    for t in range(last - 1, -1, -1):
        d, u = mul_split(u, m - t)
        if t > x:
            continue
        j = t + np.int64(d)
        if not have:
            p = j
            have = True
        elif j == p:
            p = t
    return p, u


@njit(cache=True, nogil=True)
def rao_sandelius_element(x, m, k):
    """Output position of element ``x`` of [0, m) (m <= RS_MAX_N) under the
    recursive random bisection keyed by ``k``; parts of at most RS_LEAF_N
    elements are finished by :func:`fisher_yates_element`.  A part is named by
    p = (first output position << 8 | depth) + 1 < 2^21 and reads the stream
    of k from word p * 2^7 on (its bits: words p * 2^7 + w, w < 2^7; a leaf's
    shuffle: the key k + p * 2^7 * golden), so distinct parts read distinct words."""
    off = np.int64(0)
    depth = np.int64(0)
    while True:
        base = ((((np.uint64(off) << np.uint64(8)) | np.uint64(depth)) + np.uint64(1))
                << np.uint64(7))
        if m <= RS_LEAF_N:
            return off + fisher_yates_element(x, m, np.uint64(k) + base * GOLDEN64)
        ones = np.int64(0)
        ones_before = np.int64(0)
        bit = np.uint64(0)
        xw = x >> 6
        nw = (m + 63) >> 6
        for w in range(nw):
            word = stream_word(k, base + np.uint64(w))
            if w == nw - 1 and (m & 63) != 0:
                word &= (np.uint64(1) << np.uint64(m & 63)) - np.uint64(1)
            if w == xw:
                xb = np.uint64(x & 63)
                bit = (word >> xb) & np.uint64(1)
                ones_before = ones + popcount64(word & ((np.uint64(1) << xb) - np.uint64(1)))
            ones += popcount64(word)
        zeros = m - ones
        if bit == np.uint64(0):
            x = x - ones_before
            m = zeros
        else:
            x = ones_before
            off += zeros
            m = ones
        depth += 1


@njit(cache=True, nogil=True)
def peeled_rao_sandelius_element(x, m, k):
    """Entry x of: Fisher–Yates' first step (entry 0 takes j_0, uniform in
    [0, m), and entry j_0 takes 0), then a Rao–Sandelius shuffle of entries
    1 .. m-1.  Exactly uniform like either alone (the first step fixes a
    uniform entry 0, the rest is a uniform arrangement of what is left); entry 0,
    the digit 0 of every scrambled radical inverse above the index's leading
    digit, then costs one draw instead of a bisection."""
    j0 = np.int64(uniform_below(k, 0, np.uint64(m)))
    if x == 0:
        return j0
    y = 1 + rao_sandelius_element(x - 1, m - 1, mix64(np.uint64(k) ^ _PEELKEY))
    return np.int64(0) if y == j0 else y


@njit(cache=True, nogil=True)
def swap_or_not_element(x, m, k):
    """Image of ``x`` under SON_ROUNDS rounds of swap-or-not on Z_m (Hoang,
    Morris, Rogaway 2012): round r draws K_r uniform in [0, m) and swaps x with
    its partner K_r - x (mod m) iff a hash bit of (r, max(x, partner)) is set."""
    kb = mix64(np.uint64(k) ^ _BITKEY)
    mu = np.uint64(m)
    xu = np.uint64(x)
    for r in range(SON_ROUNDS):
        kr = uniform_below(k, r, mu)
        partner = kr - xu if kr >= xu else kr + mu - xu
        hi = partner if partner > xu else xu
        if mix64(kb ^ (((hi << np.uint64(8)) | np.uint64(r)) * GOLDEN64)) >> np.uint64(63):
            xu = partner
    return np.int64(xu)


@njit(cache=True, nogil=True, inline="always")
def permutation_element_mixed(i, n, k):
    """:func:`permutation_element` for a key ``k`` that is already a hash output
    (its stream words are used as they are).  A family of independent
    permutations may use the keys ``k0 + j * STREAM_STRIDE`` (j < 2^16)."""
    m = np.int64(n)
    if m <= 1:
        return np.uint64(0)
    x = np.int64(i)
    if m <= FY_MAX_N:
        return np.uint64(fisher_yates_element(x, m, k))
    if m <= RS_MAX_N:
        return np.uint64(peeled_rao_sandelius_element(x, m, k))
    return np.uint64(swap_or_not_element(x, m, k))


@njit(cache=True, nogil=True)
def permutation_element(i, n, key):
    """Element ``i`` of a random permutation of ``{0, ..., n-1}`` chosen by ``key``
    (uint64 result; ``1 <= n < 2^32``).

    Exactly uniform over all n! permutations for n <= RS_MAX_N (Fisher–Yates up
    to FY_MAX_N, Rao–Sandelius bisection above), statistically uniform above
    (swap-or-not, 48 rounds), *given ideal hash words*; every draw is exact
    (see the comment block above for the constructions, references and bounds).
    Different keys give independent permutations: the key is mixed once more
    here, so callers may pass ``base_key ^ constant``.
    """
    return permutation_element_mixed(i, n, mix64(np.uint64(key)))


@njit(cache=True, nogil=True, inline="always")
def u32_to_unit(v):
    """32-bit integer -> float64 in [0, 1), exactly ``v / 2**32``."""
    return np.float64(np.uint64(v) & M32) * (1.0 / 4294967296.0)


# Largest float32 below 1 (0x1.fffffep-1): every sample value is clamped to it so
# that a float64 value stays < 1 when the renderer converts it to float32.
ONE_MINUS_EPS32 = 0.99999994039535522


@njit(cache=True, nogil=True, inline="always")
def clamp_unit(x):
    """Clamp to [0, ONE_MINUS_EPS32] (float32-safe below 1)."""
    if x > ONE_MINUS_EPS32:
        return ONE_MINUS_EPS32
    return x
