"""Sample values: ranges at the extremes, reference values, bit-exactness with scipy."""
from fractions import Fraction

import numpy as np
import pytest

import tracer  # noqa: F401  (first: it points Numba's cache away from the source tree)
from numba import njit  # noqa: E402
from scipy.stats import qmc

from tracer.sampling import make_context, points, sample_value, samplers
from tracer.sampling.faure import faure_element, faure_permutation
from tracer.sampling.radical_inverse import radical_inverse, scrambled_radical_inverse
from tracer.sampling.samplers.lattice import lattice_point, mulmod

OME32 = float(np.nextafter(np.float32(1), np.float32(0)))


def _exact_radical_inverse(b, i):
    r, f = Fraction(0), Fraction(1, b)
    while i:
        i, d = divmod(i, b)
        r += d * f
        f /= b
    return r


def test_van_der_corput_base2_course_values():
    assert points("halton", 8, 1, randomize="none")[:, 0].tolist() == \
        [0.0, 0.5, 0.25, 0.75, 0.125, 0.625, 0.375, 0.875]
    assert [radical_inverse(3, i) for i in range(1, 5)] == [1 / 3, 2 / 3, 1 / 9, 4 / 9]


def test_faure_permutations():
    want = {2: [0, 1], 3: [0, 1, 2], 4: [0, 2, 1, 3], 5: [0, 3, 2, 1, 4], 6: [0, 2, 4, 1, 3, 5],
            7: [0, 2, 5, 3, 1, 4, 6]}
    for b, w in want.items():
        assert faure_permutation(b).tolist() == w
        assert [int(faure_element(b, d)) for d in range(b)] == w
    for b in (11, 97, 1024, 7919):
        p = faure_permutation(b)
        assert sorted(p.tolist()) == list(range(b))
        assert all(int(faure_element(b, d)) == p[d] for d in range(0, b, 7))


def test_radical_inverse_exact_rationals():
    rng = np.random.default_rng(1)
    for b in (2, 3, 5, 7919):
        for i in rng.integers(0, 1 << 40, size=2000, dtype=np.int64).tolist():
            # below 2^53/b the result is the exact rational rounded once
            assert radical_inverse(b, np.uint64(i)) == float(_exact_radical_inverse(b, i))
    for b in (2, 3, 7919):
        for i in [2 ** 64 - 1, 2 ** 63, 2 ** 63 + 12345, 2 ** 53 + 1, 2 ** 60 - 7]:
            got = radical_inverse(b, np.uint64(i))
            assert abs(Fraction(got) - _exact_radical_inverse(b, i)) <= Fraction(2, 2 ** 53)


def test_halton_start_up_to_2_64_minus_1_minus_n():
    n = 5
    start = 2 ** 64 - 1 - n
    p = points("halton", n, 3, randomize="none", start=start)
    for r in range(n):
        for d, b in enumerate((2, 3, 5)):
            exact = _exact_radical_inverse(b, start + r)
            assert abs(Fraction(p[r, d]) - exact) <= Fraction(2, 2 ** 53)
    assert np.all(p < 1) and np.all(p.astype(np.float32) < 1)
    q = points("halton", n, 3, randomize="owen", start=start, seed=3)
    assert np.all((q >= 0) & (q < 1))
    with pytest.raises(ValueError, match="below"):
        points("halton", n + 2, 3, start=start)


def test_sobol_equals_scipy_bit_for_bit():
    np.testing.assert_array_equal(points("sobol", 512, 1024, randomize="none"),
                                  qmc.Sobol(1024, scramble=False).random(512))
    for start in (1, 300, 2 ** 20 + 3):
        eng = qmc.Sobol(64, scramble=False)
        eng.fast_forward(start)
        np.testing.assert_array_equal(points("sobol", 64, 64, randomize="none", start=start), eng.random(64))


def test_sobol_columns_beyond_the_scipy_prefix_all_dims():
    # columns 16.. come from the recovered recurrence; compare all 1024 dims at 2^17
    eng = qmc.Sobol(1024, scramble=False, bits=32)
    eng.fast_forward(2 ** 17 - 2)
    np.testing.assert_array_equal(points("sobol", 4, 1024, randomize="none", start=2 ** 17 - 2),
                                  eng.random(4))


def test_halton_equals_scipy_within_1e_15():
    np.testing.assert_allclose(points("halton", 1000, 100, randomize="none"),
                               qmc.Halton(100, scramble=False).random(1000), rtol=0, atol=1e-15)
    eng = qmc.Halton(20, scramble=False)
    eng.fast_forward(123457)
    np.testing.assert_allclose(points("halton", 500, 20, randomize="none", start=123457),
                               eng.random(500), rtol=0, atol=1e-15)


def _all_configs():
    for s in samplers():
        for r in s["randomizations"]:
            yield s, r


def _context(s, r, n):
    if s["name"] == "zsobol":
        return make_context("zsobol", r, n=1024, width=64, height=64, seed=5)
    if s["kind"] == "set":
        return make_context(s["name"], r, n=n, seed=5)
    return make_context(s["name"], r, seed=5)


@njit
def _sweep(ip, tu, tf, indices, max_dims):
    lo, hi, hi32 = 1.0, 0.0, np.float32(0.0)
    bad = 0
    for i in indices:
        for d in range(max_dims):
            v = sample_value(ip, tu, tf, 7, 3, i, d)
            if not (v >= 0.0 and v < 1.0):
                bad += 1
            lo = min(lo, v)
            hi = max(hi, v)
            hi32 = max(hi32, np.float32(v))
    return bad, lo, hi, hi32


@pytest.mark.parametrize("cfg", list(_all_configs()), ids=lambda c: f"{c[0]['name']}-{c[1]}")
def test_values_in_unit_interval_at_extreme_indices_and_dims(cfg):
    s, r = cfg
    if s["kind"] == "set":
        n = 1024 if s["name"] in ("zsobol", "pmj02") else 4096
        indices = [0, 1, n // 2, n - 2, n - 1]
    else:
        n = 0
        top = min(s["max_index"], 2 ** 32)
        indices = [0, 1, 2 ** 31 - 1, 2 ** 31, top - 2, top - 1]
    ctx = _context(s, r, n)
    md = s["max_dims"]
    # every dimension the sampler accepts, at the extreme indices
    bad, lo, hi, hi32 = _sweep(*ctx.args, np.array(indices[:3] + indices[-2:], dtype=np.uint64), md)
    assert bad == 0 and lo >= 0.0 and hi < 1.0 and hi32 < np.float32(1.0)
    dims = sorted({0, 1, 2, 3, md - 2, md - 1})
    vals = np.array([sample_value(*ctx.args, 7, 3, np.uint64(i), d) for i in indices for d in dims])
    assert np.all(np.isfinite(vals)) and np.all(vals >= 0) and np.all(vals < 1)
    assert np.all(vals.astype(np.float32) < 1)
    assert vals.max() <= OME32


def test_clamp_keeps_float32_below_one():
    # the largest Sobol' values (index 2^32 - 1 in dim 0 is 1 - 2^-32 before clamping)
    p = points("sobol", 1, 4, randomize="none", start=2 ** 32 - 1)
    assert p.max() == OME32 and np.all(p.astype(np.float32) < 1)


def test_lattice_exact_integer_arithmetic():
    assert abs(lattice_point(np.uint64(2 ** 40 + 12345), np.uint64(2 ** 30 + 1), np.uint64(2 ** 45))
               - 0.407989502303991) < 1e-15
    assert mulmod(np.uint64(2 ** 63 + 5), np.uint64(2 ** 62 + 3), np.uint64(2 ** 64 - 59)) == \
        ((2 ** 63 + 5) * (2 ** 62 + 3)) % (2 ** 64 - 59)
    p = points("lattice", 987, 2, randomize="none", vector="fibonacci")
    for d in range(2):
        assert sorted((p[:, d] * 987).round().astype(int).tolist()) == list(range(987))
    np.testing.assert_array_equal(p[:, 1], ((np.arange(987) * 610) % 987) / 987)
    # extensible Korobov: the first 2^m points are the lattice k z / 2^m
    q = points("lattice", 256, 3, randomize="none")
    z = np.array([1, 233, 233 ** 2 % 2 ** 32], dtype=np.uint64)
    want = ((np.arange(256, dtype=np.uint64)[:, None] * (z % 256)) % 256) / 256.0
    np.testing.assert_array_equal(np.sort(q, axis=0), np.sort(want, axis=0))


def test_lattice_character_sums_vanish():
    n = 987
    x = points("lattice", n, 2, randomize="none", vector="fibonacci")
    for h1 in range(-10, 11):
        for h2 in range(-10, 11):
            if (h1, h2) != (0, 0) and (h1 + 610 * h2) % n != 0:
                assert abs(np.mean(np.cos(2 * np.pi * (h1 * x[:, 0] + h2 * x[:, 1])))) < 1e-12


def test_scrambled_radical_inverse_completeness():
    # permutations mapping 0 to non-zero digits must not collapse values (pbrt-v2#52)
    for mode in (1, 2, 4):
        for b in (2, 5):
            k = 4
            v = np.array([scrambled_radical_inverse(b, i, mode, np.uint64(99)) for i in range(b ** k)])
            assert len(np.unique(v)) == b ** k
            cells = np.floor(v * b ** k).astype(int)
            assert sorted(cells.tolist()) == list(range(b ** k))


def test_no_two_sobol_or_halton_dimensions_identical():
    for name, dims in (("sobol", 1024), ("halton", 1000)):
        p = points(name, 1024, dims, randomize="none")
        assert len({p[:, d].tobytes() for d in range(dims)}) == dims


def test_halton_has_1000_prime_bases():
    from tracer.sampling.primes import first_primes
    p = first_primes(1000)
    assert p[0] == 2 and p[998] == 7907 and p[999] == 7919
    x = points("halton", 64, 1000, randomize="owen", seed=2)
    assert np.all((x >= 0) & (x < 1))


def _lk_reference(x, seed):
    m = 0xFFFFFFFF
    x ^= (x * 0x3D20ADEA) & m
    x = (x + seed) & m
    x = (x * ((seed >> 16) | 1)) & m
    x ^= (x * 0x05526C56) & m
    x ^= (x * 0x53A22864) & m
    return x


def test_hash_parity_with_masked_python_reference():
    from tracer.sampling.owen import fast_owen_scramble, lk_hash_vegdahl
    from tracer.sampling.hashing import reverse_bits32
    rng = np.random.default_rng(5)
    vals = [0, 1, 0xFFFFFFFF, 0x80000000] + rng.integers(0, 2 ** 32, 3000).tolist()
    seeds = [0, 0xFFFFFFFF] + rng.integers(0, 2 ** 32, 3000).tolist()
    for v, s in zip(vals, seeds):
        assert lk_hash_vegdahl(np.uint64(v), np.uint64(s)) == _lk_reference(v, s)
        rv = int(f"{v:032b}"[::-1], 2)
        assert reverse_bits32(np.uint64(v)) == rv
        want = int(f"{_lk_reference(rv, s):032b}"[::-1], 2)
        assert fast_owen_scramble(np.uint64(v), np.uint64(s)) == want


@pytest.mark.parametrize("exact", [False, True])
def test_owen_scrambles_are_nested_bijections(exact):
    from tracer.sampling.owen import exact_owen_scramble, fast_owen_scramble
    f = exact_owen_scramble if exact else fast_owen_scramble
    seed = np.uint64(0x1234567)
    v = np.arange(0, 2 ** 12, dtype=np.uint64) << np.uint64(20)      # all 12-bit prefixes
    out = np.array([f(x, seed) for x in v], dtype=np.uint64)
    assert len(np.unique(out >> np.uint64(20))) == 2 ** 12            # bijective on prefixes
    for k in (1, 4, 11):
        # values sharing their top k bits map to values sharing their top k bits
        for group in np.split(v, 2 ** k):
            top = {int(f(x, seed)) >> (32 - k) for x in group}
            assert len(top) == 1


def test_owen_sobol_block_equals_burley_scramble_of_scipy_integers():
    """The renderer's Owen-scrambled Sobol' block (bit-reversed tables, one reversal
    a value) against Burley's definition on scipy's unscrambled integers:
    reverse(LK(reverse(v), seed)) / 2^32, with the per-dimension seed."""
    from tracer.sampling.block import sample_block
    from tracer.sampling.hashing import dim_key
    from tracer.sampling.kernel import randomization_key
    from tracer.sampling.sobol_matrices import sobol_byte_tables, sobol_byte_tables_reversed
    fwd, rev = sobol_byte_tables(), sobol_byte_tables_reversed()
    for x in (fwd[0, 0, 1], fwd[5, 1, 200], fwd[1023, 3, 255], fwd[17, 2, 77]):
        assert int(rev[np.nonzero(fwd == x)][0]) == int(f"{int(x):032b}"[::-1], 2)
    dims = 1024
    eng = qmc.Sobol(dims, scramble=False, bits=32)
    starts = (0, 2 ** 16 - 2, 2 ** 24 + 1000)   # two byte tables, the switch to four at 2^16, the fourth byte
    ctx = make_context("sobol", "owen", seed=11, n=0, width=16, height=16)
    px, py = 5, 9
    key = randomization_key(ctx.ip, px, py)
    out = np.empty(dims)
    for start in starts:
        eng.reset()
        if start:
            eng.fast_forward(start)
        ints = (eng.random(4) * 2.0 ** 32).astype(np.uint64)
        for r in range(4):
            sample_block(*ctx.args, px, py, np.uint64(start + r), 0, dims, key, out)
            for d in (0, 1, 2, 3, 7, 100, 511, 1022, 1023):
                v = int(f"{int(ints[r, d]):032b}"[::-1], 2)
                seed = int(dim_key(np.uint64(key), np.uint64(d))) & 0xFFFFFFFF
                want = int(f"{_lk_reference(v, seed):032b}"[::-1], 2) / 2.0 ** 32
                assert out[d] == min(want, OME32)
