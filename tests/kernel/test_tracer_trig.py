"""sin_cos_2pi against the exact values: long-double numpy (80-bit on x86,
64-bit mantissa, so its own error is 2^-11 of a float64 ulp), the exact
octant points, and the symmetries the octant reduction relies on."""
import math

import numpy as np
import pytest
from numba import njit

from tracer.kernel.trig import COS_COEFFS, SIN_COEFFS, sin_cos_2pi

TWO_PI_LONG = np.longdouble("6.28318530717958647692528676655900576839")


@njit(cache=True)
def _many(u):
    s = np.empty(u.size)
    c = np.empty(u.size)
    for i in range(u.size):
        s[i], c[i] = sin_cos_2pi(u[i])
    return s, c


def _exact(u):
    x = np.asarray(u, np.longdouble) * TWO_PI_LONG
    return np.sin(x), np.cos(x)


@pytest.mark.skipif(np.finfo(np.longdouble).nmant < 60, reason="needs an extended-precision long double")
def test_within_two_ulps_of_one_everywhere_in_the_turn():
    rng = np.random.default_rng(20261215)
    u = np.concatenate([rng.random(200_000), (np.arange(2 ** 12) + 0.5) / 2 ** 12,
                        [0.0, 2.0 ** -40, 1e-300, np.nextafter(1.0, 0.0), np.nextafter(0.125, 0.0)]])
    s, c = _many(u)
    es, ec = _exact(u)
    ulp_of_one = np.spacing(1.0)
    # Absolute error: sin and cos are at most 1, and near their zeros a relative bound would
    # ask for more than the argument 2 pi u itself carries.
    assert float(np.max(np.abs(s - es))) <= 2 * ulp_of_one
    assert float(np.max(np.abs(c - ec))) <= 2 * ulp_of_one
    # libm's sin(2 pi u) for comparison: the rounding of 2 pi u alone costs it up to 2pi ulps of u.
    assert np.max(np.abs(np.sin(2 * np.pi * u) - es)) > np.max(np.abs(s - es))


@pytest.mark.parametrize("k", range(9))
def test_exact_at_the_octant_points(k):
    u = k / 8.0
    s, c = sin_cos_2pi(u)
    if k % 2 == 0:
        exact = [(0.0, 1.0), (1.0, 0.0), (0.0, -1.0), (-1.0, 0.0)][(k // 2) % 4]
        assert (s, c) == exact
    else:
        h = math.sqrt(0.5)
        assert abs(abs(s) - h) <= 1.2e-16 and abs(abs(c) - h) <= 1.2e-16
        assert (s > 0) == (k % 8 in (1, 3)) and (c > 0) == (k % 8 in (1, 7))


def test_symmetries_of_the_octant_reduction():
    rng = np.random.default_rng(7)
    u = rng.random(10_000) / 8.0              # first octant
    s, c = _many(u)
    # Mirror about pi/4: sin(pi/2 - x) = cos x, exactly (the same polynomial of the same rest angle)
    # wherever 1/4 - u and u mirror to the same fraction, i.e. for u a multiple of 2^-52.
    u_m = np.floor(u * 2.0 ** 52) / 2.0 ** 52
    s1, c1 = _many(u_m)
    s2, c2 = _many(0.25 - u_m)
    np.testing.assert_array_equal(s2, c1)
    np.testing.assert_array_equal(c2, s1)
    # A quarter turn rotates (sin, cos) -> (cos, -sin), exactly (u + 1/4 is exact for these u).
    s3, c3 = _many(u_m + 0.25)
    np.testing.assert_array_equal(s3, c1)
    np.testing.assert_array_equal(c3, -s1)
    assert float(np.max(np.abs(s * s + c * c - 1.0))) <= 4 * np.spacing(1.0)


def test_coefficients_are_the_taylor_series_and_the_truncation_is_below_half_an_ulp():
    assert SIN_COEFFS[0] == 1.0 and COS_COEFFS[0] == 1.0
    assert SIN_COEFFS[1] == -1.0 / 6.0 and COS_COEFFS[1] == -0.5
    x = math.pi / 4.0
    first_dropped_sin = x ** (2 * len(SIN_COEFFS) + 1) / math.factorial(2 * len(SIN_COEFFS) + 1)
    first_dropped_cos = x ** (2 * len(COS_COEFFS)) / math.factorial(2 * len(COS_COEFFS))
    assert first_dropped_sin / math.sin(x) < 0.5 * np.spacing(1.0)
    assert first_dropped_cos / math.cos(x) < 0.5 * np.spacing(1.0)
