"""Sobol' (0, s)-sequence in base 2 with Joe–Kuo direction numbers (``sobol_matrices``):
the construction shared by the ``sobol``, ``padded`` and ``zsobol`` samplers.

``sobol_u32(index)``: the XOR of the columns v_k of dimension d for the set bits
k of the index (natural order, pbrt's convention).  The ``sobol`` sampler
evaluates it at the Gray code i ^ (i >> 1) of its sample index i, in the
renderer and in ``points()`` alike, which is scipy's enumeration order
(``points("sobol", ..., randomize="none")`` equals
``scipy.stats.qmc.Sobol(scramble=False)`` bit for bit); both orders give the
same point set for every aligned block of 2^m indices.

Global mapping (pbrt-v3 §7.7 ``SobolSampler``, "interval to index"): with an
image scale 2^m >= max(width, height), dimensions 0 and 1 scaled by 2^m tell
the pixel.  Dimension 0 is the identity matrix (van der Corput), dimension 1's
top m digits are C1[:m, :] · i.  The low 2m index bits are found by solving
the 2m×2m GF(2) system of those digits (we invert it in Python once per
context; it is invertible because dims 0, 1 form a (0, 2)-sequence), the
higher bits are the pixel-sample number j, whose contribution to dimension 1's
top digits is XOR-ed out first.  Indices are limited to 2^32, i.e.
spp · 4^m <= 2^32.  The in-pixel offset is the fractional part of u · 2^m,
taken exactly on the 32-bit integer.
"""
import numpy as np
from numba import njit

from .context import IP_A, IP_TU_AUX, IP_TU_SOBOL
from .hashing import M32


@njit(cache=True, nogil=True, inline="always")
def sobol_u32_tables(tu, off, dim, index):
    """As :func:`sobol_u32` with the byte tables of ``sobol_byte_tables`` at ``off``
    (index < 2^32): four lookups, or two for an index < 2^16 (a pixel's first
    65536 samples), whose high bytes select entry 0 of their tables, 0, the XOR
    identity."""
    i = np.uint64(index)
    base = off + dim * 1024
    low = (np.uint64(tu[base + (i & np.uint64(255))])
           ^ np.uint64(tu[base + 256 + ((i >> np.uint64(8)) & np.uint64(255))]))
    if i < np.uint64(65536):
        return low
    return (low ^ np.uint64(tu[base + 512 + ((i >> np.uint64(16)) & np.uint64(255))])
            ^ np.uint64(tu[base + 768 + ((i >> np.uint64(24)) & np.uint64(255))]))


@njit(cache=True, nogil=True, inline="always")
def sobol_u32(tu, off, dim, index):
    """Dimension ``dim`` of Sobol' point ``index`` (< 2^32) as a 32-bit integer."""
    v = np.uint64(0)
    i = np.uint64(index)
    base = off + dim * 32
    k = 0
    while i != np.uint64(0):
        if i & np.uint64(1):
            v ^= np.uint64(tu[base + k])
        i >>= np.uint64(1)
        k += 1
    return v


@njit(cache=True, nogil=True, inline="always")
def sobol_global_index(ip, tu, px, py, j):
    """Index of the j-th sample of pixel (px, py) of the global Sobol' sequence."""
    m = ip[IP_A]
    if m == 0:
        return np.uint64(j)
    off = ip[IP_TU_SOBOL]
    inv = ip[IP_TU_AUX]
    m2 = 2 * m
    frame = np.uint64(j)
    # Dimension 1's top m digits receive the frame bits through columns 2m + c.
    delta = np.uint64(0)
    c = 0
    f = frame
    while f != np.uint64(0):
        if f & np.uint64(1):
            delta ^= np.uint64(tu[off + 32 + m2 + c]) >> np.uint64(32 - m)
        f >>= np.uint64(1)
        c += 1
    x = np.uint64(px)
    y = np.uint64(py) ^ delta
    low = np.uint64(0)
    for r in range(m):
        # target digit r of dim 0 = bit (m-1-r) of x, of dim 1 = bit (m-1-r) of y
        if (x >> np.uint64(m - 1 - r)) & np.uint64(1):
            low ^= np.uint64(tu[inv + r])
        if (y >> np.uint64(m - 1 - r)) & np.uint64(1):
            low ^= np.uint64(tu[inv + m + r])
    return (frame << np.uint64(m2)) | low


@njit(cache=True, nogil=True, inline="always")
def sobol_in_pixel_u32(v, m):
    """Fractional part of (v / 2^32) · 2^m as a 32-bit integer (exact)."""
    return (np.uint64(v) << np.uint64(m)) & M32


def global_inverse_columns(matrices: np.ndarray, m: int) -> np.ndarray:
    """Columns of the inverse of the 2m×2m digit system (see module doc), uint32[2m].

    Row r < m: digit r of dim 0 (= index bit r); row m + r: digit r of dim 1.
    Column j of the inverse, as a bit mask over index bits, is what to XOR into
    the index when target digit j is 1.
    """
    n = 2 * m
    rows = []
    for r in range(m):
        rows.append(1 << r)
    for r in range(m):
        mask = 0
        for k in range(n):
            if (int(matrices[1, k]) >> (31 - r)) & 1:
                mask |= 1 << k
        rows.append(mask)
    # Gauss–Jordan on [A | I] over GF(2); A x = t  ->  x = A^-1 t.
    aug = [(rows[r], 1 << r) for r in range(n)]
    for col in range(n):
        piv = next((r for r in range(col, n) if (aug[r][0] >> col) & 1), None)
        if piv is None:
            raise RuntimeError("Sobol' dims 0/1 digit system is singular")
        aug[col], aug[piv] = aug[piv], aug[col]
        for r in range(n):
            if r != col and (aug[r][0] >> col) & 1:
                aug[r] = (aug[r][0] ^ aug[col][0], aug[r][1] ^ aug[col][1])
    # Now row k of A^-1 is aug[k][1]: index bit k = parity(aug[k][1] & t).
    cols = np.zeros(n, dtype=np.uint32)
    for j in range(n):
        c = 0
        for k in range(n):
            if (aug[k][1] >> j) & 1:
                c |= 1 << k
        cols[j] = c
    return cols


@njit(cache=True, nogil=True, inline="always")
def gray_code(i):
    i = np.uint64(i)
    return i ^ (i >> np.uint64(1))


@njit(cache=True, nogil=True, inline="always")
def inverse_gray_code(g):
    """The index i with gray_code(i) == g (prefix XOR)."""
    g = np.uint64(g)
    g ^= g >> np.uint64(1)
    g ^= g >> np.uint64(2)
    g ^= g >> np.uint64(4)
    g ^= g >> np.uint64(8)
    g ^= g >> np.uint64(16)
    g ^= g >> np.uint64(32)
    return g
