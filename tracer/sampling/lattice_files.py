"""Readers of published rank-1 lattices: generating vectors as data.

Pure Python and numpy (no Numba): the ``lattice`` sampler
(:mod:`tracer.sampling.samplers.lattice`, option ``vector=FILE``) reads its
generating vector with these, and they can be used on their own.  A rank-1
lattice rule with modulus n and generating vector a = (a_1, .., a_s) is the
point set {(i a mod n) / n : i = 0, .., n - 1} (Korobov 1959; Sloan and Joe
1994, "Lattice Methods for Multiple Integration").

Formats
-------
``lattice``
    LDData's ``lattice`` format (QMCPy's data repository,
    https://github.com/QMCSoftware/LDData, README "Parameters for ordinary
    lattice rules"), which LatNet Builder also writes (L'Ecuyer, Marion, Godin,
    Puchhammer, "A tool for custom construction of QMC and RQMC point sets",
    MCQMC 2020, output style ``lattice``): a first line starting with
    ``# lattice``; then, not counting comment lines (``#`` to the end of a line
    is a comment), the number of dimensions s, the modulus n, and s lines with
    one coefficient a_j each (j = 1..s).  For an embedded (extensible) rule n
    is a power of 2 and the first 2^k points (in radical-inverse order) are the
    rule with modulus 2^k.
``kuo``
    Frances Kuo's published vectors (https://web.maths.unsw.edu.au/~fkuo/lattice/,
    e.g. ``lattice-32001-1024-1048576.3600``): no header, one line per
    dimension, ``j a_j`` (j = 1, 2, ...) or just ``a_j``.  The modulus is not
    in the file: it is the ``modulus`` argument (Kuo's extensible base-2
    vectors: the largest n of their range, 2^20 for that file).

``shiftmod1`` (:func:`read_shiftmod1`)
    LDData's stored shift modulo 1 (README "Files that contain
    randomizations"): a first line ``# shiftmod1``; then, not counting
    comments, the number of dimensions s and s real numbers in [0, 1), one per
    line: the lattice's point x becomes frac(x + u) (Cranley and Patterson
    1976, with a given shift; the ``lattice`` option ``shiftmod1``).

Errors are one line, ``FILE:LINE: what is wrong``, as :class:`ValueError`.
"""
from __future__ import annotations

import os
from typing import NamedTuple, Optional

import numpy as np

from .construction_files import _ldd_header
from .construction_files import _lines as _text_lines

LDDATA_LATTICE, KUO = "lattice", "kuo"    # the format names (LDData's keyword, Kuo's files)
VECTOR_FORMATS = (LDDATA_LATTICE, KUO)
MAX_MODULUS = 1 << 63          # coefficients are stored as uint64, products taken mod n


class GeneratingVector(NamedTuple):
    """A rank-1 lattice: ``z`` (int64[s], 0 <= z_j < n) and the modulus ``n`` (None when the
    file does not give it: format ``kuo`` without ``modulus``)."""
    z: np.ndarray
    n: Optional[int]


def _lines(path):
    return _text_lines(path, "the generating-vector file", "a generating vector: LDData 'lattice' or Kuo's text")


def _strip(text):
    """The text of a line without its ``#`` comment."""
    return text.split("#", 1)[0].strip()


def _one_int(path, no, text, what):
    toks = _strip(text).split()
    if len(toks) != 1:
        raise ValueError(f"{path}:{no}: expected one integer ({what}), got {len(toks)} values: "
                         f"{_strip(text)!r}")
    if not toks[0].isdigit():
        raise ValueError(f"{path}:{no}: {what}: {toks[0]!r} is not a non-negative integer")
    return int(toks[0])


def _keyword(path, lines):
    """The LDData keyword of the first line (``# lattice`` -> ``lattice``), or None."""
    for _no, text in lines:
        if text.strip():
            t = text.strip()
            if t.startswith("#"):
                words = t[1:].split()
                return words[0].lower() if words else None
            return None
    raise ValueError(f"{path}: the generating-vector file is empty")


def detect_vector_format(path) -> str:
    """``"lattice"`` when the first line is ``# lattice``, ``"kuo"`` when it is a line of integers."""
    lines = _lines(path)
    key = _keyword(path, lines)
    if key == LDDATA_LATTICE:
        return LDDATA_LATTICE
    if key is None:
        return KUO
    raise ValueError(f"{path}:1: a '# {key}' file is not a generating vector (expected '# lattice' "
                     f"(LDData / LatNet Builder) or Kuo's lines 'j z_j')")


def _check_modulus(path, no, n):
    if not 2 <= n <= MAX_MODULUS:
        where = f"{path}:{no}" if no else f"{path}"
        raise ValueError(f"{where}: the modulus n (number of points) must be in [2, 2^63], got {n}")
    return n


def read_lattice(path) -> GeneratingVector:
    """A generating vector and its modulus from an LDData / LatNet Builder ``lattice`` file.

    Raises
    ------
    ValueError
        ``FILE:LINE: ...`` for a first line that is not ``# lattice``, a header
        value that is not one non-negative integer, s < 1, n < 2, a coefficient
        that is not an integer or not below n, fewer or more coefficient lines
        than s; an unreadable or empty file.
    """
    lines = _lines(path)
    key = _keyword(path, lines)
    if key != LDDATA_LATTICE:
        raise ValueError(f"{path}:1: expected the first line '# lattice' (LDData's lattice format), got "
                         f"{lines[0][1].strip()[:40]!r}")
    data = [(no, t) for no, t in lines if _strip(t)]
    if len(data) < 2:
        raise ValueError(f"{path}: expected the number of dimensions s and the modulus n after '# lattice', "
                         f"found {len(data)} value line(s)")
    s = _one_int(path, data[0][0], data[0][1], "the number of dimensions s")
    if s < 1:
        raise ValueError(f"{path}:{data[0][0]}: the number of dimensions s must be >= 1, got {s}")
    n = _check_modulus(path, data[1][0], _one_int(path, data[1][0], data[1][1], "the modulus n"))
    rows = data[2:]
    if len(rows) != s:
        no = rows[s][0] if len(rows) > s else (rows[-1][0] if rows else data[1][0])
        raise ValueError(f"{path}:{no}: the header says s = {s} dimensions (line {data[0][0]}), the file "
                         f"gives {len(rows)} coefficient line(s)")
    z = []
    for j, (no, text) in enumerate(rows, start=1):
        a = _one_int(path, no, text, f"coefficient a_{j}")
        if a >= n:
            raise ValueError(f"{path}:{no}: coefficient a_{j} = {a} is not below the modulus n = {n}")
        z.append(a)
    return GeneratingVector(np.array(z, dtype=np.uint64).astype(np.int64), n)


def read_shiftmod1(path) -> np.ndarray:
    """A shift modulo 1 from an LDData ``shiftmod1`` file: ``# shiftmod1``, s, then s reals in [0, 1).

    Returns
    -------
    ndarray of float64, shape (s,)
        u_1 .. u_s, each the float64 nearest to the file's decimal (Python's ``float``).

    Raises
    ------
    ValueError
        ``FILE:LINE: ...`` for a first line that is not ``# shiftmod1``, s that is not one
        integer >= 1, a value that is not one real number or not in [0, 1), fewer or more
        value lines than s; an unreadable or empty file.
    """
    lines = _text_lines(path, "the shift file", "LDData shiftmod1")
    (s,), nos, rows = _ldd_header(path, lines, "shiftmod1", "LDData's shift modulo 1",
                                  ("the number of dimensions s",), "s")
    if s < 1:
        raise ValueError(f"{path}:{nos[0]}: the number of dimensions s must be >= 1, got {s}")
    if len(rows) != s:
        no = rows[s][0] if len(rows) > s else (rows[-1][0] if rows else nos[0])
        raise ValueError(f"{path}:{no}: the header says s = {s} dimensions (line {nos[0]}), the file gives "
                         f"{len(rows)} shift line(s)")
    out = np.empty(s, dtype=np.float64)
    for j, (no, toks) in enumerate(rows):
        try:
            if len(toks) != 1 or "_" in toks[0]:
                raise ValueError
            u = float(toks[0])
        except ValueError:
            raise ValueError(f"{path}:{no}: expected one real number (the shift of dimension {j + 1}), got "
                             f"{' '.join(toks)!r}") from None
        if not 0.0 <= u < 1.0:                  # NaN fails too
            raise ValueError(f"{path}:{no}: dimension {j + 1}: the shift {toks[0]} is not in [0, 1)")
        out[j] = u
    return out


def read_kuo(path, modulus=None) -> GeneratingVector:
    """A generating vector from Kuo's text (lines ``j a_j`` or ``a_j``).

    Parameters
    ----------
    path : str or os.PathLike
    modulus : int, optional
        The modulus n; every a_j must be below it.  None: returned as ``n = None``.

    Raises
    ------
    ValueError
        ``FILE:LINE: ...`` for a token that is not an integer, a line with
        more than two values, j out of order (1, 2, ...), a coefficient not
        below the modulus, lines mixing the one- and two-column layouts.
    """
    if modulus is not None:
        _check_modulus(path, None, modulus)
    rows = [(no, _strip(t).split()) for no, t in _lines(path) if _strip(t)]
    if not rows:
        raise ValueError(f"{path}: no generating vector found (expected lines 'j z_j')")
    cols = len(rows[0][1])
    z = []
    for j, (no, toks) in enumerate(rows, start=1):
        if len(toks) not in (1, 2) or len(toks) != cols:
            raise ValueError(f"{path}:{no}: expected {'j z_j' if cols == 2 else 'z_j'} ({cols} integer(s), as "
                             f"on line {rows[0][0]}), got {len(toks)} value(s)")
        for tok in toks:
            if not tok.isdigit():
                raise ValueError(f"{path}:{no}: {tok!r} is not a non-negative integer")
        if cols == 2 and int(toks[0]) != j:
            raise ValueError(f"{path}:{no}: dimension {toks[0]} out of order: expected dimension {j}")
        a = int(toks[-1])
        if modulus is not None and a >= modulus:
            raise ValueError(f"{path}:{no}: coefficient z_{j} = {a} is not below the modulus n = {modulus}")
        if a >= MAX_MODULUS:
            raise ValueError(f"{path}:{no}: coefficient z_{j} = {a} is not below 2^63")
        z.append(a)
    return GeneratingVector(np.array(z, dtype=np.int64), modulus)


def read_vector(path, format=None, modulus=None) -> GeneratingVector:
    """A generating vector from a file in one of :data:`VECTOR_FORMATS`.

    Parameters
    ----------
    path : str or os.PathLike
    format : {"lattice", "kuo"} or None
        None (or ``"auto"``): :func:`detect_vector_format`.
    modulus : int, optional
        The modulus for the ``kuo`` format (the ``lattice`` format gives its own;
        a different one is refused).

    Returns
    -------
    GeneratingVector
        ``z`` read-only (cached per file, modification time and size, and arguments).
    """
    path = os.fspath(path)
    try:
        st = os.stat(path)
        key = (os.path.abspath(path), st.st_mtime_ns, st.st_size, format, modulus)
    except OSError:
        key = None
    if key is not None and key in _CACHE:
        return _CACHE[key]
    if format in (None, "auto"):
        format = detect_vector_format(path)
    if format not in VECTOR_FORMATS:
        raise ValueError(f"{path}: unknown generating-vector format {format!r}; valid: "
                         f"{', '.join(VECTOR_FORMATS)} (or auto)")
    if format == LDDATA_LATTICE:
        out = read_lattice(path)
        if modulus is not None and int(modulus) != out.n:
            raise ValueError(f"{path}: the file gives the modulus n = {out.n}; modulus={modulus} differs "
                             f"(leave it out for a 'lattice' file)")
    else:
        out = read_kuo(path, modulus)
    out.z.flags.writeable = False
    if key is not None:
        if len(_CACHE) >= 8:
            _CACHE.pop(next(iter(_CACHE)))
        _CACHE[key] = out
    return out


_CACHE: dict = {}

