"""Index shuffles that keep every power-of-two prefix [0, 2^m) of a sequence as a set.

Used to decorrelate dimension pairs that read the same 2-D sequence when only its
prefixes (not every aligned block) are nets, as for pmj02 (Christensen, Kensler,
Kilpatrick 2018): a Burley (2020) nested shuffle of the whole index would map a
prefix onto some other aligned block.
"""
import numpy as np
from numba import njit

from .hashing import M32
from .owen import shuffle_index

_OCTAVE_MIX = np.uint64(0x9E3779B97F4A7C15)


@njit(cache=True, nogil=True, inline="always")
def octave_shuffle(index, seed):
    """Shuffle ``index`` inside its octave [2^h, 2^(h+1)) (indices 0 and 1 stay): a
    nested (Owen) scramble of its h low bits, one seed per octave.  Every prefix
    [0, 2^m) maps onto itself, so it stays the same point set."""
    i = np.uint64(index)
    if i <= np.uint64(1):
        return i
    h = np.uint64(0)
    while (i >> (h + np.uint64(1))) != np.uint64(0):
        h += np.uint64(1)
    top = np.uint64(1) << h
    low = shuffle_index(i - top, (np.uint64(seed) ^ (h * _OCTAVE_MIX)) & M32, top - np.uint64(1))
    return top | low
