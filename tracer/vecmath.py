"""Small 3-vector helpers on tuples for the Numba kernels (inlined by LLVM)."""
import math

from numba import njit

_JIT = dict(cache=True, nogil=True, inline="always")


@njit(**_JIT)
def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@njit(**_JIT)
def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@njit(**_JIT)
def mul(a, s):
    return (a[0] * s, a[1] * s, a[2] * s)


@njit(**_JIT)
def hadamard(a, b):
    return (a[0] * b[0], a[1] * b[1], a[2] * b[2])


@njit(**_JIT)
def madd(a, b, s):
    """a + b * s"""
    return (a[0] + b[0] * s, a[1] + b[1] * s, a[2] + b[2] * s)


@njit(**_JIT)
def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(**_JIT)
def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(**_JIT)
def length(a):
    return math.sqrt(dot(a, a))


@njit(**_JIT)
def normalize(a):
    inv = 1.0 / math.sqrt(dot(a, a))
    return (a[0] * inv, a[1] * inv, a[2] * inv)


@njit(**_JIT)
def neg(a):
    return (-a[0], -a[1], -a[2])


@njit(**_JIT)
def max_component(a):
    return max(a[0], max(a[1], a[2]))


@njit(**_JIT)
def row3(arr, i):
    """Row i of an (N, 3) array as a tuple."""
    return (arr[i, 0], arr[i, 1], arr[i, 2])


@njit(**_JIT)
def luminance(c):
    # Rec.709 luminance weights.
    return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
