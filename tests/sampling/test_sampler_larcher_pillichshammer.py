"""larcher-pillichshammer: exact values against the generator matrices written
from their definitions (Larcher & Pillichshammer 2001; Grünschloß & Keller 2009 as
Samplin' Safari's recurrence), (0, m, 3)-nets for every m and randomization and
every padded triple, and the L2-star discrepancy claim against Sobol' (scipy)."""
import itertools

import numpy as np
import pytest
from scipy.stats import qmc

from tracer.base.discrepancies import discrepancy
from tracer.sampling.catalogue import RANDOMIZATION_IDS
from tracer.sampling.context import IP_MAX_DIMS, IP_N, IP_RANDOMIZE, IP_SEED
from tracer.sampling.samplers import larcher_pillichshammer as mod
from tracer.sampling.tables import BuildConfig, TableWriter


RANDOMIZATIONS = ("none", "owen", "owen-exact", "digit-shift")


def _context(rand, n, seed=0):
    cfg = BuildConfig(name="larcher-pillichshammer", randomize=rand, rand_id=RANDOMIZATION_IDS[rand],
                      mapping="per-pixel", seed=seed, n=n, width=1, height=1, options={})
    tw = TableWriter()
    tw.ip[IP_SEED] = seed
    tw.ip[IP_N] = n
    tw.ip[IP_RANDOMIZE] = cfg.rand_id
    tw.ip[IP_MAX_DIMS] = mod.INFO.max_dims
    mod.build(cfg, tw)
    return tw.arrays()


def _points(ctx, dims, key, via_block=True):
    ip, tu, tf = ctx
    n = int(ip[IP_N])
    out = np.empty((n, dims))
    row = np.empty(dims)
    for i in range(n):
        if via_block:
            mod.block(ip, tu, tf, 0, 0, np.uint64(i), 0, dims, np.uint64(key), row)
            out[i] = row
        else:
            out[i] = [mod.value(ip, tu, tf, 0, 0, np.uint64(i), d, np.uint64(key)) for d in range(dims)]
    return out


def _bits(x):
    """Exact 32-bit fixed-point integers of the values (all are multiples of 2^-32)."""
    v = x * 2.0 ** 32
    assert np.array_equal(v, np.floor(v))
    return v.astype(np.int64)


def _lp_reference(i, m):
    """(i/N, LP, GK) as 32-bit integers from the definitions: LP bit r = XOR of index
    bits k >= r; GK columns from Safari's recurrence v_0 = 3 << 30, v_{k+1} = v_k ^ (v_k >> 1),
    column k = (v_k << 1) mod 2^32."""
    x = i << (32 - m)
    y = 0
    for r in range(32):
        y |= (bin(i >> r).count("1") & 1) << (31 - r)
    z, v = 0, 3 << 30
    for k in range(32):
        if (i >> k) & 1:
            z ^= (v << 1) & 0xFFFFFFFF
        v ^= v >> 1
    return x, y, z


def _is_net(bits, m):
    """(0, m, s)-net in base 2: each elementary interval 2^-k_1 x ... x 2^-k_s with
    sum k_j = m holds exactly one point."""
    n, s = bits.shape
    assert n == 1 << m
    for cuts in itertools.combinations(range(m + s - 1), s - 1):
        ks = np.diff((-1,) + cuts + (m + s - 1,)) - 1
        cell = np.zeros(n, dtype=np.int64)
        for j, k in enumerate(ks):
            cell = (cell << int(k)) | (bits[:, j] >> (32 - int(k)))
        if np.unique(cell).size != n:
            return False
    return True


@pytest.mark.parametrize("m", [0, 1, 5, 10])
def test_unrandomized_points_match_the_definitions(m):
    n = 1 << m
    got = _bits(_points(_context("none", n), 3, key=77))
    want = np.array([_lp_reference(i, m) for i in range(n)], dtype=np.int64)
    assert np.array_equal(got, want)


def test_gk_matrix_top_block():
    # Grünschloß & Keller's third generator matrix, top-left 6 x 6 (row = output bit)
    top = ["101010", "011001", "001000", "000111", "000010", "000001"]
    cols = mod.gk_columns()
    for r, row in enumerate(top):
        assert "".join(str((int(cols[k]) >> (31 - r)) & 1) for k in range(6)) == row


@pytest.mark.parametrize("rand", RANDOMIZATIONS)
def test_every_triple_is_a_0_m_3_net(rand):
    for m in (1, 4, 7, 9):
        ctx = _context(rand, 1 << m, seed=5)
        for key in (3, 1234):
            bits = _bits(_points(ctx, 9, key))
            for g in range(3):
                assert _is_net(bits[:, 3 * g:3 * g + 3], m), (rand, m, key, g)


def test_lp_pair_is_a_net_but_van_der_corput_with_lp_is_not():
    # the checker is not vacuous: (i/N, Phi_2(i)) and (LP, GK) are nets, (Phi_2(i), LP) is not (m >= 3)
    m = 6
    bits = _bits(_points(_context("none", 1 << m), 3, key=0))
    vdc = np.array([int(format(i, f"0{m}b")[::-1], 2) << (32 - m) for i in range(1 << m)])
    assert _is_net(bits[:, 1:], m)
    assert not _is_net(np.stack([vdc, bits[:, 1]], 1), m)


def test_block_equals_value_and_triples_are_decorrelated():
    ctx = _context("owen", 256)
    a = _points(ctx, 7, key=42, via_block=True)
    b = _points(ctx, 7, key=42, via_block=False)
    assert np.array_equal(a, b)
    assert np.all(a.astype(np.float32) < 1) and np.all(a >= 0)
    # triple 1 is the same net at a permuted index: the same point set, other pairing
    assert not np.array_equal(a[:, 0], a[:, 3])
    r = np.corrcoef(a[:, 0], a[:, 3])[0, 1]
    assert abs(r) < 4 / np.sqrt(256)
    # none: fixed permutations, identical for every key
    n0 = _points(_context("none", 64), 6, key=1)
    assert np.array_equal(n0, _points(_context("none", 64), 6, key=2))
    assert not np.array_equal(n0[:, 0], n0[:, 3])


@pytest.mark.parametrize("rand", ["owen", "digit-shift"])
def test_randomized_estimates_are_unbiased(rand):
    # f = prod_j 3 x_j^2 over [0,1)^6 (two triples) integrates to 1
    ctx = _context(rand, 64)
    reps = 100
    est = np.array([np.prod(3 * _points(ctx, 6, key) ** 2, axis=1).mean() for key in range(reps)])
    assert abs(est.mean() - 1) < 4 * est.std(ddof=1) / np.sqrt(reps)


@pytest.mark.parametrize("n", [0, 3, 48, 1 << 32])
def test_n_must_be_a_power_of_two(n):
    with pytest.raises(ValueError, match=f"larcher-pillichshammer.*power of two.*got {n}$"):
        _context("owen", n)


@pytest.mark.parametrize("m", [6, 8, 10, 12])
def test_l2_star_discrepancy_below_sobol(m):
    # The unrandomized 2D LP net (i/N, LP) against the first N points of Sobol' in 2D
    # (scipy, unscrambled).  Measured ratios 0.963 / 0.973 / 0.961 / 0.921 (m = 6, 8, 10, 12;
    # 0.924 and 0.904 at m = 13, 14); LP is not lower at every m (m = 4: 1.004, m = 5: 1.014).
    n = 1 << m
    lp = _points(_context("none", n), 2, key=0)
    sobol = qmc.Sobol(2, scramble=False).random(n)
    ratio = discrepancy(lp, "L2-star") / discrepancy(sobol, "L2-star")
    assert ratio < 0.98
    assert discrepancy(lp, "L2-star") == pytest.approx(qmc.discrepancy(lp, method="L2-star"), rel=1e-9)


def test_owen_scrambled_3d_net_has_lower_mean_square_l2_star_than_sobol():
    # Owen-scrambled (i/N, LP, GK) is a (0, 6, 3)-net; Sobol' dimensions 0-2 are not (t = 1).
    # Measured mean squared L2-star (128 replicates, standard errors ~0.5 %): ratio 0.903 (m = 5),
    # 0.883 (m = 6), 0.871 (m = 8); in 2D both are Owen-scrambled (0, m, 2)-nets and equal
    # within the errors (1.003, 0.996, 1.000).  32 replicates at m = 6: about 1 % error.
    from tracer.sampling import points
    n, reps = 64, 32
    ctx = _context("owen", n)
    lp = np.mean([discrepancy(_points(ctx, 3, key), "L2-star") ** 2 for key in range(reps)])
    sob = np.mean([discrepancy(points("sobol", n, 3, randomize="owen", seed=s), "L2-star") ** 2
                   for s in range(reps)])
    assert lp / sob < 0.93


# ---------------------------------------------------------------------------
# Through the public API: points(), the renderer's kernels, a tiny render


def test_points_are_nets_and_catalogue_row():
    import tracer
    row = {s["name"]: s for s in tracer.samplers()}["larcher-pillichshammer"]
    assert (row["sid"], row["kind"], row["default_randomization"]) == (17, "set", "owen")
    for rand in ("none", "owen"):
        p = tracer.points("larcher-pillichshammer", 128, 6, seed=2, randomize=rand, pixel=(4, 1))
        bits = _bits(p)
        assert _is_net(bits[:, :3], 7) and _is_net(bits[:, 3:], 7)
    want = np.array([_lp_reference(i, 7) for i in range(128)], dtype=np.int64)
    assert np.array_equal(_bits(tracer.points("larcher-pillichshammer", 128, 3, randomize="none")), want)
    with pytest.raises(ValueError, match="power of two <= 2\\^31, got 48"):
        tracer.points("larcher-pillichshammer", 48, 2)


def test_renderer_consumption_equals_points():
    from numba import njit
    from tracer.sampling import make_context, pixel_sample_index, points, sample_value

    @njit
    def render_like(ip, tu, tf, px, py, n, dims, out):
        for j in range(n):
            idx = pixel_sample_index(ip, tu, tf, px, py, j)
            for d in range(dims):
                out[j, d] = sample_value(ip, tu, tf, px, py, idx, d)

    for rand in RANDOMIZATIONS:
        ctx = make_context("larcher-pillichshammer", rand, seed=9, n=16, width=8, height=8)
        got = np.empty((16, 7))
        render_like(ctx.ip, ctx.tu, ctx.tf, 5, 3, 16, 7, got)
        want = points("larcher-pillichshammer", 16, 7, seed=9, randomize=rand, pixel=(5, 3), width=8, height=8)
        np.testing.assert_array_equal(got, want)


def test_tiny_render_matches_the_analytic_irradiance():
    import math
    import tracer
    from tracer_scenes import rectangle_irradiance, small_light_scene
    half, h, le, albedo = 0.05, 1.0, 100.0, 0.5
    expected = albedo / math.pi * le * 4 * rectangle_irradiance(half, half, h)
    r = tracer.render(small_light_scene(half, h, le, albedo, size=8), sampler="larcher-pillichshammer", spp=16,
                      seed=5, integrator="nee", max_depth=1, rr_start_depth=0)
    v = r.image[..., 0].astype(np.float64).ravel()
    assert r.nonfinite == 0 and np.all(np.isfinite(v))
    assert abs(v.mean() - expected) < 4 * v.std(ddof=1) / math.sqrt(v.size) + 1e-5 * expected
    with pytest.raises(ValueError, match="power of two"):
        tracer.render(small_light_scene(size=4), sampler="larcher-pillichshammer", spp=12)
