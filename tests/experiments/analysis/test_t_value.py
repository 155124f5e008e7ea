"""t-values of digital nets and P_alpha of lattices (issue 28, item 7).

Independent sources: published facts (Faure's sequence in a prime base b is a
(0, b)-sequence; Sobol's first two coordinates are a (0, 2)-sequence; the
Larcher-Pillichshammer + Gruenschloss-Keller set is a (0, m, 3)-net, as its
module cites), and brute force written here: the points' digits (from the
sampler's own floats, or from matrices multiplied out by plain loops), every
elementary interval counted, the smallest t whose intervals all hold b^t
points; P_alpha as the dual-lattice Fourier sum over a box of frequencies.
"""
import itertools
import math
from fractions import Fraction

import numpy as np
import pytest
from cli_runner import run_cli

import tracer
from tracer.experiments.analysis.t_value import failing_intervals, t_value_of_matrices
from tracer.base.t_values import gf_rank, p_alpha as p_alpha_of_vector


# ------------------------------------------------------------------ brute force (independent of the library)

def leading_integers(points, base, m, k_digits):
    """floor(b^m x) of every coordinate, exactly: x is R / b^K rounded once, so Fraction(x) b^K
    is within 0.3 of the integer R."""
    out = np.empty(points.shape, dtype=np.int64)
    for idx, x in np.ndenumerate(points):
        r = round(Fraction(float(x)) * base ** k_digits)
        out[idx] = r // base ** (k_digits - m)
    return out


def digits_from_matrices(mats, base, m):
    """floor(b^m x) of the first b^m points, by plain loops: y_r = sum_k C[r, k] a_k mod b."""
    s = len(mats)
    out = np.zeros((base ** m, s), dtype=np.int64)
    for i in range(base ** m):
        a = [(i // base ** k) % base for k in range(m)]
        for j in range(s):
            v = 0
            for r in range(m):
                v = v * base + sum(int(mats[j][r][k]) * a[k] for k in range(m)) % base
            out[i, j] = v
    return out


def brute_t(ints, base, m):
    """Smallest t such that every elementary interval of volume b^(t-m) holds b^t of the points
    (``ints``: floor(b^m x), one column per coordinate; b^m rows)."""
    s = ints.shape[1]
    assert ints.shape[0] == base ** m
    for t in range(m + 1):
        ok = True
        for shape in itertools.product(range(m - t + 1), repeat=s):
            if sum(shape) != m - t:
                continue
            cells = {}
            for row in ints:
                key = tuple(int(row[j]) // base ** (m - d) for j, d in enumerate(shape))
                cells[key] = cells.get(key, 0) + 1
            if len(cells) != base ** (m - t) or any(c != base ** t for c in cells.values()):
                ok = False
                break
        if ok:
            return t
    raise AssertionError("unreachable: t = m always holds")


# ------------------------------------------------------------------ published facts

@pytest.mark.parametrize("m", range(1, 7))
def test_faure_base_5_every_projection_has_t_0(m):
    # Faure 1982: in a prime base b the b coordinates are a (0, b)-sequence, so the first 5^m
    # points are a (0, m, 5)-net and so is every projection.
    res = tracer.t_value("faure-sequence", m, 5, projections=3)
    assert res.base == 5 and res.t == 0
    assert set(res.pairs.values()) == {0} and len(res.pairs) == 10
    assert set(res.projections.values()) == {0} and len(res.projections) == 10
    res4 = tracer.t_value("faure-sequence", m, 5, projections=4)
    assert set(res4.projections.values()) == {0}


def test_faure_points_are_a_0_m_5_net_by_counting():
    # the sampler's own points (not the matrices): every elementary interval counted
    m = 4
    pts = tracer.points("faure-sequence", 5 ** m, 5, randomize="none")
    ints = leading_integers(pts, 5, m, 22)
    assert brute_t(ints, 5, m) == 0
    for i, j in itertools.combinations(range(5), 2):
        assert brute_t(ints[:, [i, j]], 5, m) == 0


@pytest.mark.parametrize("m", [1, 4, 10, 16])
def test_sobol_first_two_dimensions_are_a_0_2_sequence(m):
    res = tracer.t_value("sobol", m, [0, 1])
    assert res.pairs == {(0, 1): 0} and res.t == 0


def test_sobol_pairs_match_counting_the_samplers_points():
    # the whole 8 x 8 matrix at m = 8 against brute-force counts of sobol's points (Gray-code
    # order: the first 2^m points are the natural-order net)
    m = 8
    res = tracer.t_value("sobol", m, 8)
    pts = tracer.points("sobol", 2 ** m, 8, randomize="none")
    ints = np.floor(pts * 2 ** m).astype(np.int64)          # base 2: exact
    for (i, j), t in res.pairs.items():
        assert brute_t(ints[:, [i, j]], 2, m) == t, (i, j)
    assert brute_t(ints[:, [0, 1, 2]], 2, m) == tracer.t_value("sobol", m, 3).t
    assert max(res.pairs.values()) > 0                       # the check is not vacuous


def test_larcher_pillichshammer_is_a_0_m_3_net():
    # the module's documented fact (Larcher & Pillichshammer 2001; Gruenschloss & Keller 2009):
    # (0, m, 3)-net in base 2 for every m
    for m in range(1, 17):
        res = tracer.t_value("larcher-pillichshammer", m, 3)
        assert res.t == 0 and set(res.pairs.values()) == {0}, m
    m = 7
    pts = tracer.points("larcher-pillichshammer", 2 ** m, 3, randomize="none")
    ints = np.floor(pts * 2 ** m).astype(np.int64)
    assert brute_t(ints, 2, m) == 0


def test_the_matrices_are_the_samplers_points():
    # generator_matrices gives what each sampler renders: its digits equal the points'
    from tracer.sampling.net_quality import generator_matrices
    for name, n_dims, m, k_digits in (("sobol", 6, 6, None), ("faure-sequence", 5, 3, 22),
                                      ("larcher-pillichshammer", 3, 6, None), ("hammersley", 2, 5, None)):
        mats, b = generator_matrices(name, m)
        pts = tracer.points(name, b ** m, n_dims, randomize="none")
        ints = (np.floor(pts * 2 ** m).astype(np.int64) if b == 2 else leading_integers(pts, b, m, k_digits))
        mine = digits_from_matrices(mats[:n_dims], b, m)
        assert sorted(map(tuple, ints)) == sorted(map(tuple, mine)), name


# ------------------------------------------------------------------ rank conditions = counting

@pytest.mark.parametrize("base,m,s,seed", [(2, 6, 2, 0), (2, 8, 2, 1), (2, 5, 3, 2), (2, 4, 4, 3),
                                           (3, 4, 2, 4), (3, 5, 2, 5), (3, 3, 3, 6)])
def test_random_matrices_t_equals_brute_force_counts(base, m, s, seed):
    rng = np.random.default_rng(seed)
    seen = set()
    for trial in range(6):
        # sparse and dense draws, so that t varies from 0 up
        p = (0.15, 0.3, 0.5, 0.7, 0.9, 0.5)[trial]
        mats = np.where(rng.random((s, m, m)) < p, rng.integers(1, base, (s, m, m)), 0)
        if trial == 5:
            mats[0] = np.eye(m, dtype=np.int64)
        t = t_value_of_matrices(mats, base, m)
        assert t == brute_t(digits_from_matrices(mats, base, m), base, m), (trial, mats)
        seen.add(t)
    assert len(seen) >= 2


def test_gf_rank_against_galois():
    galois = pytest.importorskip("galois")
    rng = np.random.default_rng(7)
    for b in (2, 3, 5, 7):
        gf = galois.GF(b)
        for _ in range(20):
            a = rng.integers(0, b, (rng.integers(1, 7), 6))
            a[rng.random(a.shape[0]) < 0.3] = a[0]               # repeated rows
            assert gf_rank(a, b) == np.linalg.matrix_rank(gf(a))


def test_broken_matrix_has_a_larger_t_and_its_failing_intervals():
    # Faure in base 3 (3 dims) is a (0, m, 3)-net; duplicating row 0 of C_1 into row 1 breaks it
    from tracer.sampling.net_quality import generator_matrices
    m, b = 4, 3
    mats, b = generator_matrices("faure-sequence{base=3}", m)
    assert b == 3 and t_value_of_matrices(mats, b, m) == 0
    broken = mats.copy()
    broken[1, 1] = broken[1, 0]
    ints = digits_from_matrices(broken, b, m)
    t = t_value_of_matrices(broken, b, m)
    assert t == brute_t(ints, b, m) and t > 0
    assert failing_intervals(broken, b, m, t) == []
    bad = failing_intervals(broken, b, m, 0)
    # the brute-force list of (shape, cell) with a count other than b^0 = 1
    expected = {}
    for shape in itertools.product(range(m + 1), repeat=3):
        if sum(shape) != m:
            continue
        counts = {}
        for row in ints:
            key = tuple(int(row[j]) // b ** (m - d) for j, d in enumerate(shape))
            counts[key] = counts.get(key, 0) + 1
        for cell in itertools.product(*(range(b ** d) for d in shape)):
            if counts.get(cell, 0) != 1:
                expected[(shape, cell)] = counts.get(cell, 0)
    assert {(f["shape"], f["cell"]): f["count"] for f in bad} == expected and expected
    # the pair (1, j) involving the broken row: its t is larger too, and through the public result
    assert t_value_of_matrices(broken, b, m, [0, 1]) > 0


def test_errors_are_one_line_naming_the_argument():
    for call, word in ((lambda: tracer.t_value("random", 4), "'random'"),
                       (lambda: tracer.t_value("sobol", 40), "m must be"),
                       (lambda: tracer.t_value("sobol", 4, [0, 2000]), "dims"),
                       (lambda: tracer.t_value("larcher-pillichshammer", 4, 4), "dims"),
                       (lambda: tracer.t_value("faure-sequence", 4, 2, projections=7), "projections"),
                       (lambda: tracer.p_alpha("lattice", 1000, 2), "n = 1000"),
                       (lambda: t_value_of_matrices(np.zeros((2, 3, 3), int), 4, 3), "base")):
        with pytest.raises(ValueError) as exc:
            call()
        assert word in str(exc.value) and "\n" not in str(exc.value)


# ------------------------------------------------------------------ P_alpha

def dual_lattice_sum(z, n, alpha, h_max):
    """sum over h in [-H, H]^2 \\ {0} with h.z = 0 mod n of prod_j max(1, |h_j|)^-alpha."""
    h = np.arange(-h_max, h_max + 1)
    w = 1.0 / np.maximum(1, np.abs(h)).astype(np.float64) ** alpha
    total = 0.0
    for h1, w1 in zip(h, w):
        ok = (h1 * z[0] + h * z[1]) % n == 0
        total += w1 * w[ok].sum()
    return total - 1.0                                     # h = 0


def test_p_alpha_against_the_dual_lattice_sum():
    n, z = 5, (1, 2)
    # alpha = 4: the tail beyond H = 2000 is below 1e-9 relative; the terms are positive, so the
    # truncated sum is below the closed form
    truncated = dual_lattice_sum(z, n, 4, 2000)
    assert truncated <= p_alpha_of_vector(z, n, 4) == pytest.approx(truncated, rel=1e-8)
    # alpha = 2: the tail beyond H is O(1/H); H = 4000 leaves < 1e-3 relative
    assert p_alpha_of_vector(z, n, 2) == pytest.approx(dual_lattice_sum(z, n, 2, 4000), rel=1e-3)
    # the built-in lattice's vector, read through tracer.p_alpha
    zz = (1, 233 % 16)
    assert tracer.p_alpha("lattice", 16, 2, alpha=4) == pytest.approx(dual_lattice_sum(zz, 16, 4, 2000), rel=1e-8)


def test_lattice_vectors_are_the_samplers_points():
    from tracer.sampling.net_quality import lattice_vector
    for label, n in (("lattice", 64), ("lattice{vector=fibonacci}", 55)):
        z, n = lattice_vector(label, n)
        pts = tracer.points(label, n, 4, randomize="none")
        mine = [tuple(Fraction(k * z[j] % n, n) for j in range(4)) for k in range(n)]
        got = [tuple(Fraction(float(x)).limit_denominator(n) for x in row) for row in pts]
        assert sorted(mine) == sorted(got), label


# ------------------------------------------------------------------ the quality command

def test_quality_command_prints_the_pairs_matrix():
    rc, out, err = run_cli(["quality", "sobol", "--m", "10", "--dims", "0..3"])
    assert rc == 0, err
    res = tracer.t_value("sobol", 10, 4)
    rows = [line.split() for line in out.splitlines() if line[:3].strip() in ("0", "1", "2", "3")]
    assert [[int(v) for v in r[1:]] for r in rows] == res.matrix.tolist()
    assert f"max t over pairs: {res.max_pair[0]}" in out and f"together: {res.t}" in out
    rc, out, _ = run_cli(["quality", "faure-sequence", "--m", "4", "--projections", "3"])
    assert rc == 0 and "dimensions 0..4" in out and "t of dimensions 1,2,3: 0" in out
    rc, out, _ = run_cli(["quality", "sobol", "--m", "8", "--dims", "1,7", "--failing", "0"])
    assert rc == 0 and "without 2^0 = 1 points" in out


def test_quality_command_lattice_and_refusals():
    rc, out, err = run_cli(["quality", "lattice", "--m", "4", "--dims", "2", "--alpha", "4"])
    assert rc == 0, err
    assert f"P_4 = {p_alpha_of_vector((1, 233 % 16), 16, 4):.6g}" in out
    for argv, word in ((["quality", "random"], "'random'"), (["quality", "sobol", "--m", "99"], "m must be"),
                       (["quality", "sobol", "--dims", "x"], "--dims"),
                       (["quality", "sobol", "--projections", "1"], "--projections")):
        rc, _, err = run_cli(argv)
        assert rc == 2 and word in err and len(err.strip().splitlines()) == 1, (argv, err)


def test_quality_failing_lists_match_counts():
    # the first listed failing interval of a broken pair really holds another count
    res = tracer.t_value("sobol", 8, [1, 7])
    t = res.pairs[(1, 7)]
    assert t > 0
    bad = res.failing_intervals((1, 7), t - 1, limit=3)
    pts = tracer.points("sobol", 256, 8, randomize="none")[:, [1, 7]]
    for f in bad:
        (d1, d2), (a1, a2) = f["shape"], f["cell"]
        inside = ((np.floor(pts[:, 0] * 2 ** d1) == a1) & (np.floor(pts[:, 1] * 2 ** d2) == a2)).sum()
        assert inside == f["count"] != 2 ** (t - 1)
    assert math.isclose(len(res.failing_intervals((1, 7), t)), 0)


# ------------------------------------------------------------------ the viewer's pairs matrix

def test_view_pairs_metric_t_value(tmp_path):
    from tracer.experiments.common.specs import parse_sampler_spec
    from tracer.experiments.viewer import view
    data = view.pairs_view(parse_sampler_spec("sobol:owen"), 4, 256, method="t-value")
    t = tracer.t_value("sobol", 8, 5).matrix.astype(float)
    off = t[~np.eye(5, dtype=bool)]
    expected = t - np.median(off)
    np.fill_diagonal(expected, np.nan)
    np.testing.assert_array_equal(data.heat, expected)
    assert "t-value per pair, m=8" in data.title
    for backend in ("raster", "matplotlib"):
        rc, out, err = run_cli(["view", "sobol", "--pairs", "0..4", "-n", "256", "--metric", "t-value",
                                "--backend", backend, "-o", str(tmp_path / f"{backend}.png")])
        assert rc == 0 and (tmp_path / f"{backend}.png").stat().st_size > 0, err
    for argv, word in ((["view", "random", "--pairs", "0..3", "-n", "256", "--metric", "t-value"], "'random'"),
                       (["view", "sobol", "--pairs", "0..3", "-n", "100", "--metric", "t-value"], "power")):
        rc, _, err = run_cli(argv + ["-o", str(tmp_path / "x.png")])
        assert rc == 2 and word in err and len(err.strip().splitlines()) == 1, err


def test_quality_default_dims_follow_the_net():
    # default --dims: 0..7, or every dimension of a smaller net (LP: 3, faure base 5: 5)
    for name, count in (("larcher-pillichshammer", 3), ("faure-sequence", 5), ("hammersley", 2)):
        rc, out, err = run_cli(["quality", name, "--m", "6"])
        assert rc == 0, err
        dims = "0..2" if count == 3 else "0..4" if count == 5 else "0,1"
        assert f"t of dimensions {dims} together: 0" in out, (name, out)
