"""Sine and cosine of a full turn's fraction, 2 pi u, without a libm call.

Every azimuth a sampler draws is phi = 2 pi u with u in [0, 1) (cosine-weighted
hemisphere, cones, the GGX visible-normal disk).  ``math.sin``/``math.cos`` of
it compile to a call of libm's ``sincos``: its general range reduction, and the
call itself, which makes the caller save every vector register it holds (all
are caller-saved in the System V ABI) -- about 6 % of a Cornell-box render.

:func:`sin_cos_2pi` reduces the argument exactly in u instead: 8 u splits into
the octant k (its integer part) and the fraction f (exact: multiplying by 8 and
subtracting an integer below it lose no bits), so phi = k pi / 4 + f pi / 4
with the rest angle x = f pi / 4 (or (1 - f) pi / 4, mirrored, in the odd
octants) in [0, pi / 4], where the Taylor polynomials of sin and cos --
truncated where the next term is below half an ulp (x^17 / 17! < 6.3e-17
relative to sin(pi / 4); x^18 / 18! < 2e-18) -- are evaluated by Horner's rule,
then placed by the octant's symmetries (Cody and Waite, "Software Manual for the
Elementary Functions", 1980, ch. 8: reduction to the first octant).  The
result is within a few ulps of the exact value; at the octant boundaries it is
exact (sin 0 = 0, cos 0 = 1, sin(pi / 2) = 1, cos(pi / 2) = 0, ...).
"""
import math

from numba import njit

_JIT = dict(cache=True, nogil=True, inline="always")

QUARTER_PI = math.pi / 4.0
# Taylor coefficients (-1)^k / (2k+1)! and (-1)^k / (2k)!, derived here rather than written out.
SIN_COEFFS = tuple((-1.0) ** k / math.factorial(2 * k + 1) for k in range(8))    # x .. x^15
COS_COEFFS = tuple((-1.0) ** k / math.factorial(2 * k) for k in range(9))        # 1 .. x^16


@njit(**_JIT)
def _horner(z, coeffs):
    """sum_k coeffs[k] z^k by Horner's rule (``coeffs`` a tuple, lowest power first)."""
    acc = 0.0
    for k in range(len(coeffs) - 1, -1, -1):
        acc = acc * z + coeffs[k]
    return acc


@njit(**_JIT)
def _sin_cos_octant(x):
    """(sin x, cos x) for 0 <= x <= pi / 4 (the Taylor polynomials in x^2)."""
    z = x * x
    return x * _horner(z, SIN_COEFFS), _horner(z, COS_COEFFS)


@njit(**_JIT)
def sin_cos_2pi(u):
    """(sin(2 pi u), cos(2 pi u)) for u in [0, 1) (also for u = 1 and any u in
    [0, 2^50), where 8 u and its fraction stay exact; the octant is taken modulo 8).

    Parameters
    ----------
    u : float
        The fraction of a turn.

    Returns
    -------
    (float, float)
        Sine and cosine, each within a few ulps of the exact value.

    Examples
    --------
    >>> sin_cos_2pi(0.125)        # pi / 4
    (0.7071067811865476, 0.7071067811865475)
    """
    t = 8.0 * u
    k = math.floor(t)
    f = t - k                       # exact
    octant = int(k) & 7
    if octant & 1:
        # Odd octant: the angle is (octant + 1) pi / 4 - (1 - f) pi / 4; mirror about its end.
        c, s = _sin_cos_octant((1.0 - f) * QUARTER_PI)
    else:
        s, c = _sin_cos_octant(f * QUARTER_PI)
    # (s, c) are now sin and cos of phi minus the quadrant's multiple of pi / 2; rotate.
    quadrant = octant >> 1
    if quadrant == 0:
        return s, c
    if quadrant == 1:
        return c, -s
    if quadrant == 2:
        return -s, -c
    return -c, s
