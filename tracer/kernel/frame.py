"""Orthonormal bases (Duff et al., "Building an Orthonormal Basis, Revisited", JCGT 6(1), 2017)."""
import math

from numba import njit


@njit(cache=True, nogil=True, inline="always")
def orthonormal_basis(n):
    """Tangent vectors (s, t) with (s, t, n) right-handed and orthonormal, for a unit ``n``.

    Branchless in the sign of n.z (copysign, so n.z = -0.0 is handled: a plain
    sign() would be 0 there and give NaNs)."""
    sign = math.copysign(1.0, n[2])
    a = -1.0 / (sign + n[2])
    b = n[0] * n[1] * a
    s = (1.0 + sign * n[0] * n[0] * a, sign * b, -sign * n[0])
    t = (b, sign + n[1] * n[1] * a, -n[1])
    return s, t


@njit(cache=True, nogil=True, inline="always")
def to_local(v, s, t, n):
    return (v[0] * s[0] + v[1] * s[1] + v[2] * s[2],
            v[0] * t[0] + v[1] * t[1] + v[2] * t[2],
            v[0] * n[0] + v[1] * n[1] + v[2] * n[2])


@njit(cache=True, nogil=True, inline="always")
def to_world(v, s, t, n):
    return (v[0] * s[0] + v[1] * t[0] + v[2] * n[0],
            v[0] * s[1] + v[1] * t[1] + v[2] * n[1],
            v[0] * s[2] + v[1] * t[2] + v[2] * n[2])
