"""faure-sequence: generator matrices, exact values against the definition,
(0, m, s)-nets for every prefix of lambda * b^m points (all digit randomizations),
the Owen tree structure, uniformity, unbiasedness and option errors.

Independent sources: the closed form P^j[r, k] = binom(k, r) j^(k-r) (Faure 1982;
Niederreiter 1992 §4.2) evaluated with Python integers, and counting points per
elementary interval with exact integer digits."""
import itertools
from math import comb

import re

import numpy as np
import pytest

from tracer.sampling.catalogue import RANDOMIZATION_IDS
from tracer.sampling.context import IP_MAX_DIMS, IP_N, IP_RANDOMIZE, IP_SEED
from tracer.sampling.samplers import faure_sequence as mod
from tracer.sampling.tables import BuildConfig, TableWriter


NET_RANDOMIZATIONS = ("none", "owen", "permute-digits", "digit-shift", "faure")


def _context(rand="none", seed=0, **options):
    cfg = BuildConfig(name="faure-sequence", randomize=rand, rand_id=RANDOMIZATION_IDS[rand],
                      mapping="per-pixel", seed=seed, n=0, width=1, height=1, options=dict(options))
    tw = TableWriter()
    tw.ip[IP_SEED] = seed
    tw.ip[IP_N] = 0
    tw.ip[IP_RANDOMIZE] = cfg.rand_id
    tw.ip[IP_MAX_DIMS] = mod.INFO.max_dims
    mod.build(cfg, tw)
    assert not cfg.options, "build left options unused"
    return tw.arrays()


def _values(ctx, indices, dims, key):
    ip, tu, tf = ctx
    return np.array([[mod.value(ip, tu, tf, 0, 0, np.uint64(i), d, np.uint64(key)) for d in range(dims)]
                     for i in indices])


def _exact_digits(x, b):
    """The integers R with x = R / b^K rounded once (b^K <= 2^53 < 2 * b^K for
    b > 2, b^K = 2^53 for b = 2): exact digits of every value."""
    k = 0
    while b ** (k + 1) <= 1 << 53:
        k += 1
    big = b ** k
    out = np.empty(x.shape, dtype=np.int64)
    for pos, v in np.ndenumerate(x):
        p, q = float(v).as_integer_ratio()
        out[pos] = (2 * p * big + q) // (2 * q)      # round(p * big / q), exact
    return out, k


def _definition(i, j, b, k_out):
    """R = sum_{r < K} y_r b^(K-1-r), y_r = sum_{k >= r} binom(k, r) j^(k-r) a_k mod b."""
    a = []
    while i:
        i, d = divmod(i, b)
        a.append(d)
    r_int = 0
    for r in range(k_out):
        y = sum(comb(k, r) * pow(j, k - r) * a[k] for k in range(r, len(a))) % b
        r_int = r_int * b + y
    return r_int


def _compositions(m, s):
    """All (k_1, ..., k_s) >= 0 with sum m."""
    for cuts in itertools.combinations(range(m + s - 1), s - 1):
        parts, prev = [], -1
        for c in cuts + (m + s - 1,):
            parts.append(c - prev - 1)
            prev = c
        yield tuple(parts)


def _net_counts_ok(digits, k_out, b, m, lam):
    """Every elementary interval of volume b^-m holds exactly lam of the points
    (digits: exact integer digits R, value = R / b^K)."""
    n, s = digits.shape
    assert n == lam * b ** m
    for shape in _compositions(m, s):
        cell = np.zeros(n, dtype=np.int64)
        for j, kj in enumerate(shape):
            cell = cell * b ** kj + digits[:, j] // b ** (k_out - kj)
        counts = np.bincount(cell, minlength=b ** m)
        if counts.min() != lam or counts.max() != lam:
            return False
    return True


@pytest.mark.parametrize("b", [2, 3, 5, 7, 11])
def test_generator_matrices_are_pascal_powers_closed_form(b):
    size = 12
    mats = mod.generator_matrices(b, b, size)
    for j in range(b):
        want = np.array([[comb(k, r) * pow(j, k - r) % b if k >= r else 0 for k in range(size)]
                         for r in range(size)])
        assert np.array_equal(mats[j], want), j
    # P^b[r, k] = binom(k, r) b^(k-r) = I mod b: a (b+1)-th coordinate would repeat coordinate 0
    p_b = mod.generator_matrices(b, b + 1, size)[b]
    assert np.array_equal(p_b, np.eye(size, dtype=np.int64))


@pytest.mark.parametrize("opts,b", [({"dimensions": 2}, 2), ({"dimensions": 3}, 3), ({"base": 5}, 5),
                                    ({"dimensions": 6}, 7), ({"dimensions": 12}, 13)])
def test_unrandomized_values_equal_the_definition(opts, b):
    ctx = _context("none", **opts)
    assert ctx[0][IP_MAX_DIMS] == b
    dims = min(b, 7)
    idx = list(range(b ** 3 + 5)) + [10 ** 6 + 7, 2 ** 40 + 12345, 3 ** 30 + 1]
    digits, k_out = _exact_digits(_values(ctx, idx, dims, key=12345), b)
    for row, i in enumerate(idx):
        for j in range(dims):
            assert digits[row, j] == _definition(i, j, b, k_out), (i, j)


def test_huge_indices_keep_the_leading_digits():
    # Beyond b^K output digits past K are dropped (module doc); indices up to 2^64 - 1 are valid.
    ctx = _context("none", dimensions=3)
    idx = [2 ** 64 - 1, 2 ** 63 + 5, 3 ** 40 + 2]
    digits, k_out = _exact_digits(_values(ctx, idx, 3, key=0), 3)
    for row, i in enumerate(idx):
        for j in range(3):
            assert digits[row, j] == _definition(i, j, 3, k_out)


@pytest.mark.parametrize("rand", NET_RANDOMIZATIONS)
@pytest.mark.parametrize("opts,b,m,lams", [({"dimensions": 2}, 2, 6, (1, 3)), ({"dimensions": 3}, 3, 4, (1, 2)),
                                           ({"dimensions": 4}, 5, 3, (1, 3)), ({"dimensions": 7}, 7, 2, (1, 4))])
def test_every_prefix_of_lambda_b_m_points_is_a_net(rand, opts, b, m, lams):
    ctx = _context(rand, seed=3, **opts)
    n = max(lams) * b ** m
    for key in (7, 99):
        digits, k_out = _exact_digits(_values(ctx, range(n), b, key), b)
        for lam in lams:
            assert _net_counts_ok(digits[: lam * b ** m], k_out, b, m, lam), (rand, key, lam)
        for mm in range(1, m):
            assert _net_counts_ok(digits[: b ** mm], k_out, b, mm, 1)


@pytest.mark.parametrize("rand", ["none", "owen"])
def test_later_blocks_are_nets_too(rand):
    # (0, s)-sequence: points k b^m .. (k+1) b^m - 1 are a (0, m, s)-net for every k
    ctx = _context(rand, dimensions=3)
    for k in (1, 5, 31):
        digits, k_out = _exact_digits(_values(ctx, range(k * 27, (k + 1) * 27), 3, key=5), 3)
        assert _net_counts_ok(digits, k_out, 3, 3, 1), k


def test_cranley_patterson_breaks_the_net_property():
    # the checker is not vacuous: a toroidal shift is not digital
    ctx = _context("cranley-patterson", dimensions=3)
    broken = 0
    for key in range(10):
        digits, k_out = _exact_digits(_values(ctx, range(27), 3, key), 3)
        broken += not _net_counts_ok(digits, k_out, 3, 3, 1)
    assert broken >= 8


def _first_two_digits(ctx, i, key, j, b):
    digits, k_out = _exact_digits(_values(ctx, [i], j + 1, key)[:, j:], b)
    r = int(digits[0, 0])
    return r // b ** (k_out - 1), r // b ** (k_out - 2) % b


def test_owen_scrambles_digits_by_tree_node_permute_digits_does_not():
    # Coordinate 0 (van der Corput in base 5): indices 1 and 2 differ in digit 0 and share
    # digit 1 (= 0).  permute-digits applies one permutation per digit position, so their
    # scrambled digits 1 always agree; Owen permutes digit 1 by the node of digit 0, so
    # they agree with probability 1/b.
    b, trials = 5, 400
    same = {}
    for rand in ("owen", "permute-digits"):
        ctx = _context(rand, dimensions=4)
        hits = 0
        for key in range(trials):
            d1 = _first_two_digits(ctx, 1, key, 0, b)
            d2 = _first_two_digits(ctx, 2, key, 0, b)
            assert d1[0] != d2[0]
            hits += d1[1] == d2[1]
        same[rand] = hits / trials
    assert same["permute-digits"] == 1.0
    p = 1 / b
    assert abs(same["owen"] - p) < 4 * np.sqrt(p * (1 - p) / trials)


@pytest.mark.parametrize("rand", ["owen", "permute-digits", "digit-shift"])
def test_randomized_digits_are_uniform(rand):
    # One point, many keys: its first digit in every coordinate is uniform on {0..b-1}
    # (chi-square, 4 degrees of freedom: 18.47 is the 0.999 quantile).
    b, trials = 5, 1000
    ctx = _context(rand, dimensions=5)
    vals = _values(ctx, [0], 5, key=0)      # warm-up
    counts = np.zeros((5, b))
    for key in range(trials):
        vals = _values(ctx, [17], 5, key)[0]
        for j in range(5):
            counts[j, int(vals[j] * b)] += 1
    chi2 = ((counts - trials / b) ** 2 / (trials / b)).sum(axis=1)
    assert chi2.max() < 18.47, chi2


@pytest.mark.parametrize("rand", ["owen", "permute-digits", "digit-shift", "cranley-patterson"])
def test_randomized_estimates_are_unbiased(rand):
    # f(x) = prod_j 3 x_j^2 integrates to 1 over [0,1)^4; 200 replicates of n = 125 points
    ctx = _context(rand, dimensions=4)
    reps = 200
    est = np.array([np.prod(3 * _values(ctx, range(125), 4, key) ** 2, axis=1).mean() for key in range(reps)])
    assert abs(est.mean() - 1) < 4 * est.std(ddof=1) / np.sqrt(reps) + 1e-12


def test_values_are_float32_safe_and_deterministic():
    ctx = _context("owen", dimensions=3)
    v = _values(ctx, [0, 1, 2 ** 33, 2 ** 64 - 1], 3, key=3)
    assert np.all(v >= 0) and np.all(v.astype(np.float32) < 1)
    assert np.array_equal(v, _values(ctx, [0, 1, 2 ** 33, 2 ** 64 - 1], 3, key=3))
    assert not np.array_equal(v, _values(ctx, [0, 1, 2 ** 33, 2 ** 64 - 1], 3, key=4))


@pytest.mark.parametrize("opts,b", [({}, 5), ({"dimensions": 1}, 2), ({"dimensions": 4}, 5), ({"dimensions": 5}, 5),
                                    ({"dimensions": 8}, 11), ({"base": 3}, 3), ({"dimensions": 3, "base": 7}, 7),
                                    ({"base": 1021}, 1021)])
def test_base_choice(opts, b):
    ip = _context("none", **opts)[0]
    assert ip[IP_MAX_DIMS] == b


@pytest.mark.parametrize("opts,fragment", [({"base": 9}, "base must be a prime, got 9"),
                                           ({"base": 3, "dimensions": 4}, "base=3 must be >= dimensions=4"),
                                           ({"dimensions": 0}, "option dimensions must be in [1, 1021], got 0"),
                                           ({"dimensions": 2000}, "option dimensions must be in [1, 1021], got 2000"),
                                           ({"base": 1031}, "option base must be in [2, 1021], got 1031"),
                                           ({"dimensions": 2.5}, "option dimensions must be an integer, got 2.5"),
                                           ({"base": True}, "option base must be an integer, got True")])
def test_bad_options_are_one_line_errors(opts, fragment):
    with pytest.raises(ValueError, match="faure-sequence") as err:
        _context("none", **opts)
    assert fragment in str(err.value) and "\n" not in str(err.value)


# ---------------------------------------------------------------------------
# Through the public API: points(), the renderer's kernels, a tiny render


def test_points_unrandomized_equal_the_definition_and_catalogue_row():
    import tracer
    row = {s["name"]: s for s in tracer.samplers()}["faure-sequence"]
    assert (row["sid"], row["kind"], row["default_randomization"], row["max_dims"]) == (16, "sequence", "owen", 1021)
    p = tracer.points("faure-sequence", 140, 5, randomize="none", dimensions=4, pixel=(3, 2))
    digits, k_out = _exact_digits(p, 5)
    for i in range(140):
        assert [int(v) for v in digits[i]] == [_definition(i, j, 5, k_out) for j in range(5)]


def test_points_owen_prefixes_are_nets_and_dims_beyond_the_base_are_hashed():
    import tracer
    from tracer.sampling import hashed_uniform
    p = tracer.points("faure-sequence", 250, 5, seed=4, pixel=(2, 7), base=5)
    digits, k_out = _exact_digits(p, 5)
    assert _net_counts_ok(digits, k_out, 5, 3, 2)
    q = tracer.points("faure-sequence", 8, 7, seed=4, pixel=(2, 7))      # default base 5
    assert np.array_equal(q[:, :5], p[:8])
    assert all(q[i, d] == hashed_uniform(4, 2, 7, i, d) for i in range(8) for d in (5, 6))
    with pytest.raises(ValueError, match="option base must be a prime, got 4"):
        tracer.points("faure-sequence", 4, 2, base=4)


def test_renderer_consumption_equals_points():
    from numba import njit
    from tracer.sampling import make_context, pixel_sample_index, points, sample_value

    @njit
    def render_like(ip, tu, tf, px, py, n, dims, out):
        for j in range(n):
            idx = pixel_sample_index(ip, tu, tf, px, py, j)
            for d in range(dims):
                out[j, d] = sample_value(ip, tu, tf, px, py, idx, d)

    for rand, mapping in (("owen", "per-pixel"), ("permute-digits", "per-pixel"), ("none", "per-pixel"),
                          ("owen", "global"), ("digit-shift", "global")):
        ctx = make_context("faure-sequence", rand, seed=9, width=8, height=8, dimensions=3, mapping=mapping)
        got = np.empty((16, 6))
        render_like(ctx.ip, ctx.tu, ctx.tf, 5, 3, 16, 6, got)
        want = points("faure-sequence", 16, 6, seed=9, randomize=rand, pixel=(5, 3), width=8, height=8,
                      dimensions=3, mapping=mapping)
        np.testing.assert_array_equal(got, want)


def test_tiny_render_matches_the_analytic_irradiance():
    # Every pixel is an independent randomization (per-pixel keys), so the pixel mean has a
    # standard error from the pixels; the small emitter's irradiance is a closed form.
    import math
    import tracer
    from tracer_scenes import rectangle_irradiance, small_light_scene
    half, h, le, albedo = 0.05, 1.0, 100.0, 0.5
    expected = albedo / math.pi * le * 4 * rectangle_irradiance(half, half, h)
    r = tracer.render(small_light_scene(half, h, le, albedo, size=8), sampler="faure-sequence", spp=25, seed=5,
                      integrator="nee", max_depth=1, rr_start_depth=0)
    v = r.image[..., 0].astype(np.float64).ravel()
    assert r.nonfinite == 0 and np.all(np.isfinite(v))
    assert abs(v.mean() - expected) < 4 * v.std(ddof=1) / math.sqrt(v.size) + 1e-5 * expected


@pytest.mark.parametrize("base,w,h", [(2, 5, 3), (3, 10, 9), (5, 7, 4), (7, 50, 8)])
def test_global_mapping_puts_each_sample_in_its_pixel(base, w, h):
    # Sample j of pixel (x, y) has index j b^m + l, l < b^m; the index's coordinates 0 and 1
    # (from the definition) lie in cell (x, y) of the b^ex x b^ey grid, and dimensions 0, 1
    # are the exact in-pixel offsets frac(b^ex x_0), frac(b^ey x_1).
    from tracer.sampling import make_context, pixel_sample_index, sample_value
    ctx = make_context("faure-sequence", "owen", mapping="global", width=w, height=h, seed=3, base=base)
    ex = next(e for e in range(20) if base ** e >= w)
    ey = next(e for e in range(20) if base ** e >= h)
    k_out = mod.digit_counts(base)[0]
    seen = set()
    for py in range(h):
        for px in range(w):
            for j in range(3):
                i = int(pixel_sample_index(*ctx.args, px, py, j))
                assert i // base ** (ex + ey) == j and i not in seen
                seen.add(i)
                r0, r1 = _definition(i, 0, base, k_out), _definition(i, 1, base, k_out)
                q0, q1 = base ** (k_out - ex), base ** (k_out - ey)
                assert (r0 // q0, r1 // q1) == (px, py)
                assert sample_value(*ctx.args, px, py, i, 0) == (r0 % q0) / q0
                assert sample_value(*ctx.args, px, py, i, 1) == (r1 % q1) / q1


def test_global_mapping_errors_and_render():
    import math
    import tracer
    from tracer_scenes import rectangle_irradiance, small_light_scene
    # An image wider than 65536 pixels is refused where every sampler's context is made
    # (before the global mapping's own digit-count check could run).
    with pytest.raises(ValueError, match=re.escape("width must be in [1, 65536], got 70000")):
        tracer.points("faure-sequence", 1, 2, mapping="global", width=70000, height=2)
    half, h, le, albedo = 0.05, 1.0, 100.0, 0.5
    expected = albedo / math.pi * le * 4 * rectangle_irradiance(half, half, h)
    r = tracer.render(small_light_scene(half, h, le, albedo, size=8), sampler="faure-sequence", spp=25, seed=5,
                      integrator="nee", max_depth=1, rr_start_depth=0, mapping="global")
    v = r.image[..., 0].astype(np.float64)
    assert r.nonfinite == 0 and np.all(np.isfinite(v))
    # One randomization for the whole image (pixels not independent): the per-pixel bound, which
    # the measured errors (|rel. error| <= 1.3e-5 for seeds 0-3, bound ~8e-5) meet easily.
    assert abs(v.mean() - expected) < 4 * v.std(ddof=1) / math.sqrt(v.size) + 1e-5 * expected
