"""Sobol' generator matrices (Joe–Kuo direction numbers), derived from scipy.

No table is copied into the repository.  At first use we read the first 2^16
points of ``scipy.stats.qmc.Sobol(d, scramble=False, bits=32)`` (public API).
scipy enumerates in Gray-code order, so the point at index 2^(k+1) - 1 (Gray
code 2^k) *is* the direction number v_k of every dimension, k = 0..15.  The
remaining columns k = 16..31 follow from the Bratley–Fox / Joe–Kuo recurrence

    m_k = 2 a_1 m_{k-1} ^ 4 a_2 m_{k-2} ^ ... ^ 2^(s-1) a_{s-1} m_{k-s+1} ^ 2^s m_{k-s} ^ m_{k-s}

(v_k = m_k << (31 - k)), whose degree s and coefficients a_i (the primitive
polynomial) we recover from m_0..m_15: for each candidate degree the a_i are
determined bit by bit from m_s, and the smallest degree that reproduces all the
known m_k is taken (dimensions < 1111 have degree <= 13, so at least three
known m_k check every recovered polynomial; a test also compares with scipy at
indices up to 2^20).  The result is cached as .npy in ``$SAMPLING_LAB_TABLES_DIR``
or ``$XDG_CACHE_HOME/sampling-lab/tables`` (default ``~/.cache/sampling-lab/tables``);
without a writable cache it is rebuilt once per process (~1 s).

Layout: ``uint32[dims, 32]``, row ``d`` holds v_0..v_31 of dimension ``d`` with
bit 31 the most significant output digit.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from numba import njit

from .hashing import reverse_bits32

SOBOL_MAX_DIMS = 1024
SOBOL_BITS = 32
_KNOWN = 16          # columns read directly from scipy points
_CACHE_NAME = f"sobol_matrices_joe_kuo_{SOBOL_MAX_DIMS}x{SOBOL_BITS}_v1.npy"
_matrices = None


def _cache_dir() -> Path:
    if os.environ.get("SAMPLING_LAB_TABLES_DIR"):
        return Path(os.environ["SAMPLING_LAB_TABLES_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "sampling-lab" / "tables"


def _known_columns(dims: int) -> np.ndarray:
    """v_0..v_15 (as 32-bit integers) for every dimension, from scipy's points."""
    from scipy.stats import qmc
    eng = qmc.Sobol(dims, scramble=False, bits=SOBOL_BITS)
    want = {(1 << (k + 1)) - 1: k for k in range(_KNOWN)}
    cols = np.zeros((dims, _KNOWN), dtype=np.uint64)
    chunk = 4096
    done = 0
    total = 1 << _KNOWN
    while done < total:
        pts = eng.random(chunk)
        for row, k in [(idx - done, k) for idx, k in want.items() if done <= idx < done + chunk]:
            cols[:, k] = np.round(pts[row] * 2.0 ** SOBOL_BITS).astype(np.uint64)
        done += chunk
    return cols


def _recover_recurrence(m: list[int]):
    """Degree s and coefficients a_1..a_{s-1} reproducing the direction integers m."""
    known = len(m)
    for s in range(1, known - 1):
        r = m[s] ^ (m[0] << s) ^ m[0]
        a = [0] * s                      # a[i] for i = 1..s-1
        acc = 0
        for i in range(1, s):
            bit = ((r ^ acc) >> i) & 1
            a[i] = bit
            if bit:
                acc ^= m[s - i] << i
        ok = True
        for k in range(s, known):
            if _next_m(m, k, s, a) != m[k]:
                ok = False
                break
        if ok:
            return s, a
    raise RuntimeError("could not recover a Sobol' recurrence from scipy's points")


def _next_m(m, k, s, a):
    v = (m[k - s] << s) ^ m[k - s]
    for i in range(1, s):
        if a[i]:
            v ^= m[k - i] << i
    return v


def build_matrices(dims: int = SOBOL_MAX_DIMS) -> np.ndarray:
    """Derive the generator matrices ``uint32[dims, 32]`` (see module doc)."""
    known = _known_columns(dims)
    out = np.zeros((dims, SOBOL_BITS), dtype=np.uint64)
    for d in range(dims):
        # m_k: the k+1 top bits of v_k.
        m = [int(known[d, k]) >> (SOBOL_BITS - 1 - k) for k in range(_KNOWN)]
        if d == 0:
            mm = [1] * SOBOL_BITS        # van der Corput: identity matrix
        else:
            s, a = _recover_recurrence(m)
            mm = list(m)
            for k in range(_KNOWN, SOBOL_BITS):
                mm.append(_next_m(mm, k, s, a))
        for k in range(SOBOL_BITS):
            out[d, k] = mm[k] << (SOBOL_BITS - 1 - k)
    if np.any(out >= (1 << SOBOL_BITS)):
        raise RuntimeError("Sobol' direction numbers overflow 32 bits")
    return out.astype(np.uint32)


def sobol_matrices() -> np.ndarray:
    """The cached generator matrices, ``uint32[SOBOL_MAX_DIMS, 32]`` (read-only)."""
    global _matrices
    if _matrices is not None:
        return _matrices
    path = _cache_dir() / _CACHE_NAME
    mats = None
    try:
        if path.is_file():
            mats = np.load(path, allow_pickle=False)
            if mats.shape != (SOBOL_MAX_DIMS, SOBOL_BITS) or mats.dtype != np.uint32:
                mats = None
    except (OSError, ValueError):
        mats = None
    if mats is None:
        mats = build_matrices(SOBOL_MAX_DIMS)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_suffix(f".tmp{os.getpid()}.npy")
            np.save(tmp, mats)
            os.replace(tmp, path)
        except OSError:
            pass
    mats.setflags(write=False)
    _matrices = mats
    return mats


_byte_tables = None


def sobol_byte_tables() -> np.ndarray:
    """Per-dimension lookup tables ``uint32[dims, 4, 256]``: entry [d, b, x] is the
    XOR of the columns 8b..8b+7 of dimension d selected by the bits of x, so a
    32-bit index needs four lookups instead of a 32-step bit loop."""
    global _byte_tables
    if _byte_tables is None:
        mats = sobol_matrices().astype(np.uint32)
        dims = mats.shape[0]
        t = np.zeros((dims, 4, 256), dtype=np.uint32)
        for b in range(4):
            for k in range(8):
                w = 1 << k
                t[:, b, w:2 * w] = t[:, b, :w] ^ mats[:, 8 * b + k][:, None]
        t.setflags(write=False)
        _byte_tables = t
    return _byte_tables


_reversed_byte_tables = None


@njit(cache=True, nogil=True)
def _reverse_entries(flat, out):
    """out[i] = reverse_bits32(flat[i]) (the kernels' own bit reversal)."""
    for i in range(flat.size):
        out[i] = reverse_bits32(np.uint64(flat[i]))


def sobol_byte_tables_reversed() -> np.ndarray:
    """:func:`sobol_byte_tables` with every entry bit-reversed: the lookups then give
    the bit-reversed Sobol' integer (reversal commutes with XOR), which is what a
    hash-based Owen scramble works on (Burley 2020), one reversal fewer a value."""
    global _reversed_byte_tables
    if _reversed_byte_tables is None:
        fwd = sobol_byte_tables()
        t = np.empty_like(fwd)
        _reverse_entries(fwd.reshape(-1), t.reshape(-1))
        t.setflags(write=False)
        _reversed_byte_tables = t
    return _reversed_byte_tables
