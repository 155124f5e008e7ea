"""Every randomization is exactly what it claims (issue 9, items 1 and 2).

A randomized point must be U[0, 1) in distribution, every random digit or
index permutation uniform over S_n, and the permutations of different digits,
dimensions, pixels and seeds independent.  Expected values come from theory,
tolerances from the standard error under that theory: a mean within 4 SE of
1/2 (SE = 1 / sqrt(12 N)), an empirical CDF within 4 SE of x (SE =
sqrt(x (1 - x) / N)), and chi-square goodness of fit with p > 1e-3.  The seeds
are fixed, so each check is deterministic; at these tolerances a correct
sampler fails one of the few thousand checks with probability of about 0.1.

The many-seed draws use a batched kernel that calls the renderer's own
``pixel_sample_index`` / ``sample_value`` with the seed slot of the sampler
context changed (it equals ``points(..., seed=s)``, checked below); pmj02,
whose tables are built from the seed, gets a context per seed.
"""
import math
from itertools import permutations

import numpy as np
import pytest
from scipy import stats

from tracer.sampling import points, samplers
from tracer.sampling.context import IP_SEED
from tracer.sampling.hashing import FY_MAX_N, RS_MAX_N, permutation_element
from tracer.sampling.kernel import pixel_sample_index, sample_value
from tracer.sampling.registry import make_context

from numba import njit  # noqa: E402  (after tracer: it chooses the Numba cache folder)

N_SEEDS = 10000
SET_N = 16


@njit(cache=False)
def _draw_kernel(ip, tu, tf, keys, idxs, dims, out):
    q = ip.copy()
    for a in range(keys.shape[0]):
        q[IP_SEED] = keys[a, 0]
        px = keys[a, 1]
        py = keys[a, 2]
        for b in range(idxs.size):
            j = pixel_sample_index(q, tu, tf, px, py, np.uint64(idxs[b]))
            for c in range(dims.size):
                out[a, b, c] = sample_value(q, tu, tf, px, py, j, dims[c])


@njit(cache=False)
def _perm_kernel(n, keys, out):
    for a in range(keys.size):
        for i in range(out.shape[1]):
            out[a, i] = permutation_element(i, n, keys[a])


def _context(name, rand, mapping="per-pixel", seed=0, **kw):
    spec = {s["name"]: s for s in samplers()}[name]
    n = SET_N if spec["kind"] == "set" else 0
    return make_context(name, rand, mapping=mapping, seed=seed, n=kw.pop("n", n),
                        width=kw.pop("width", 64), height=kw.pop("height", 64), **kw)


def draw(name, rand, idxs, dims, seeds=None, pixels=None, mapping="per-pixel", **kw):
    """Values [key, index, dim] over seeds (pixel (0, 0)) or over pixels (seed 0)."""
    idxs = np.asarray(idxs, dtype=np.int64)
    dims = np.asarray(dims, dtype=np.int64)
    if pixels is None:
        seeds = np.arange(N_SEEDS) if seeds is None else np.asarray(seeds)
        keys = np.stack([seeds, np.zeros_like(seeds), np.zeros_like(seeds)], axis=1).astype(np.int64)
    else:
        p = np.arange(pixels)
        keys = np.stack([np.zeros_like(p), p % 64, p // 64], axis=1).astype(np.int64)
    out = np.empty((keys.shape[0], idxs.size, dims.size))
    if name == "pmj02" and pixels is None:      # tables depend on the seed: one context each
        for a, (s, px, py) in enumerate(keys):
            ctx = _context(name, rand, mapping, seed=int(s), **dict(kw))
            _draw_kernel(ctx.ip, ctx.tu, ctx.tf, keys[a:a + 1], idxs, dims, out[a:a + 1])
        return out
    ctx = _context(name, rand, mapping, **kw)
    _draw_kernel(ctx.ip, ctx.tu, ctx.tf, keys, idxs, dims, out)
    return out


def assert_uniform(x, what):
    """Mean and CDF at 0.1, 0.2, 0.5, 0.8 of U[0, 1) within 4 standard errors."""
    n = x.size
    assert np.all((x >= 0) & (x < 1)), what
    se = 1 / math.sqrt(12 * n)
    assert abs(x.mean() - 0.5) <= 4 * se, f"{what}: mean {x.mean():.5f}, want 0.5 +- {4 * se:.5f}"
    for t in (0.1, 0.2, 0.5, 0.8):
        f = np.mean(x < t)
        tol = 4 * math.sqrt(t * (1 - t) / n)
        assert abs(f - t) <= tol, f"{what}: P(x < {t}) = {f:.5f}, want {t} +- {tol:.5f}"


def chi2_p(counts):
    counts = np.asarray(counts, dtype=float).ravel()
    return stats.chisquare(counts).pvalue


def digit(x, b, k):
    """Digit k (k = 0: the b^-1 digit) of x in base b."""
    return (np.floor(x * b ** (k + 1)).astype(np.int64)) % b


# ---------------------------------------------------------------- the catalogue

def _random_configs():
    """(sampler, randomization, mapping) for every random combination offered:
    every randomization but 'none' and 'faure' (deterministic) and 'lms' (a
    linear scrambling alone keeps point 0 at the origin: it keeps the net, not
    uniformity; 'lms-shift' is tested), and the pseudo-random generators, whose
    only randomization is 'none'."""
    out = []
    for s in samplers():
        prng = s["randomizations"] == ["none"]
        for r in s["randomizations"]:
            if prng or r not in ("none", "faure", "lms"):
                for m in s["mappings"]:
                    out.append((s["name"], r, m))
    return out


RANDOM_CONFIGS = _random_configs()


def _dims(name, mapping):
    top = {s["name"]: s for s in samplers()}[name]["max_dims"] - 1
    if name == "halton":
        d = [0, 1, 2, 3, 11, 57, top]          # bases 2, 3, 5, 7, 37, 271, 7919
    elif name == "hammersley":
        d = [0, 1, 2, 3, 4, 12, top]           # i/N, then bases 2, 3, 5, 7, 37, 7919
    else:
        d = [0, 1, 2, 3, min(top, 57), top]
    if mapping == "global":
        d = [v for v in d if v >= 2]           # dims 0, 1: the pixel's own offsets
    return d


def _idxs(name):
    spec = {s["name"]: s for s in samplers()}[name]
    return [0, 1, 7, SET_N - 1] if spec["kind"] == "set" else [0, 1, 17, 1000]


def test_catalogue_has_the_random_configurations():
    names = {(n, r) for n, r, _ in RANDOM_CONFIGS}
    for want in [("halton", "permute-digits"), ("halton", "owen"), ("hammersley", "owen"),
                 ("latin-hypercube", "jitter"), ("stratified", "jitter"), ("cmj", "jitter"),
                 ("sobol", "owen"), ("pmj02", "digit-shift"), ("random", "none")]:
        assert want in names
    assert ("halton", "faure") not in names and ("sobol", "none") not in names


def test_batched_draws_equal_points():
    for name, rand in [("halton", "permute-digits"), ("pmj02", "owen"), ("latin-hypercube", "jitter"),
                       ("mt19937", "none"), ("zsobol", "owen")]:
        v = draw(name, rand, [0, 1, 5], [0, 2, 3], seeds=[0, 7, 123])
        for a, s in enumerate((0, 7, 123)):
            kw = dict(set_size=SET_N) if name in ("pmj02", "latin-hypercube", "zsobol") else {}
            if name == "zsobol":
                kw.update(width=64, height=64)
            p = points(name, 6, 4, randomize=rand, seed=s, pixel=(0, 0), **kw)
            np.testing.assert_array_equal(v[a], p[[0, 1, 5]][:, [0, 2, 3]])


@pytest.mark.parametrize("name,rand,mapping", RANDOM_CONFIGS)
def test_randomized_points_are_uniform_over_seeds(name, rand, mapping):
    idxs, dims = _idxs(name), _dims(name, mapping)
    seeds = np.arange(4000) if name == "pmj02" else None
    v = draw(name, rand, idxs, dims, seeds=seeds, mapping=mapping)
    for b, i in enumerate(idxs):
        for c, d in enumerate(dims):
            assert_uniform(v[:, b, c], f"{name}/{rand}/{mapping} index {i} dim {d} over seeds")


@pytest.mark.parametrize("name,rand", sorted({(n, r) for n, r, m in RANDOM_CONFIGS
                                              if m == "per-pixel" and n != "zsobol"}))
def test_randomized_points_are_uniform_over_pixels(name, rand):
    # zsobol is left out: its pixels are positions of one image-wide sequence
    # (Morton order), randomized by the seed alone, not per pixel.
    v = draw(name, rand, _idxs(name)[:2], [0, 1, 2], pixels=4096)
    for b in range(v.shape[1]):
        for c in range(v.shape[2]):
            assert_uniform(v[:, b, c], f"{name}/{rand} index {b} dim {c} over pixels")


# ---------------------------------------------------------- the issue's numbers

def test_issue_halton_permute_digits_dim2():
    # before: mean 0.514 and P(x < 0.2) = 0.2525 at index 0 (SE 0.002, 0.003)
    v = draw("halton", "permute-digits", [0, 1], [2], seeds=np.arange(20000))
    for b in range(2):
        assert_uniform(v[:, b, 0], f"halton/permute-digits dim 2 index {b}, 20000 seeds")
    for s in (0, 1, 19999):
        assert points("halton", 2, 3, randomize="permute-digits", seed=s)[1, 2] == v[s, 1, 0]


def test_issue_latin_hypercube_coincidence_is_one_fifth():
    # McKay et al. 1979: two independent uniform permutations of 5 strata put a
    # given point in the same stratum in both dimensions with probability 1/5
    # (before: 0.223).
    v = draw("latin-hypercube", "jitter", range(5), [0, 1], seeds=np.arange(20000), n=5)
    strata = np.floor(v * 5).astype(int)
    for s in range(3):
        assert sorted(strata[s, :, 0]) == list(range(5)) == sorted(strata[s, :, 1])
    same = np.mean(strata[:, :, 0] == strata[:, :, 1], axis=1)    # per seed
    se = same.std(ddof=1) / math.sqrt(same.size)
    assert abs(same.mean() - 0.2) <= 4 * se, same.mean()


def test_issue_stratified_jitter_is_per_sample():
    # before: 32 distinct x and 32 distinct y (a column shared its jitter)
    p = points("stratified", 1024, 4, seed=0)
    for d in range(4):
        assert len(np.unique(p[:, d])) == 1024
    for pair in ((0, 1), (2, 3)):
        cells = np.floor(p[:, pair[0]] * 32).astype(int) * 32 + np.floor(p[:, pair[1]] * 32).astype(int)
        assert sorted(cells.tolist()) == list(range(1024))
    # the jitters inside the strata are uniform and uncorrelated between samples
    # of one column
    frac = p[:, 0] * 32 - np.floor(p[:, 0] * 32)
    assert_uniform(frac, "stratified in-stratum offsets")
    for name in ("cmj", "latin-hypercube"):
        q = points(name, 1024, 4, seed=0)
        assert all(len(np.unique(q[:, d])) == 1024 for d in range(4)), name


def test_stratified_jitter_independent_of_the_column():
    # two samples in the same column of one pixel: their x offsets inside the
    # column are independent uniforms, so their difference is triangular.
    v = draw("stratified", "jitter", range(4), [0], seeds=np.arange(20000), n=4)   # 2 x 2 grid
    x = v[:, :, 0] * 2
    col = np.floor(x).astype(int)
    frac = x - col
    # per seed, the two samples of column 0
    a = np.array([frac[s][col[s] == 0] for s in range(frac.shape[0])])
    assert a.shape[1] == 2
    r = np.corrcoef(a[:, 0], a[:, 1])[0, 1]
    assert abs(r) <= 4 / math.sqrt(a.shape[0])
    assert np.mean(a[:, 0] == a[:, 1]) == 0


# ------------------------------------------------------- permutations: chi-square

def _observed_counts(perms_rows, b):
    index = {p: k for k, p in enumerate(permutations(range(b)))}
    c = np.zeros(len(index))
    for row in perms_rows:
        c[index[tuple(int(t) for t in row)]] += 1
    return c


@pytest.mark.parametrize("n", [2, 3, 4, 5])
def test_permutation_element_reaches_all_n_factorial_uniformly(n):
    keys = np.arange(24000, dtype=np.uint64) * np.uint64(0x9E3779B97F4A7C15)
    out = np.zeros((keys.size, n), np.int64)
    _perm_kernel(n, keys, out)
    c = _observed_counts(out, n)
    assert np.all(c > 0) and chi2_p(c) > 1e-3


@pytest.mark.parametrize("n", [7, FY_MAX_N, FY_MAX_N + 1, 100, RS_MAX_N + 5])
def test_permutation_element_pairs_uniform(n):
    # (pi(0), pi(1)) uniform over the n (n - 1) ordered pairs of distinct values
    # (binned into 10 x 10 value classes for large n); bijective for every key.
    keys = np.arange(20000, dtype=np.uint64) * np.uint64(0xD1B54A32D192ED03) + np.uint64(7)
    out = np.zeros((keys.size, 2 if n > 200 else n), np.int64)
    _perm_kernel(n, keys, out)
    if n <= 200:
        assert all(len(set(r)) == n for r in out[:200])
    if n <= 40:
        c = np.zeros((n, n))
        np.add.at(c, (out[:, 0], out[:, 1]), 1)
        assert np.all(np.diag(c) == 0)
        assert chi2_p(c[~np.eye(n, dtype=bool)]) > 1e-3
    else:
        # value classes of (near) equal size; the diagonal classes lose the n/10 pairs y = x
        cls = out[:, :2] * 10 // n
        c = np.zeros((10, 10))
        np.add.at(c, (cls[:, 0], cls[:, 1]), 1)
        sizes = np.bincount(np.arange(n) * 10 // n, minlength=10)
        want = np.outer(sizes, sizes) - np.diag(sizes)
        want = want / want.sum() * keys.size
        assert stats.chisquare(c.ravel(), want.ravel()).pvalue > 1e-3
        for col in (0, 1):
            marg = np.bincount(cls[:, col], minlength=10)
            assert stats.chisquare(marg, sizes / n * keys.size).pvalue > 1e-3
    if n > 200:
        m = np.zeros((3, n), np.int64)
        _perm_kernel(n, keys[:3], m)
        assert all(len(set(r)) == n for r in m)


@pytest.mark.parametrize("name,rand,dim,b", [
    ("halton", "permute-digits", 1, 3), ("halton", "permute-digits", 2, 5),
    ("halton", "owen", 1, 3), ("halton", "owen", 2, 5),
    ("hammersley", "permute-digits", 3, 5), ("hammersley", "owen", 2, 3)])
def test_digit_permutations_reach_all_b_factorial_uniformly(name, rand, dim, b):
    # The first digit of points 0 .. b-1 is pi_0(0 .. b-1); the second digit of
    # points 0, b, 2b, ... is the permutation of digit position 1 (of node 0
    # for owen).  Before: 40 of the 120 permutations of 5.
    kw = dict(n=b * b) if name == "hammersley" else {}
    v = draw(name, rand, range(0, b * b), [dim], seeds=np.arange(12000), **kw)[:, :, 0]
    first = digit(v[:, :b], b, 0)
    second = digit(v[:, ::b], b, 1)
    for obs in (first, second):
        c = _observed_counts(obs, b)
        assert np.all(c > 0) and chi2_p(c) > 1e-3, (name, rand, b)


@pytest.mark.parametrize("rand", ["permute-digits", "owen"])
def test_base7_and_base37_digit_pairs_uniform(rand):
    for dim, b in ((3, 7), (11, 37)):
        v = draw("halton", rand, [0, 1, 2, b], [dim], seeds=np.arange(12000))[:, :, 0]
        d0 = digit(v, b, 0)
        if b <= 7:
            c = np.zeros((b, b))
            np.add.at(c, (d0[:, 0], d0[:, 1]), 1)      # (pi(0), pi(1))
            assert np.all(np.diag(c) == 0) and chi2_p(c[~np.eye(b, dtype=bool)]) > 1e-3
        # pi(2) alone (b = 37: peeled Rao–Sandelius, element 2)
        assert chi2_p(np.bincount(d0[:, 2], minlength=b)) > 1e-3
        # the digits above the leading one: pi_k(0), uniform for k = 1, 2
        for k in (1, 2):
            assert chi2_p(np.bincount(digit(v[:, 0], b, k), minlength=b)) > 1e-3


def test_latin_stratified_and_cmj_strata_permutations_uniform():
    seeds = np.arange(14400)
    v = draw("latin-hypercube", "jitter", range(5), [0, 3], seeds=seeds, n=5)
    for c in range(2):
        obs = np.floor(v[:, :, c] * 5).astype(int)
        cnt = _observed_counts(obs, 5)
        assert np.all(cnt > 0) and chi2_p(cnt) > 1e-3
    for name in ("stratified", "cmj"):
        v = draw(name, "jitter", range(6), [0, 1], seeds=seeds, n=6)     # a 2 x 3 grid
        cell = np.floor(v[:, :, 1] * 3).astype(int) * 2 + np.floor(v[:, :, 0] * 2).astype(int)
        cnt = _observed_counts(cell, 6)                                  # 720 permutations
        assert np.all(cnt > 0) and chi2_p(cnt) > 1e-3, name


# --------------------------------------------------------------- independence

def _joint_uniform(a, b, na, nb, what):
    c = np.zeros((na, nb))
    np.add.at(c, (a, b), 1)
    assert chi2_p(c) > 1e-3, what


@pytest.mark.parametrize("rand", ["permute-digits", "owen"])
def test_halton_independence_across_digits_dims_pixels_seeds(rand):
    s = np.arange(12000)
    v = draw("halton", rand, [0, 1], [1, 2], seeds=s)
    # digit positions: point 0 (every digit 0) in base 5: (pi_0(0), pi_1(0), pi_2(0))
    x = v[:, 0, 1]
    _joint_uniform(digit(x, 5, 0), digit(x, 5, 1), 5, 5, "digits 0, 1")
    _joint_uniform(digit(x, 5, 1), digit(x, 5, 2), 5, 5, "digits 1, 2")
    # dimensions: base 3 and base 5 first digits of point 1
    _joint_uniform(digit(v[:, 1, 0], 3, 0), digit(v[:, 1, 1], 5, 0), 3, 5, "dims 1, 2")
    # seeds: seed 2k against seed 2k + 1
    _joint_uniform(digit(x[0::2], 5, 0), digit(x[1::2], 5, 0), 5, 5, "seeds")
    # pixels: pixel p against pixel p + 1 (seed 0)
    w = draw("halton", rand, [1], [2], pixels=4096)[:, 0, 0]
    _joint_uniform(digit(w[0::2], 5, 0), digit(w[1::2], 5, 0), 5, 5, "pixels")


def test_owen_base_b_is_nested_and_permute_digits_is_not():
    # Owen's nested scramble: points sharing their first digit share the first
    # output digit and get the same node permutation for the second digit
    # (distinct values, uniform over ordered pairs); points with different
    # first digits use different, independent nodes.  Permute-digits uses one
    # permutation per position: equal second input digits give equal output.
    b = 3
    s = np.arange(12000)
    o = draw("halton", "owen", [0, 3, 1, 4], [1], seeds=s)[:, :, 0]
    p = draw("halton", "permute-digits", [0, 3, 1, 4], [1], seeds=s)[:, :, 0]
    for v in (o, p):
        assert np.all(digit(v[:, 0], b, 0) == digit(v[:, 1], b, 0))      # 0 and 3 share digit 0
        assert np.all(digit(v[:, 1], b, 1) != digit(v[:, 0], b, 1))      # one permutation: 0 -> , 1 ->
    # same node, second digits (0, 1): distinct and uniform over the 6 ordered pairs
    c = np.zeros((b, b))
    np.add.at(c, (digit(o[:, 0], b, 1), digit(o[:, 1], b, 1)), 1)
    assert chi2_p(c[~np.eye(b, dtype=bool)]) > 1e-3
    # points 0 and 1 (first digits 0, 1; second digits both 0): different nodes
    # under owen (independent: 9 equally likely pairs), the same permutation
    # under permute-digits (always equal)
    _joint_uniform(digit(o[:, 0], b, 1), digit(o[:, 2], b, 1), b, b, "owen nodes 0 and 1")
    assert np.all(digit(p[:, 0], b, 1) == digit(p[:, 2], b, 1))
    assert np.all(digit(p[:, 1], b, 1) == digit(p[:, 3], b, 1))


def test_bounded_draws_are_exact_in_integer_arithmetic():
    # The draws of a Fisher–Yates block are the mixed-radix digits of
    # floor(u * P / 2^64) (Python integers as the reference), and a word is
    # accepted iff (u * P) mod 2^64 >= 2^64 mod P (Lemire 2019), the condition
    # under which every value of floor(u * P / 2^64) has exactly floor(2^64 / P)
    # accepted words.
    from tracer.sampling.hashing import accepts, mul_split
    rng = np.random.default_rng(9)
    for _ in range(300):
        ranges = [int(r) for r in rng.integers(2, 40, size=int(rng.integers(1, 10)))]
        p = math.prod(ranges)
        u = int(rng.integers(0, 2 ** 63)) * 2 + int(rng.integers(0, 2))
        w, digits = np.uint64(u), []
        for r in ranges:
            d, w = mul_split(w, np.uint64(r))
            w = np.uint64(w)
            digits.append(int(d))
        value = 0
        for d, r in zip(digits, ranges):
            assert 0 <= d < r
            value = value * r + d
        assert value == (u * p) >> 64 and int(w) == (u * p) % 2 ** 64
        assert bool(accepts(np.uint64(u), np.uint64(p))) == ((u * p) % 2 ** 64 >= 2 ** 64 % p)
    # a range whose rejection region is large: 2^63 + 1 rejects low words below 2^63 - 1
    p = 2 ** 63 + 1
    for u in (0, 1, 2 ** 62, 2 ** 64 - 1, 12345678901234567):
        assert bool(accepts(np.uint64(u), np.uint64(p))) == ((u * p) % 2 ** 64 >= 2 ** 64 % p)
