"""Numba entry points the renderer calls (STUB: only `random`; the sampler
library issue replaces the body, keeping these three signatures)."""
import numpy as np
from numba import njit

from .context import IP_SEED

_M64 = np.uint64(0xFFFFFFFFFFFFFFFF)


@njit(cache=True, nogil=True, inline="always")
def _mix64(x):
    # SplitMix64 finaliser (Steele, Lea, Flood 2014).
    x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


@njit(cache=True, nogil=True)
def hashed_uniform(seed, px, py, index, dim):
    """Counter-based uniform in [0, 1) for (seed, pixel, index, dimension)."""
    h = _mix64(np.uint64(seed) * np.uint64(0x9E3779B97F4A7C15) + np.uint64(px))
    h = _mix64(h ^ (np.uint64(py) * np.uint64(0xC2B2AE3D27D4EB4F)))
    h = _mix64(h ^ np.uint64(index))
    h = _mix64(h ^ (np.uint64(dim) * np.uint64(0x165667B19E3779F9)))
    return np.float64(h >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True, nogil=True)
def pixel_sample_index(ip, tu, tf, px, py, j):
    """Sampler-wide index of the j-th sample of pixel (px, py)."""
    return np.uint64(j)


@njit(cache=True, nogil=True)
def sample_value(ip, tu, tf, px, py, index, dim):
    """Value in [0, 1) of dimension `dim` of sample `index` in pixel (px, py).

    Dimensions 0 and 1 are the position inside the pixel.
    """
    return hashed_uniform(ip[IP_SEED], px, py, index, dim)
