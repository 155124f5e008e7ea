"""Faure's deterministic digit permutations sigma_b (Faure 1992, "Good permutations
for extreme discrepancy", J. Number Theory 42), as in the course:

* sigma_2 = (0, 1);
* b even: sigma_b = (2 sigma_{b/2}, 2 sigma_{b/2} + 1);
* b odd:  take sigma_{b-1}, increment every value >= (b-1)/2 and insert (b-1)/2
  in the middle.

``faure_permutation(b)`` builds the whole permutation (Python, for tables and
tests); ``faure_element(b, d)`` evaluates sigma_b(d) in Numba without tables by
walking the recursion down and applying the value maps on the way back up.
"""
import numpy as np
from numba import njit


def faure_permutation(b: int) -> np.ndarray:
    """sigma_b as an int64 array of length b (b >= 1)."""
    if b < 1:
        raise ValueError(f"Faure permutation needs a base >= 1, got {b}")
    if b == 1:
        return np.zeros(1, dtype=np.int64)
    if b == 2:
        return np.array([0, 1], dtype=np.int64)
    if b % 2 == 0:
        h = faure_permutation(b // 2)
        return np.concatenate([2 * h, 2 * h + 1])
    c = (b - 1) // 2
    p = faure_permutation(b - 1)
    p = np.where(p >= c, p + 1, p)
    return np.concatenate([p[:c], [c], p[c:]]).astype(np.int64)


@njit(cache=True, nogil=True)
def faure_element(base, digit):
    """sigma_base(digit) (uint64), by the recursive rule; O(log base) steps."""
    b = np.uint64(base)
    d = np.uint64(digit)
    # Walk down recording, per level, the kind of step (bit in `odd_mask`) and,
    # for even levels, the half the digit was in (bit in `half_mask`).  A digit
    # equal to the middle of an odd level terminates with value (b-1)/2.
    odd_mask = np.uint64(0)
    half_mask = np.uint64(0)
    depth = 0
    value = np.uint64(0)
    found = False
    while b > np.uint64(2):
        if b & np.uint64(1):
            c = (b - np.uint64(1)) >> np.uint64(1)
            odd_mask |= np.uint64(1) << np.uint64(depth)
            if d == c:
                value = c
                found = True
                depth += 1
                b = b - np.uint64(1)
                break
            if d > c:
                d -= np.uint64(1)
            b = b - np.uint64(1)
        else:
            h = b >> np.uint64(1)
            if d >= h:
                half_mask |= np.uint64(1) << np.uint64(depth)
                d -= h
            b = h
        depth += 1
    if not found:
        value = d                       # sigma_2 and sigma_1 are identities
    else:
        depth -= 1                       # the terminating level produced `value`
    # Walk back up: rebuild each level's base from its child and map the value.
    # Levels below `depth` (exclusive) are re-applied from the deepest upwards.
    # Recompute the base at each level going down again (bases are deterministic).
    for lev in range(depth - 1, -1, -1):
        bl = np.uint64(base)
        for _ in range(lev):
            if bl & np.uint64(1):
                bl = bl - np.uint64(1)
            else:
                bl = bl >> np.uint64(1)
        if (odd_mask >> np.uint64(lev)) & np.uint64(1):
            c = (bl - np.uint64(1)) >> np.uint64(1)
            if value >= c:
                value += np.uint64(1)
        else:
            value = value * np.uint64(2) + ((half_mask >> np.uint64(lev)) & np.uint64(1))
    return value
