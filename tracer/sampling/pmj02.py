"""Progressive multi-jittered (0, 2) sequences (Christensen, Kensler, Kilpatrick 2018,
"Progressive Multi-Jittered Sample Sequences", CGF 37(4), §4–5).

Generation (``generate_pmj02``, Numba, once per context and cached): start
from one random point; repeatedly double the count.  From N = 4^k to 2N each
old point's cell of the sqrt(N)×sqrt(N) grid gets a new point in the
diagonally opposite quadrant of that cell; from 2N to 4N each cell's two
remaining quadrants get one new point each (which of the two comes first is
random).  Within its quadrant a new point must fall into an empty elementary
interval of every shape 2^a × 2^(b) with a + b = log2(count after the
doubling): we pick a free finest x-stratum and a free finest y-stratum of the
quadrant at random and jitter inside their intersection, retrying until all
intermediate shapes are free (the paper's rejection step, restricted to
candidates that already satisfy the two 1D constraints).  Every power-of-two
prefix is then a (0, m, 2)-net and every power-of-four prefix is stratified on
the square grid.  Coordinates are stored as 32-bit fixed point.

The sampler (a set: N = spp rounded up to a power of two, at most PMJ02_MAX_N = 16384) keeps
``PMJ02_TABLES`` independent tables generated from the seed.  Pair p of
dimensions of a pixel takes table hash(pixel, p) mod T; pairs p >= 1 also
shuffle the sample index inside its octave [2^h, 2^(h+1)) (a nested
scramble of the low bits), so every power-of-two prefix of every pair is the
same point set as the table's prefix — a (0, m, 2)-net — while pairs are
decorrelated.  (A nested scramble of the whole index, as padded Sobol' uses,
would need every aligned block of the table to be a net, which pmj02 does not
promise beyond prefixes.)  Per pixel and
pair the values are randomized by ``digit-shift`` (default: random XOR, which
maps elementary intervals onto elementary intervals), ``owen``,
``cranley-patterson`` or ``none`` (table p mod T, unshuffled pair 0).
"""
import numpy as np
from numba import njit

from .base2 import finish_u32
from .context import IP_A, IP_B, IP_TU_AUX, RAND_NONE
from .hashing import M32, dim_key, mix64
from .owen import shuffle_index

PMJ02_TABLES = 8
# Tables are generated lazily, once per (size, seed) and process (``pmj02_tables``);
# a table of 2^m points is the first 2^m points of every longer one, so extending
# the limit changes no value of a smaller n.  Generation time grows about 8x per
# doubling near the top (one table, one core: 2^14 0.8 s, 2^15 1.9 s, 2^16 15 s):
# 2^17 would take minutes per table, hence the limit 2^16 (pbrt-v4's PMJ02BN
# tables also hold 65536 points).
PMJ02_MAX_N = 65536
_cache = {}


@njit(cache=True, nogil=True, inline="always")
def _rand_u32(state):
    state = state + np.uint64(0x9E3779B97F4A7C15)
    return state, mix64(state) & M32


@njit(cache=True, nogil=True)
def _mark(occ, x, y, log2nn):
    """Mark the point's elementary interval of every shape for 2^log2nn points."""
    nn = 1 << log2nn
    for a in range(log2nn + 1):
        xs = x >> np.uint64(32 - a) if a > 0 else np.uint64(0)
        b = log2nn - a
        ys = y >> np.uint64(32 - b) if b > 0 else np.uint64(0)
        occ[a * nn + np.int64((ys << np.uint64(a)) | xs)] = 1


@njit(cache=True, nogil=True)
def _free(occ, x, y, log2nn):
    nn = 1 << log2nn
    for a in range(log2nn + 1):
        xs = x >> np.uint64(32 - a) if a > 0 else np.uint64(0)
        b = log2nn - a
        ys = y >> np.uint64(32 - b) if b > 0 else np.uint64(0)
        if occ[a * nn + np.int64((ys << np.uint64(a)) | xs)]:
            return False
    return True


@njit(cache=True, nogil=True)
def _place(occ, xs_free, ys_free, qx, qy, log2q, log2nn, state):
    """A point in quadrant (qx, qy) of size 2^-log2q, in free strata of every shape."""
    nn = 1 << log2nn
    sub = log2nn - log2q              # finest strata per quadrant side: 2^sub
    span = 1 << sub
    nx = 0
    for t in range(span):
        s = (qx << sub) + t
        if not occ[log2nn * nn + s]:              # shape a = log2nn: 1D x strata
            xs_free[nx] = s
            nx += 1
    ny = 0
    for t in range(span):
        s = (qy << sub) + t
        if not occ[0 * nn + s]:                   # shape a = 0: 1D y strata
            ys_free[ny] = s
            ny += 1
    shift = np.uint64(32 - log2nn)
    tries = 0
    while True:
        state, r1 = _rand_u32(state)
        state, r2 = _rand_u32(state)
        state, jx = _rand_u32(state)
        state, jy = _rand_u32(state)
        if nx == 0 or ny == 0:
            break
        cx = np.uint64(xs_free[r1 % nx])
        cy = np.uint64(ys_free[r2 % ny])
        mask = (np.uint64(1) << shift) - np.uint64(1)
        x = (cx << shift) | (jx & mask)
        y = (cy << shift) | (jy & mask)
        if _free(occ, x, y, log2nn):
            _mark(occ, x, y, log2nn)
            return x, y, state, True
        tries += 1
        if tries > 64 * nx * ny:
            break
    # Exhaustive fallback over all candidate pairs.
    for a in range(nx):
        for b in range(ny):
            state, jx = _rand_u32(state)
            state, jy = _rand_u32(state)
            mask = (np.uint64(1) << shift) - np.uint64(1)
            x = (np.uint64(xs_free[a]) << shift) | (jx & mask)
            y = (np.uint64(ys_free[b]) << shift) | (jy & mask)
            if _free(occ, x, y, log2nn):
                _mark(occ, x, y, log2nn)
                return x, y, state, True
    return np.uint64(0), np.uint64(0), state, False


@njit(cache=True, nogil=True)
def generate_pmj02(log2n, seed, out):
    """Fill out (uint32[2^log2n, 2]) with a pmj02 sequence; returns False on failure."""
    n_total = 1 << log2n
    state = mix64(np.uint64(seed) ^ np.uint64(0x3C6EF372FE94F82B))
    state, x0 = _rand_u32(state)
    state, y0 = _rand_u32(state)
    out[0, 0] = x0
    out[0, 1] = y0
    occ = np.zeros((log2n + 1) * n_total + 1, dtype=np.uint8)
    xs_free = np.zeros(n_total + 1, dtype=np.int64)
    ys_free = np.zeros(n_total + 1, dtype=np.int64)
    count = 1
    log2c = 0
    while count < n_total:
        log2nn = log2c + 1                 # points after this doubling: 2^log2nn
        nn = 1 << log2nn
        occ[: (log2nn + 1) * nn] = 0
        for s in range(count):
            _mark(occ, np.uint64(out[s, 0]), np.uint64(out[s, 1]), log2nn)
        if log2c % 2 == 0:
            # count = 4^k: cells of side 2^-(log2c/2); new point in the opposite quadrant
            lc = log2c // 2
            for s in range(count):
                x = np.uint64(out[s, 0])
                y = np.uint64(out[s, 1])
                qx = np.int64(x >> np.uint64(31 - lc)) ^ 1
                qy = np.int64(y >> np.uint64(31 - lc)) ^ 1
                px_, py_, state, ok = _place(occ, xs_free, ys_free, qx, qy, lc + 1, log2nn, state)
                if not ok:
                    return False
                out[count + s, 0] = px_
                out[count + s, 1] = py_
        else:
            # count = 2·4^k: cells of side 2^-lc hold two points (diagonal quadrants)
            lc = (log2c - 1) // 2
            half = count // 2
            for s in range(half):
                x = np.uint64(out[s, 0])
                y = np.uint64(out[s, 1])
                qx = np.int64(x >> np.uint64(31 - lc))
                qy = np.int64(y >> np.uint64(31 - lc))
                state, coin = _rand_u32(state)
                if coin & np.uint64(1):
                    qx ^= 1
                else:
                    qy ^= 1
                px_, py_, state, ok = _place(occ, xs_free, ys_free, qx, qy, lc + 1, log2nn, state)
                if not ok:
                    return False
                out[count + s, 0] = px_
                out[count + s, 1] = py_
                px_, py_, state, ok = _place(occ, xs_free, ys_free, qx ^ 1, qy ^ 1, lc + 1, log2nn, state)
                if not ok:
                    return False
                out[count + half + s, 0] = px_
                out[count + half + s, 1] = py_
        count *= 2
        log2c += 1
    return True


def construction_seed(cfg) -> int:
    """The seed the pmj02 tables are generated from: the option ``construction_seed``
    (popped from cfg.options; an integer in [0, 2^63)) or, by default, the user seed.  A
    fixed construction seed builds the tables once and lets the seed randomize only the
    scrambling (``integrate`` does so: a study of n points then times the randomization,
    not a new construction per seed)."""
    value = cfg.options.pop("construction_seed", None)
    if value is None:
        return int(cfg.seed)
    if isinstance(value, str) and value.strip().isdigit():
        value = int(value)
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or not 0 <= value < 1 << 63:
        raise ValueError(f"{cfg.name} option construction_seed must be an integer in [0, 2^63), got {value!r}")
    return int(value)


def pmj02_tables(log2n: int, seed: int, count: int = PMJ02_TABLES) -> np.ndarray:
    """``count`` independent pmj02 tables, uint32[count, 2^log2n, 2] (cached)."""
    key = (log2n, seed, count)
    if key not in _cache:
        t = np.zeros((count, 1 << log2n, 2), dtype=np.uint32)
        for k in range(count):
            if not generate_pmj02(log2n, np.uint64((seed * 0x9E3779B1 + k) & ((1 << 64) - 1)), t[k]):
                raise RuntimeError("pmj02 generation failed")
        if len(_cache) > 8:
            _cache.clear()
        t.setflags(write=False)
        _cache[key] = t
    return _cache[key]


@njit(cache=True, nogil=True, inline="always")
def pmj02_value(ip, tu, idx, d, r, key):
    log2n = ip[IP_A]
    ntab = ip[IP_B]
    pair = np.uint64(d >> 1)
    pk = dim_key(key, pair)
    if r == RAND_NONE:
        t = pair % np.uint64(ntab)
    else:
        t = (pk >> np.uint64(40)) % np.uint64(ntab)
    i = np.uint64(idx)
    if pair != np.uint64(0) and i > np.uint64(1):
        # Shuffle inside the octave [2^h, 2^(h+1)) that holds i: every
        # power-of-two prefix maps onto itself, so it stays the same net.
        h = np.uint64(0)
        while (i >> (h + np.uint64(1))) != np.uint64(0):
            h += np.uint64(1)
        top = np.uint64(1) << h
        low = shuffle_index(i - top, (pk ^ (h * np.uint64(0x9E3779B97F4A7C15))) & M32, top - np.uint64(1))
        i = top | low
    n = np.uint64(1) << np.uint64(log2n)
    v = np.uint64(tu[ip[IP_TU_AUX] + np.int64(((t * n + i) << np.uint64(1)) + np.uint64(d & 1))])
    return finish_u32(v, r, dim_key(pk, np.uint64(d & 1)))
