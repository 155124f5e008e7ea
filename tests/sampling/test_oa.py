"""Orthogonal array samplers oa-bose and oa-bush (issue 11 item 1).

Checked against definitions, not against the code: the finite-field tables
against the ``galois`` package, the unrandomized arrays against Bose's and
Bush's formulas evaluated here with plain integers mod p, the strength (every
t columns hold each t-tuple of levels exactly lambda = n / q^t times) and the
Latin property by exact counting, uniformity within standard errors.
"""
import itertools

import numpy as np
import pytest

from tracer.sampling.catalogue import RANDOMIZATION_IDS
from tracer.sampling.context import IP_N, IP_RANDOMIZE, IP_SEED
from tracer.sampling.orthogonal_arrays import gf_tables, primitive_polynomial, prime_power
from tracer.sampling.tables import BuildConfig, TableWriter
STRATIFYING = ("none", "jitter", "multi-jitter", "correlated-multi-jitter")
LATIN = ("multi-jitter", "correlated-multi-jitter")


def sampler_module(name):
    """The sampler's module, imported when a test runs (as the other sampler tests do)."""
    import importlib
    return importlib.import_module("tracer.sampling.samplers." + name.replace("-", "_"))


def context(name, n, randomize, **options):
    mod = sampler_module(name)
    cfg = BuildConfig(name=name, randomize=randomize, rand_id=RANDOMIZATION_IDS[randomize], mapping="per-pixel",
                      seed=0, n=n, width=1, height=1, options=dict(options))
    tw = TableWriter()
    tw.ip[IP_SEED] = 0
    tw.ip[IP_N] = n
    tw.ip[IP_RANDOMIZE] = cfg.rand_id
    mod.build(cfg, tw)
    assert not cfg.options, f"options left over: {cfg.options}"
    return mod, tw.arrays()


def points(name, n, dims, randomize, key=0x1234567, d0=0, **options):
    """n x dims points (dimensions d0 .. d0 + dims - 1) through the module's block()."""
    mod, (ip, tu, tf) = context(name, n, randomize, **options)
    out = np.empty((n, dims))
    for i in range(n):
        mod.block(ip, tu, tf, 0, 0, np.uint64(i), d0, dims, np.uint64(key), out[i])
    return out


def counts_equal(levels, cols, q, lam):
    """True iff the columns ``cols`` of the integer array ``levels`` hold every
    tuple of q levels exactly lam times."""
    code = np.zeros(levels.shape[0], dtype=np.int64)
    for c in cols:
        code = code * q + levels[:, c]
    return np.array_equal(np.bincount(code, minlength=q ** len(cols)), np.full(q ** len(cols), lam))


def is_latin(x):
    n = x.shape[0]
    return np.array_equal(np.sort(np.floor(x * n).astype(np.int64)), np.arange(n))


# ---------------------------------------------------------------------------
# Finite fields: our exp/log tables against galois

@pytest.mark.parametrize("p,k", [(2, 2), (2, 3), (2, 4), (3, 2), (5, 2), (3, 3), (7, 2)])
def test_field_tables_match_galois(p, k):
    galois = pytest.importorskip("galois")
    f, _ = primitive_polynomial(p, k)
    poly = galois.Poly([1] + f[::-1], field=galois.GF(p, compile="python-calculate"))   # highest degree first
    assert poly.is_primitive()
    field = galois.GF(p ** k, irreducible_poly=poly, compile="python-calculate")
    exp, log = gf_tables(p, k)
    q = p ** k
    a, b = np.meshgrid(np.arange(1, q), np.arange(1, q))
    ours = exp[log[a] + log[b]]
    theirs = np.asarray(field(a) * field(b)).astype(np.int64)
    assert np.array_equal(ours, theirs)
    assert np.array_equal(np.sort(exp[:q - 1]), np.arange(1, q))  # x generates GF(q)*


def test_prime_power():
    assert prime_power(64) == (2, 6) and prime_power(49) == (7, 2) and prime_power(13) == (13, 1)
    assert prime_power(12) is None and prime_power(1) is None and prime_power(36) is None


# ---------------------------------------------------------------------------
# The unrandomized arrays are the textbook ones (prime q: plain mod-p integers)

@pytest.mark.parametrize("p", [3, 5])
def test_bose_none_is_bose_array(p):
    x = points("oa-bose", p * p, p + 1, "none")
    i = np.arange(p * p)
    a0, a1 = i // p, i % p
    cols = [a0, a1] + [(a0 + (j - 1) * a1) % p for j in range(2, p + 1)]
    want = (np.stack(cols, axis=1) + 0.5) / p
    assert np.array_equal(x, want)
    assert np.array_equal(points("oa-bose", p * p, p + 1, "none", key=99), want)    # no randomization


@pytest.mark.parametrize("p,t", [(3, 3), (5, 3), (3, 4)])
def test_bush_none_is_bush_array(p, t):
    n = p ** t
    x = points("oa-bush", n, p + 1, "none", strength=t)
    digits = np.stack([(np.arange(n) // p ** r) % p for r in range(t)], axis=1)     # c_0 .. c_{t-1}
    cols = [sum(digits[:, r] * e ** r for r in range(t)) % p for e in range(p)] + [digits[:, t - 1]]
    want = (np.stack(cols, axis=1) + 0.5) / p
    assert np.array_equal(x, want)


# ---------------------------------------------------------------------------
# Strength: every t columns contain each t-tuple of levels exactly lambda times

@pytest.mark.parametrize("q", [2, 3, 4, 5, 7, 8, 9])
@pytest.mark.parametrize("randomize", STRATIFYING)
def test_bose_strength_2(q, randomize):
    n = q * q
    x = points("oa-bose", n, 2 * (q + 1), randomize)          # two groups: the array and its padding copy
    levels = np.floor(x * q).astype(np.int64)
    for g in range(2):
        for a, b in itertools.combinations(range(g * (q + 1), (g + 1) * (q + 1)), 2):
            assert counts_equal(levels, (a, b), q, 1), (a, b)
        for d in range(g * (q + 1), (g + 1) * (q + 1)):
            assert counts_equal(levels, (d,), q, q)
    if q >= 3:
        # strength 3 does not hold (the counting above can fail)
        assert not all(counts_equal(levels, c, q, 1) for c in itertools.combinations(range(q + 1), 3))


@pytest.mark.parametrize("q,t", [(2, 3), (3, 3), (4, 3), (5, 3), (3, 4), (4, 2), (2, 2)])
@pytest.mark.parametrize("randomize", STRATIFYING)
def test_bush_strength_t(q, t, randomize):
    n = q ** t
    x = points("oa-bush", n, q + 1, randomize, strength=t)
    levels = np.floor(x * q).astype(np.int64)
    for cols in itertools.combinations(range(q + 1), t):
        assert counts_equal(levels, cols, q, 1), cols
    # lower-dimensional projections: index lambda = n / q^t' > 1
    for cols in itertools.combinations(range(q + 1), t - 1):
        assert counts_equal(levels, cols, q, q), cols


def test_bush_padding_group_is_an_array_too():
    q, t = 3, 3
    x = points("oa-bush", q ** t, q + 1, "jitter", d0=2 * (q + 1))    # third group
    levels = np.floor(x * q).astype(np.int64)
    for cols in itertools.combinations(range(q + 1), t):
        assert counts_equal(levels, cols, q, 1)


# ---------------------------------------------------------------------------
# Multi-jittered offsets are Latin in every dimension; jittered ones are not

@pytest.mark.parametrize("name,n,opts", [("oa-bose", 16, {}), ("oa-bose", 49, {}), ("oa-bose", 81, {}),
                                         ("oa-bush", 27, {}), ("oa-bush", 64, {}), ("oa-bush", 125, {}),
                                         ("oa-bush", 81, {"strength": 4})])
@pytest.mark.parametrize("randomize", LATIN)
def test_multi_jitter_latin(name, n, opts, randomize):
    q = round(n ** (1 / opts.get("strength", 2 if name == "oa-bose" else 3)))
    x = points(name, n, 2 * (q + 1), randomize, **opts)
    for d in range(x.shape[1]):
        assert is_latin(x[:, d]), d


def test_jitter_is_not_latin():
    x = points("oa-bose", 49, 8, "jitter")
    assert not all(is_latin(x[:, d]) for d in range(8))


def test_correlated_multi_jitter_shares_the_substratum_permutation():
    # CMJ: the sub-stratum of a point is tau_j(B) with one tau_j per dimension, so two points with the
    # same partner level B have the same sub-stratum; with MJ (tau per stratum) they generally do not.
    q = 7
    for randomize, same in (("correlated-multi-jitter", True), ("multi-jitter", False)):
        x = points("oa-bose", q * q, 2, randomize)
        sub = np.floor(x[:, 0] * q * q).astype(np.int64) % q
        b = np.floor(x[:, 1] * q).astype(np.int64)                # partner column 1, relabelled levels
        consistent = all(len(set(sub[b == v])) == 1 for v in range(q))
        assert consistent == same, randomize


def test_cranley_patterson_is_a_shifted_centred_array():
    q = 5
    x = points("oa-bose", q * q, q + 1, "cranley-patterson")
    for d in range(q + 1):
        vals, cnt = np.unique(x[:, d], return_counts=True)
        assert len(vals) == q and np.all(cnt == q)
        gaps = np.diff(np.concatenate([vals, [vals[0] + 1.0]]))
        assert np.allclose(gaps, 1.0 / q, atol=1e-12)


# ---------------------------------------------------------------------------
# Range, determinism, uniformity

@pytest.mark.parametrize("name,n", [("oa-bose", 64), ("oa-bose", 121), ("oa-bush", 8), ("oa-bush", 343)])
@pytest.mark.parametrize("randomize", ("jitter", "multi-jitter", "correlated-multi-jitter", "cranley-patterson",
                                       "none"))
def test_values_in_unit_interval_float32(name, n, randomize):
    for key in (0, 1, 0xFFFFFFFFFFFFFFFF):
        x = points(name, n, 5, randomize, key=key)
        assert np.all(x >= 0.0) and np.all(x < 1.0)
        assert np.all(x.astype(np.float32) < np.float32(1.0))


@pytest.mark.parametrize("name", ["oa-bose", "oa-bush"])
def test_deterministic_and_value_equals_block(name):
    n = 25 if name == "oa-bose" else 27
    mod, (ip, tu, tf) = context(name, n, "multi-jitter")
    a = points(name, n, 9, "multi-jitter", key=77)
    b = np.array([[mod.value(ip, tu, tf, 3, 4, np.uint64(i), d, np.uint64(77)) for d in range(9)]
                  for i in range(n)])
    assert np.array_equal(a, b)
    assert np.array_equal(a, points(name, n, 9, "multi-jitter", key=77))
    c = points(name, n, 9, "multi-jitter", key=78)
    assert not np.array_equal(a, c)
    # a different key is a different randomization of the same array, not a shifted copy
    assert np.mean(a == c) < 0.01


@pytest.mark.parametrize("name,n", [("oa-bose", 25), ("oa-bush", 27)])
@pytest.mark.parametrize("randomize", ("jitter", "multi-jitter"))
def test_uniform_over_keys(name, n, randomize):
    """Each coordinate of a fixed sample index is uniform over keys: mean 1/2 and
    variance 1/12 within 4 standard errors, and every tenth of [0, 1) within 4 SE."""
    keys = 2000
    x = np.stack([points(name, n, 6, randomize, key=k)[[0, n // 2, n - 1]] for k in range(keys)])
    for v in x.reshape(keys, -1).T:
        se = np.sqrt(1.0 / 12.0 / keys)
        assert abs(v.mean() - 0.5) < 4 * se
        # Var(x) = 1/12; Var((x - 1/2)^2) = 1/180 for x uniform
        assert abs(np.mean((v - 0.5) ** 2) - 1.0 / 12.0) < 4 * np.sqrt(1.0 / 180.0 / keys)
        h = np.bincount(np.floor(v * 10).astype(np.int64), minlength=10) / keys
        assert np.all(np.abs(h - 0.1) < 4 * np.sqrt(0.09 / keys))


def test_estimate_is_unbiased():
    """Mean over keys of the set's estimate of f(x, y) = x y^2 (exact 1/6), within 4 SE."""
    est = []
    for k in range(400):
        x = points("oa-bose", 16, 2, "jitter", key=k, d0=2)
        est.append(np.mean(x[:, 0] * x[:, 1] ** 2))
    est = np.array(est)
    assert abs(est.mean() - 1 / 6) < 4 * est.std(ddof=1) / np.sqrt(len(est))


# ---------------------------------------------------------------------------
# Bad sizes and options: one clear line

@pytest.mark.parametrize("n,match", [(10, r"n = 10; nearest: 9 or 16"), (36, r"n = 36; nearest: 25 or 49"),
                                     (1, r"n = 1")])
def test_bose_bad_n(n, match):
    with pytest.raises(ValueError, match=match):
        context("oa-bose", n, "jitter")


def test_bush_bad_n_and_strength():
    with pytest.raises(ValueError, match=r"needs n = q\^3 or q\^2 .* got n = 10; nearest cubes: 8 or 27; "
                                         r"squares: 9 or 16"):
        context("oa-bush", 10, "jitter")
    with pytest.raises(ValueError, match=r"strength 3 needs n = q\^3 .* got n = 16; nearest: 8 or 27"):
        context("oa-bush", 16, "jitter", strength=3)
    with pytest.raises(ValueError, match=r"got n = 3125; .*\(or strength=5: n = 5\^5\)"):
        context("oa-bush", 3125, "jitter")
    with pytest.raises(ValueError, match=r"needs q >= 3 levels"):
        context("oa-bush", 16, "jitter", strength=4)
    with pytest.raises(ValueError, match=r"strength must be an integer >= 2, got 1"):
        context("oa-bush", 27, "jitter", strength=1)
    with pytest.raises(ValueError, match=r"strength must be an integer >= 2, got 'x'"):
        context("oa-bush", 27, "jitter", strength="x")


@pytest.mark.parametrize("n,q,t", [(8, 2, 3), (16, 4, 2), (64, 4, 3), (25, 5, 2), (27, 3, 3)])
def test_bush_default_strength(n, q, t):
    """Strength 3 where n is a cube q^3, else 2: q levels, and every t columns hold each
    t-tuple of levels exactly once."""
    mod, (ip, _tu, _tf) = context("oa-bush", n, "jitter")
    from tracer.sampling.context import IP_A, IP_D
    assert (ip[IP_A], ip[IP_D]) == (q, t)
    levels = np.floor(points("oa-bush", n, q + 1, "jitter") * q).astype(np.int64)
    for cols in itertools.combinations(range(q + 1), t):
        assert counts_equal(levels, cols, q, 1)


# ---------------------------------------------------------------------------
# Through the public API: points(), samplers() and a render

def test_catalogue_rows():
    import tracer
    rows = {r["name"]: r for r in tracer.samplers()}
    assert rows["oa-bose"]["sid"] == 14 and rows["oa-bush"]["sid"] == 15
    for name in ("oa-bose", "oa-bush"):
        assert set(rows[name]["randomizations"]) == {"none", "jitter", "multi-jitter", "correlated-multi-jitter",
                                                     "cranley-patterson"}
        assert rows[name]["is_set"]
    assert rows["oa-bush"]["options"] == ["strength"]


@pytest.mark.parametrize("name,n,t,opts", [("oa-bose", 64, 2, {}), ("oa-bush", 64, 3, {}),
                                           ("oa-bush", 81, 4, {"strength": 4})])
@pytest.mark.parametrize("randomize", [None, "multi-jitter", "jitter"])
def test_points_api_strength_and_latin(name, n, t, opts, randomize):
    from tracer.sampling import points
    q = round(n ** (1 / t))
    for seed, pixel in ((0, (0, 0)), (5, (3, 2))):
        x = points(name, n, q + 1, seed=seed, randomize=randomize, pixel=pixel, width=4, height=4, **opts)
        levels = np.floor(x * q).astype(np.int64)
        for cols in itertools.combinations(range(q + 1), t):
            assert counts_equal(levels, cols, q, 1), cols
        latin = [is_latin(x[:, d]) for d in range(q + 1)]
        assert all(latin) if randomize != "jitter" else not all(latin)
        assert np.all(x.astype(np.float32) < 1.0)
    a = points(name, n, 3, seed=1, randomize=randomize, **opts)
    assert np.array_equal(a, points(name, n, 3, seed=1, randomize=randomize, **opts))
    assert not np.array_equal(a, points(name, n, 3, seed=2, randomize=randomize, **opts))


def test_points_api_bad_n():
    from tracer.sampling import points
    with pytest.raises(ValueError, match="oa-bose needs n = q\\^2 .* got n = 10"):
        points("oa-bose", 10, 2)
    with pytest.raises(ValueError, match="unknown option"):
        points("oa-bose", 16, 2, strength=3)


@pytest.mark.parametrize("name", ["oa-bose", "oa-bush"])
def test_render_small_emitter_matches_analytic_irradiance(name):
    """Irradiance from a small square light (nee, one bounce) at 64 spp: the
    image mean within 4 standard errors of the closed form (pixels independent:
    one key per pixel)."""
    import math

    import tracer
    from tracer_scenes import rectangle_irradiance, small_light_scene
    half, h, le, albedo = 0.05, 1.0, 100.0, 0.5
    expected = albedo / math.pi * le * 4 * rectangle_irradiance(half, half, h)
    r = tracer.render(small_light_scene(half, h, le, albedo, size=8), sampler=name, spp=64, seed=5,
                      integrator="nee", max_depth=1, rr_start_depth=0)
    v = r.image[..., 0].astype(np.float64).ravel()
    m, se = v.mean(), v.std(ddof=1) / math.sqrt(v.size)
    assert se > 0 and r.nonfinite == 0
    assert abs(m - expected) < 4 * se + 1e-5 * expected, (m, se, expected)
