"""Net, stratification and Latin properties; unbiasedness of randomized QMC."""
import numpy as np
import pytest

from tracer.sampling import make_context, points
from tracer.sampling.points import _fill_values as _fill


def _is_net(p, m, base=2):
    """Every elementary box b^-a × b^-(m-a) holds exactly one of the b^m points."""
    n = base ** m
    assert p.shape[0] == n
    for a in range(m + 1):
        cx = np.floor(p[:, 0] * base ** a).astype(np.int64)
        cy = np.floor(p[:, 1] * base ** (m - a)).astype(np.int64)
        if len(np.unique(cx * base ** (m - a) + cy)) != n:
            return False
    return True


@pytest.mark.parametrize("rand", ["none", "owen", "owen-exact", "digit-shift"])
def test_sobol_first_2m_points_are_nets(rand):
    p = points("sobol", 4096, 2, randomize=rand, seed=11)
    for m in range(2, 13):
        assert _is_net(p[: 2 ** m], m)
    # aligned blocks too
    assert _is_net(p[1024:2048], 10)
    assert _is_net(points("sobol", 1024, 2, randomize=rand, seed=2, start=5 * 1024), 10)


def test_cranley_patterson_sobol_is_not_a_net_but_unscrambled_is():
    # CP shifts are not digital: they break the elementary-interval property
    assert not _is_net(points("sobol", 256, 2, randomize="cranley-patterson", seed=1), 8)


def test_pmj02_every_power_of_two_prefix_is_a_net():
    for seed in (0, 1):
        for pair in ((0, 1), (2, 3), (6, 7)):
            p = points("pmj02", 4096, 8, seed=seed, randomize="digit-shift", pixel=(3, 1))[:, pair]
            for m in range(1, 13):
                assert _is_net(p[: 2 ** m], m), (seed, pair, m)
    p = points("pmj02", 1024, 2, randomize="owen", seed=4)
    assert all(_is_net(p[: 2 ** m], m) for m in range(1, 11))


def test_padded_and_zsobol_pairs_are_nets():
    p = points("padded", 1024, 6, seed=3, pixel=(1, 2))
    for pair in ((0, 1), (2, 3), (4, 5)):
        for m in (4, 7, 10):
            assert _is_net(p[: 2 ** m][:, pair], m)
    # pairs are decorrelated
    assert abs(np.corrcoef(p[:, 0], p[:, 2])[0, 1]) < 0.15
    z = points("zsobol", 256, 4, pixel=(5, 9), width=32, height=32, set_size=256)
    assert _is_net(z[:, :2], 8) and _is_net(z[:, 2:], 8)


def test_hammersley_is_a_net_for_powers_of_two():
    for rand in ("none", "owen", "digit-shift", "permute-digits"):
        assert _is_net(points("hammersley", 1024, 2, randomize=rand, seed=7), 10)


def _cells(x, k):
    return np.floor(x * k).astype(np.int64)


@pytest.mark.parametrize("n", [16, 32, 36, 64])
def test_stratified_one_point_per_stratum_every_pair(n):
    from tracer.sampling.stratified import most_square_factors
    kx, ky = most_square_factors(n)
    p = points("stratified", n, 6, seed=2, pixel=(4, 4))
    for a, b in ((0, 1), (2, 3), (4, 5)):
        assert len(np.unique(_cells(p[:, a], kx) * ky + _cells(p[:, b], ky))) == n
    # pairs are shuffled independently
    assert not np.array_equal(p[:, 0], p[:, 2])


@pytest.mark.parametrize("n", [16, 24, 64, 100])
def test_cmj_strata_and_latin_property(n):
    from tracer.sampling.stratified import most_square_factors
    m, k = most_square_factors(n)
    for rand in ("jitter", "none"):
        p = points("cmj", n, 4, seed=3, randomize=rand)
        for a, b in ((0, 1), (2, 3)):
            assert len(np.unique(_cells(p[:, a], m) * k + _cells(p[:, b], k))) == n
            assert sorted(_cells(p[:, a], n).tolist()) == list(range(n))
            assert sorted(_cells(p[:, b], n).tolist()) == list(range(n))


def test_latin_hypercube_latin_property():
    p = points("latin-hypercube", 100, 10, seed=1)
    for d in range(10):
        assert sorted(_cells(p[:, d], 100).tolist()) == list(range(100))


# ---------------------------------------------------------------------------
# Unbiasedness: over R = 1000 randomizations the mean of the estimates of a
# known integral lies within 4 standard errors of the true value.
R = 1000
DIMS = 4
TRUE = (np.e - 1) ** DIMS          # integral of exp(x1 + ... + x4) over [0,1]^4

RANDOMIZED = [
    ("random", "none"), ("xorshift", "none"), ("mt19937", "none"), ("rand15", "none"),
    ("sobol", "cranley-patterson"), ("sobol", "digit-shift"), ("sobol", "permute-digits"),
    ("sobol", "owen"), ("sobol", "owen-exact"),
    ("halton", "cranley-patterson"), ("halton", "digit-shift"), ("halton", "permute-digits"),
    ("halton", "owen"),
    ("hammersley", "cranley-patterson"), ("hammersley", "digit-shift"),
    ("hammersley", "permute-digits"), ("hammersley", "owen"),
    ("stratified", "jitter"), ("stratified", "cranley-patterson"),
    ("latin-hypercube", "jitter"), ("latin-hypercube", "cranley-patterson"),
    ("cmj", "jitter"), ("cmj", "cranley-patterson"),
    ("lattice", "cranley-patterson"),
    ("pmj02", "digit-shift"), ("pmj02", "owen"), ("pmj02", "cranley-patterson"),
    ("padded", "owen"), ("padded", "digit-shift"),
]


@pytest.mark.parametrize("sampler,rand", RANDOMIZED, ids=lambda v: str(v))
def test_randomized_qmc_is_unbiased(sampler, rand):
    n = 64
    ctx = make_context(sampler, rand, n=n, seed=12345)
    est = np.empty(R)
    out = np.empty((n, DIMS))
    for r in range(R):   # each pixel is an independent randomization
        _fill(ctx.ip, ctx.tu, ctx.tf, np.int64(r), np.int64(7), np.uint64(0), out)
        est[r] = np.exp(out.sum(axis=1)).mean()
    se = est.std(ddof=1) / np.sqrt(R)
    assert abs(est.mean() - TRUE) <= 4 * se + 1e-12, (est.mean(), TRUE, se)
    assert se > 0          # the randomization actually randomizes


def test_unscrambled_sobol_is_deterministic_and_randomizations_differ_by_seed():
    a = points("sobol", 64, 3, randomize="owen", seed=1)
    b = points("sobol", 64, 3, randomize="owen", seed=2)
    assert not np.array_equal(a, b)
    np.testing.assert_array_equal(a, points("sobol", 64, 3, randomize="owen", seed=1))
    np.testing.assert_array_equal(points("sobol", 64, 3, randomize="none", seed=1),
                                  points("sobol", 64, 3, randomize="none", seed=2))
