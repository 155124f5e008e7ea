"""LDData's stored randomizations: ``dshift`` (digital-net option ``dshift=FILE``), ``shiftmod1``
(lattice option ``shiftmod1=FILE``), ``nuscramble`` (refused), and their one-line errors.

Independent sources: scipy's unscrambled Sobol' points (``scipy.stats.qmc.Sobol``; the
``soboljk`` file of the test is derived from them), from which the shifted points are formed
in exact integers (the point's bits XOR the shift's bits, LDData README "Files that contain
randomizations"); base-3 points from the ``dnet`` definition and the shift's digits added mod 3
in Python integers; lattice points (k a mod n) / n as fractions, frac(x + u) in exact rational
arithmetic rounded once (Python's ``float(Fraction)``); elementary-interval counts in integers
(a digital shift keeps every (0, m, 2)-net, Dick and Pillichshammer 2010, Lemma 4.22 / Owen 1995)."""
from fractions import Fraction
from math import comb

import numpy as np
import pytest

import tracer
from tracer.sampling.registry import make_context
from test_lattice_files import _dnet_text, _lattice_text, _rev, _soboljk_text, _write
from test_sampler_digital_net import _exact_digits, _gray_to_natural

ONE_MINUS_EPS32 = 0.99999994039535522       # values are clamped below 1 - 2^-24 (float32-safe, hashing.py)
README_DSHIFT = [2146832861, 1084390381, 963462828]      # LDData README, 'dshift' example (b = 2, r = 31)


def _dshift_text(b, shifts, r):
    return (f"# dshift\n# written by the test\n{b}   # b\n{len(shifts)}   # s\n{r}   # r\n"
            + "".join(f"{e}\n" for e in shifts))


def _shiftmod1_text(values):
    return f"# shiftmod1\n# written by the test\n{len(values)}   # s\n" + "".join(f"{v}\n" for v in values)


def _clamp(v):
    return min(v, ONE_MINUS_EPS32)


def _scipy_sobol_bits(dims, m):
    """scipy's first 2^m unscrambled points (natural order) as 30-bit integers, exactly."""
    from scipy.stats import qmc
    pts = _gray_to_natural(qmc.Sobol(dims, scramble=False, bits=30).random_base2(m))
    bits = np.rint(pts * (1 << 30)).astype(np.int64)
    assert np.array_equal(bits / float(1 << 30), pts)           # the points are k / 2^30
    return bits


# ---------------------------------------------------------------------------
# dshift


@pytest.mark.parametrize("r", [31, 53, 60])
def test_dshift_is_the_sobol_points_xor_the_shift(tmp_path, r):
    # K = 53 bits are formed in base 2: the shift e (r bits, the most significant first) meets the
    # point's bits 1..r; r = 60 keeps the shift's first 53 bits
    dims, m = 8, 9
    rng = np.random.default_rng(r)
    shifts = [int(v) for v in rng.integers(0, 1 << min(r, 62), size=dims)]
    if r == 31:
        shifts[:3] = README_DSHIFT
    shifts = [e % (1 << r) for e in shifts]
    net = _write(tmp_path, "soboljk.txt", _soboljk_text(dims))
    path = _write(tmp_path, "dshift.txt", _dshift_text(2, shifts, r))
    x = tracer.points("digital-net", 1 << m, dims, randomize="none", matrices=net, dshift=path)
    bits = _scipy_sobol_bits(dims, m)
    for j, e in enumerate(shifts):
        e53 = e << (53 - r) if r <= 53 else e >> (r - 53)
        want = [_clamp(((int(p) << 23) ^ e53) / 2.0 ** 53) for p in bits[:, j]]
        assert x[:, j].tolist() == want, j
    plain = tracer.points("digital-net", 1 << m, dims, randomize="none", matrices=net)
    assert not np.array_equal(plain, x)


def test_dshift_base3_adds_the_digits_mod_3(tmp_path):
    # a base-3 dnet (k = 5 columns, 10 rows) and a 12-digit shift: K = 33 digits are formed, the
    # digits 11..12 are the shift's alone, 13..33 zero
    b, k, rows, r, s = 3, 5, 10, 12, 3
    rng = np.random.default_rng(3)
    cols = rng.integers(0, b ** rows, size=(s, k)).tolist()
    shifts = [int(v) for v in rng.integers(0, b ** r, size=s)]
    net = _write(tmp_path, "dnet3.txt", _dnet_text(b, cols, rows))
    path = _write(tmp_path, "dshift3.txt", _dshift_text(b, shifts, r))
    x = tracer.points("digital-net", b ** k, s, randomize="none", matrices=net, dshift=path)
    big_k = 33                                          # 3^33 <= 2^53 < 3^34
    for i in range(b ** k):
        a = [(i // b ** c) % b for c in range(k)]
        for j in range(s):
            y = [sum((cols[j][c] // b ** (rows - 1 - t)) % b * a[c] for c in range(k)) % b if t < rows else 0
                 for t in range(big_k)]
            e = [(shifts[j] // b ** (r - 1 - t)) % b if t < r else 0 for t in range(big_k)]
            z = sum(((y[t] + e[t]) % b) * b ** (big_k - 1 - t) for t in range(big_k))
            assert x[i, j] == _clamp(float(Fraction(z, b ** big_k))), (i, j)


def _faure_dnet(b, size):
    """Faure's first two matrices (I and Pascal's mod b) in the dnet encoding."""
    cols = []
    for j in range(2):
        mat = [[comb(c, t) * j ** (c - t) % b if c >= t else 0 for c in range(size)] for t in range(size)]
        cols.append([sum(mat[t][c] * b ** (size - 1 - t) for t in range(size)) for c in range(size)])
    return cols


def _assert_02_net(x, b, m):
    """Every elementary interval of volume b^-m of [0, 1)^2 holds exactly one of the b^m points."""
    digits, big_k = _exact_digits(x, b)
    for a in range(m + 1):
        cells = {(int(rx) // b ** (big_k - a), int(ry) // b ** (big_k - (m - a))) for rx, ry in digits}
        assert len(cells) == b ** m, (a, len(cells))


@pytest.mark.parametrize("randomize", ["none", "owen", "lms-shift"])
def test_dshift_keeps_the_02_net_base2(tmp_path, randomize):
    m = 10
    rng = np.random.default_rng(11)
    shifts = [int(v) for v in rng.integers(0, 1 << 53, size=1024)]     # the built-in sobol: 1024 dims
    path = _write(tmp_path, "dshift.txt", _dshift_text(2, shifts, 53))
    x = tracer.points("digital-net", 1 << m, 2, randomize=randomize, seed=5, dshift=path)
    _assert_02_net(x, 2, m)
    if randomize == "none":                     # the shift moved the points (it is not the zero shift)
        assert not np.array_equal(x, tracer.points("digital-net", 1 << m, 2, randomize="none"))


@pytest.mark.parametrize("randomize", ["none", "owen"])
def test_dshift_keeps_the_02_net_base3(tmp_path, randomize):
    b, size, m = 3, 6, 5
    net = _write(tmp_path, "faure3.txt", _dnet_text(b, _faure_dnet(b, size), size))
    rng = np.random.default_rng(13)
    shifts = [int(v) for v in rng.integers(0, b ** 20, size=2)]
    path = _write(tmp_path, "dshift3.txt", _dshift_text(b, shifts, 20))
    x = tracer.points("digital-net", b ** m, 2, randomize=randomize, seed=2, matrices=net, dshift=path)
    _assert_02_net(x, b, m)


def test_dshift_under_cranley_patterson_is_still_uniform_shifted(tmp_path):
    # cranley-patterson comes after the stored shift: x = frac(dshift(p) + U), the same U for
    # the shifted and the plain run of one seed, so the difference is the digital shift mod 1
    net = _write(tmp_path, "soboljk.txt", _soboljk_text(2))
    path = _write(tmp_path, "dshift.txt", _dshift_text(2, [0, 0], 31))
    x = tracer.points("digital-net", 64, 2, randomize="cranley-patterson", seed=4, matrices=net, dshift=path)
    plain = tracer.points("digital-net", 64, 2, randomize="cranley-patterson", seed=4, matrices=net)
    np.testing.assert_array_equal(x, plain)                    # the zero shift changes nothing


def _one_line(excinfo, *words):
    msg = str(excinfo.value)
    assert "\n" not in msg, msg
    for w in words:
        assert w in msg, (w, msg)


@pytest.mark.parametrize("text, line, word", [
    ("# dshift\n2\n1\n3\n8\n", 5, "not below b^r = 2^3 = 8"),
    ("# dshift\n2\n2\n3\n1\n", 5, "s = 2"),
    ("# dshift\n2\n1\n3\n1 2\n", 5, "expected one non-negative integer (the shift of dimension 1)"),
    ("# dshift\n2\n1\n3\n-1\n", 5, "'-1'"),
    ("# dshift\n1\n1\n3\n1\n", 2, "the base b must be >= 2"),
    ("# dshift\n2\n1\n0\n\n", 4, "the number of digits r must be >= 1"),
    ("# dshift\n2\nx\n3\n1\n", 3, "the number of dimensions s"),
    ("# lmscramble\n2\n1\n3\n4 2 1\n", 1, "'# dshift'"),
])
def test_bad_dshift_files(tmp_path, text, line, word):
    net = _write(tmp_path, "net.txt", _dnet_text(2, [[4, 2, 1]], 3))
    path = _write(tmp_path, "bad_dshift.txt", text)
    with pytest.raises(ValueError) as e:
        tracer.points("digital-net", 2, 1, matrices=net, dshift=path)
    _one_line(e, f"{path}:{line}:", word)


def test_dshift_that_does_not_fit_the_net(tmp_path):
    net = _write(tmp_path, "net.txt", _dnet_text(2, [[4, 2, 1], [1, 2, 4]], 3))
    base3 = _write(tmp_path, "d3.txt", _dshift_text(3, [1, 2], 4))
    with pytest.raises(ValueError) as e:
        tracer.points("digital-net", 2, 2, matrices=net, dshift=base3)
    _one_line(e, base3, "base 3", "base 2")
    short = _write(tmp_path, "d1.txt", _dshift_text(2, [1], 4))
    with pytest.raises(ValueError) as e:
        tracer.points("digital-net", 2, 2, matrices=net, dshift=short)
    _one_line(e, short, "1 shift(s) for 2 dimensions")
    ok = _write(tmp_path, "d2.txt", _dshift_text(2, [1, 2], 4))
    with pytest.raises(ValueError) as e:
        make_context("digital-net", "none", mapping="global", width=2, height=2, matrices=net, dshift=ok)
    _one_line(e, "global mapping")


def test_nuscramble_is_refused_in_one_line(tmp_path):
    path = _write(tmp_path, "nus.txt", "# nuscramble\n2\n1\n1\n3\n1 2\n")
    with pytest.raises(ValueError) as e:
        tracer.points("digital-net", 2, 1, nuscramble=path)
    _one_line(e, f"nuscramble={path}", "cannot be applied faithfully", "randomize=owen")


# ---------------------------------------------------------------------------
# shiftmod1

EDGE_SHIFTS = ["0", "0.5", "0.99999999999999989", "1.1102230246251565e-16", "0.32638741823951621",
               "0.91325392536931693"]         # the last two: LDData's README example


def _exact_frac(x, u):
    v = Fraction(x) + Fraction(u)
    return _clamp(float(v - 1 if v >= 1 else v))


def test_shiftmod1_on_an_extensible_lattice_is_frac_of_the_sum(tmp_path):
    rng = np.random.default_rng(17)
    s, n = len(EDGE_SHIFTS) + 3, 1 << 16
    z = [1] + [int(v) | 1 for v in rng.integers(1, n, size=s - 1)]
    texts = EDGE_SHIFTS + [repr(float(v)) for v in rng.random(3)]
    vec = _write(tmp_path, "lat.txt", _lattice_text(z, n))
    path = _write(tmp_path, "shift.txt", _shiftmod1_text(texts))
    count = 2048
    x = tracer.points("lattice", count, s, randomize="none", vector=vec, shiftmod1=path)
    for j in range(s):
        u = float(texts[j])
        want = [_exact_frac(Fraction(_rev(i, 32) * z[j] % (1 << 32), 1 << 32), u) for i in range(count)]
        assert x[:, j].tolist() == want, j


def test_shiftmod1_on_a_lattice_set_is_frac_of_the_sum(tmp_path):
    # a set of n = 1009 points (not a power of 2): the lattice point is the float64 nearest (i a mod n) / n
    n, z = 1009, [1, 229, 407, 602]
    texts = ["0.5", "0.99999999999999989", "0.25", "0.7071067811865476"]
    vec = _write(tmp_path, "lat.txt", _lattice_text(z, n))
    path = _write(tmp_path, "shift.txt", _shiftmod1_text(texts))
    x = tracer.points("lattice", n, len(z), randomize="none", vector=vec, shiftmod1=path)
    for j, (a, t) in enumerate(zip(z, texts)):
        want = [_exact_frac(float(Fraction(i * a % n, n)), float(t)) for i in range(n)]
        assert x[:, j].tolist() == want, j


@pytest.mark.parametrize("text, line, word", [
    ("# shiftmod1\n# LDData README\n3   # s = 3\n0.32638741823951621\n0.91325392536931693\n0.1530364040t106301\n",
     6, "expected one real number (the shift of dimension 3), got '0.1530364040t106301'"),
    ("# shiftmod1\n1\n1.5\n", 3, "not in [0, 1)"),
    ("# shiftmod1\n1\nnan\n", 3, "not in [0, 1)"),
    ("# shiftmod1\n1\n-0.25\n", 3, "not in [0, 1)"),
    ("# shiftmod1\n2\n0.5\n", 3, "s = 2"),
    ("# shiftmod1\n0\n", 2, "must be >= 1"),
    ("# lattice\n1\n2\n1\n", 1, "'# shiftmod1'"),
])
def test_bad_shiftmod1_files(tmp_path, text, line, word):
    vec = _write(tmp_path, "lat.txt", _lattice_text([1], 1 << 8))
    path = _write(tmp_path, "bad_shift.txt", text)
    with pytest.raises(ValueError) as e:
        tracer.points("lattice", 4, 1, vector=vec, shiftmod1=path)
    _one_line(e, f"{path}:{line}:", word)


def test_shiftmod1_needs_a_shift_per_dimension(tmp_path):
    path = _write(tmp_path, "shift3.txt", _shiftmod1_text(["0.1", "0.2", "0.3"]))
    with pytest.raises(ValueError) as e:
        tracer.points("lattice", 4, 2, shiftmod1=path)                # Korobov: 1024 dimensions
    _one_line(e, path, "3 shift(s) for the lattice's 1024 dimensions")
