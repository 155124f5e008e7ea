"""The generator matrices and lattice vectors of the built-in samplers, and their quality:
``tracer.t_value`` (exact t of every projection of a digital net) and ``tracer.p_alpha``
(the figure of merit of a rank-1 lattice), computed by :mod:`tracer.base.t_values`.

Which samplers are digital nets here, and where their matrices come from (each
sampler's own construction code, so the t is the t of what it renders):

* ``sobol``: the Joe–Kuo matrices of :func:`tracer.sampling.samplers.digital_net.default_matrices`
  (base 2, 1024 dimensions, 32 columns).  The sampler enumerates in Gray-code
  order (scipy's), which permutes the indices inside every aligned block of
  2^m: the first 2^m points are the same set as in natural order, so the t of
  the natural-order matrices is the t of the sampler's first 2^m points.
* ``digital-net``: its matrices from its options (``matrices``, ``format``,
  ``base``), read by its own :func:`~tracer.sampling.samplers.digital_net.load_matrices`.
* ``faure-sequence``: P^j mod b (:func:`~tracer.sampling.samplers.faure_sequence.generator_matrices`),
  the b coordinates of its base.
* ``larcher-pillichshammer``: its three matrices for N = 2^m points (i / N: the
  reversed identity; Larcher–Pillichshammer: ones on and above the diagonal;
  Grünschloß–Keller: the sampler's own 32 columns); dimensions beyond 3 are
  triples of the same net at permuted indices, not one digital net, and refused.
* ``hammersley``: dimensions 0 (i / N) and 1 (van der Corput, base 2) only.

Every digital randomization of these samplers (Owen, LMS, digit shifts,
digit permutations) keeps each elementary interval's count, so the t of the
unrandomized matrices is the t of every such randomization; Cranley–Patterson
shifts do not keep it.  Lattice: ``lattice`` (Korobov vector a = 233 modulo
n = 2^m, which the radical-inverse order makes the first 2^m points; or the
Fibonacci vector for n a Fibonacci number).
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np

from ..base import t_values
from . import catalogue
from .sampler_text import read_sampler

__all__ = ["DIGITAL_NETS", "LATTICES", "generator_matrices", "lattice_vector", "t_value", "p_alpha", "TValues"]

DIGITAL_NETS = ("sobol", "digital-net", "faure-sequence", "larcher-pillichshammer", "hammersley")
LATTICES = ("lattice",)
MAX_M = 32


def _refuse(name):
    raise ValueError(f"sampler {name!r} is not a digital net or a lattice rule: t-values for "
                     f"{', '.join(DIGITAL_NETS)}; P_alpha for {', '.join(LATTICES)}")


def _check_m(m, limit=MAX_M):
    if isinstance(m, bool) or not isinstance(m, (int, np.integer)) or not 0 <= m <= limit:
        raise ValueError(f"m must be an integer in [0, {limit}], got {m!r}")
    return int(m)


def _no_other_options(name, options):
    if options:
        raise ValueError(f"sampler {name!r}: option {sorted(options)[0]!r} is not one of its own")


def generator_matrices(sampler, m, **options):
    """(matrices, base): the first m rows and columns of a built-in digital net's generator matrices.

    Parameters
    ----------
    sampler : str
        A name or label of one of :data:`DIGITAL_NETS` (options in the label or as keywords;
        a randomization in the label is ignored: see the module doc).
    m : int
        The net of b^m points, 0 <= m <= 32.
    **options
        The sampler's own options (``base=``, ``matrices=``, ...).

    Returns
    -------
    matrices : ndarray of int64, shape (s, m, m)
        One per dimension the construction provides (s: all of them).
    base : int

    Raises
    ------
    ValueError
        A sampler that is not a digital net, a bad m or option.
    """
    name, _randomize, opts = read_sampler(sampler, None, options)
    m = _check_m(m)
    if name not in DIGITAL_NETS:
        _refuse(name)
    cfg = SimpleNamespace(name=name, options=dict(opts))
    # Each digital net's module gives its own matrices (``net_matrices(cfg, m)``, popping the
    # options it reads): no sampler is chosen by name here.
    module = importlib.import_module(catalogue.get_entry(name).module)
    mats, base = module.net_matrices(cfg, m)
    _no_other_options(name, cfg.options)
    return mats, base


def _dims_list(dims, available, name):
    if isinstance(dims, (int, np.integer)) and not isinstance(dims, bool):
        if not 1 <= dims <= available:
            raise ValueError(f"dims: {name} provides {available} dimensions as one net, got {dims}")
        return list(range(int(dims)))
    try:
        out = [int(d) for d in dims]
    except (TypeError, ValueError):
        raise ValueError(f"dims must be a count or a list of dimension indices, got {dims!r}") from None
    if not out or len(set(out)) != len(out):
        raise ValueError(f"dims must be distinct dimension indices, got {list(dims)!r}")
    for d in out:
        if not 0 <= d < available:
            raise ValueError(f"dims: {name} provides dimensions 0..{available - 1} as one net, got {d}")
    return out


@dataclass
class TValues:
    """The t-values of a digital net's projections (:func:`t_value`).

    Attributes
    ----------
    sampler : str
        The sampler's name.
    base, m : int
        b and log_b of the number of points.
    dims : list of int
        The dimensions examined.
    pairs : dict
        (i, j) -> t of the 2-D projection (i < j, both in ``dims``).
    matrix : ndarray of int, (D, D)
        matrix[a, b] = t of dims[a], dims[b]; the diagonal holds each one-dimensional t.
    projections : dict
        Each higher projection asked for (a tuple of dimensions) -> its t.
    t : int or None
        The t of all of ``dims`` together (the (t, m, D)-net they form); None if not asked for.
    matrices : ndarray of int, (s, m, m)
        The leading blocks of every dimension's matrix.
    """

    sampler: str
    base: int
    m: int
    dims: list
    pairs: dict
    matrix: np.ndarray
    projections: dict
    t: int
    matrices: np.ndarray = field(repr=False)

    @property
    def max_pair(self):
        """(t, (i, j)) of the worst 2-D projection (None for a single dimension)."""
        if not self.pairs:
            return None
        ij = max(self.pairs, key=lambda k: (self.pairs[k], -k[0], -k[1]))
        return self.pairs[ij], ij

    def failing_intervals(self, projection, t, *, limit=None):
        """Elementary intervals of ``projection`` (a tuple of dimensions) of volume b^(t - m)
        that do not hold b^t points (:func:`tracer.base.t_values.failing_intervals`)."""
        return t_values.failing_intervals(self.matrices, self.base, self.m, t, list(projection), limit=limit)


def t_value(sampler, m, dims=2, *, projections=None, whole=True, **options):
    """The exact t of every 2-D projection (and chosen higher ones) of a digital net's first b^m points.

    Parameters
    ----------
    sampler : str
        A name or label of one of :data:`DIGITAL_NETS`.
    m : int
        The net of b^m points (0 <= m <= 32; the t of the first b^m points of a sequence).
    dims : int or sequence of int, default 2
        A count D (dimensions 0..D-1) or a list of dimension indices.
    projections : int or sequence of sequence of int, optional
        Higher projections: an integer k (every k-dimensional projection of ``dims``) or a list
        of tuples of dimension indices.
    whole : bool, default True
        Also the t of all of ``dims`` together (its cost grows as the compositions of m into
        D parts; False leaves ``TValues.t`` None).
    **options
        The sampler's own options.

    Returns
    -------
    TValues

    Raises
    ------
    ValueError
        A sampler that is not a digital net, a bad m, dims, projection or option.
    """
    name = read_sampler(sampler, None, dict(options))[0]
    mats, base = generator_matrices(sampler, m, **options)
    m = int(m)
    dims = _dims_list(dims, mats.shape[0], name)
    n_dims = len(dims)
    matrix = np.zeros((n_dims, n_dims), dtype=np.int64)
    pairs = {}
    for a in range(n_dims):
        matrix[a, a] = t_values.t_value_of_matrices(mats, base, m, [dims[a]])
        for c in range(a + 1, n_dims):
            t = t_values.t_value_of_matrices(mats, base, m, [dims[a], dims[c]])
            matrix[a, c] = matrix[c, a] = t
            pairs[(min(dims[a], dims[c]), max(dims[a], dims[c]))] = t
    if projections is None:
        chosen = []
    elif isinstance(projections, (int, np.integer)) and not isinstance(projections, bool):
        if not 1 <= projections <= n_dims:
            raise ValueError(f"projections: the size k must be in [1, {n_dims}] (the dimensions given), "
                             f"got {projections}")
        chosen = t_values.all_projections(sorted(dims), int(projections))
    else:
        chosen = [tuple(_dims_list(p, mats.shape[0], name)) for p in projections]
    projs = {p: t_values.t_value_of_matrices(mats, base, m, list(p)) for p in chosen}
    t_all = t_values.t_value_of_matrices(mats, base, m, dims) if whole else None
    return TValues(name, base, m, dims, pairs, matrix, projs, t_all, mats)


def lattice_vector(sampler, n, **options):
    """(z, n): the generating vector (all 1024 components, reduced mod n) of a built-in lattice's
    first n points: ``vector=korobov`` (n a power of two) or ``vector=fibonacci`` (n a Fibonacci number);
    a vector given as data (``vector=FILE`` or an array, its modulus N): n a power of two up to N when N
    is one (radical-inverse order), else n = N."""
    name, _randomize, opts = read_sampler(sampler, None, options)
    if name not in LATTICES:
        _refuse(name)
    from .samplers.lattice import LATTICE_MAX_DIMS, fibonacci_index, given_vector, korobov_vector
    given = given_vector(opts)
    vector = opts.pop("vector", "korobov")
    opts.pop("format", None)
    opts.pop("modulus", None)
    opts.pop("shiftmod1", None)            # P_alpha is the rule's (the mean over shifts): a stored shift keeps it
    _no_other_options(name, opts)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 1 <= n <= 1 << 31:
        raise ValueError(f"n must be an integer in [1, 2^31], got {n!r}")
    n = int(n)
    if given is not None:                  # vector=FILE or an array: the rule of its modulus N
        z, big_n = given
        z = [int(v) for v in z[:LATTICE_MAX_DIMS]]
        if big_n & (big_n - 1) == 0:       # radical-inverse order: the first n = 2^k <= N points
            if n & (n - 1) or n > big_n:
                raise ValueError(f"n = {n}: this extensible lattice (modulus {big_n}) is a lattice rule for "
                                 f"n a power of two up to {big_n}")
            return [v % n for v in z], n
        if n != big_n:
            raise ValueError(f"n = {n}: the generating vector's modulus is {big_n} (a set of {big_n} points)")
        return z, n
    if vector == "korobov":
        if n & (n - 1):
            raise ValueError(f"n = {n}: the Korobov lattice (radical-inverse order) is a lattice rule for "
                             f"n a power of two")
        return [int(v) % n for v in korobov_vector(LATTICE_MAX_DIMS)], n
    if vector == "fibonacci":
        fk = fibonacci_index(n)
        if fk is None or n < 2:
            raise ValueError(f"n = {n}: vector='fibonacci' needs n = a Fibonacci number >= 2")
        return [1] + [pow(fk[1], j, n) for j in range(1, LATTICE_MAX_DIMS)], n
    raise ValueError(f"unknown lattice vector {vector!r}; valid: korobov, fibonacci")


def p_alpha(sampler, n, dims, *, alpha=2, **options):
    """Figure of merit P_alpha of the first ``n`` points of a lattice sampler in ``dims`` dimensions.

    Parameters
    ----------
    sampler : str
        ``lattice`` (name or label).
    n : int
        Points: a power of two (Korobov) or a Fibonacci number (``vector=fibonacci``).
    dims : int or sequence of int
        A count D (dimensions 0..D-1) or a list of dimension indices.
    alpha : int, default 2
        Even smoothness parameter.

    Returns
    -------
    float
        :func:`tracer.base.t_values.p_alpha` of the projection.
    """
    z, n = lattice_vector(sampler, n, **options)
    chosen = _dims_list(dims, len(z), "lattice")
    return t_values.p_alpha([z[d] for d in chosen], n, alpha)
