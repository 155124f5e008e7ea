"""Quality of a net, reported: the ``quality`` command's tables and the viewer's t-value pairs matrix.

The computation lives below the experiments, where ``tracer.t_value`` can reach
it without importing upward (docs/architecture.md): the GF(b) rank test and the
interval counts in :mod:`tracer.base.t_values`, the built-in samplers' matrices
and lattice vectors in :mod:`tracer.sampling.net_quality`.  This module
re-exports those functions and formats what ``python -m tracer quality``
prints: the t of every pair of dimensions as a matrix, the worst pair, the t
of chosen higher projections and of the whole set, the elementary intervals
that fail a claimed t, and for lattices the figure of merit P_alpha.
"""
from __future__ import annotations

import math

import numpy as np

from ...base.t_values import compositions, failing_intervals, p_alpha as p_alpha_of_vector, t_value_of_matrices
from ...sampling.net_quality import DIGITAL_NETS, LATTICES, generator_matrices, lattice_vector, p_alpha, t_value

__all__ = ["t_value_of_matrices", "failing_intervals", "compositions", "t_value", "p_alpha", "p_alpha_of_vector",
           "generator_matrices", "lattice_vector", "DIGITAL_NETS", "LATTICES", "parse_dims", "parse_projections",
           "format_t_matrix", "t_report", "lattice_report", "pair_t_heat", "MAX_HIGHER_PROJECTIONS"]

MAX_HIGHER_PROJECTIONS = 20000
MAX_WHOLE_SET_DIMS = 16


def parse_dims(text, *, flag="--dims"):
    """``"0..7"`` (inclusive), ``"0,2,5"`` or a count ``"8"`` (dimensions 0..7) -> list of int."""
    t = str(text).strip()
    try:
        if ".." in t:
            lo, hi = (int(v) for v in t.split("..", 1))
            dims = list(range(lo, hi + 1))
        elif "," in t:
            dims = [int(v) for v in t.split(",")]
        else:
            dims = list(range(int(t)))
    except ValueError:
        raise ValueError(f"{flag}: expected A..B, a list I,J,... or a count D, got {text!r}") from None
    if not dims or min(dims) < 0 or len(set(dims)) != len(dims):
        raise ValueError(f"{flag}: expected distinct dimensions >= 0 (at least one), got {text!r}")
    return dims


def parse_projections(text, dims, *, flag="--projections"):
    """``"2"`` (pairs only: None), ``"k"`` (every k-dimensional projection of ``dims`` too) or
    ``"0,1,2;1,3,5"`` (these projections) -> None, an int k or a list of tuples."""
    t = str(text).strip()
    if ";" in t or "," in t:
        try:
            out = [tuple(int(v) for v in part.split(",")) for part in t.split(";") if part.strip()]
        except ValueError:
            raise ValueError(f"{flag}: expected k or projections I,J,K;..., got {text!r}") from None
        if not out:
            raise ValueError(f"{flag}: no projection given in {text!r}")
        return out
    try:
        k = int(t)
    except ValueError:
        raise ValueError(f"{flag}: expected k or projections I,J,K;..., got {text!r}") from None
    if not 2 <= k <= len(dims):
        raise ValueError(f"{flag}: k must be in [2, {len(dims)}] (the dimensions given), got {k}")
    if k == 2:
        return None
    if math.comb(len(dims), k) > MAX_HIGHER_PROJECTIONS:
        raise ValueError(f"{flag}: {math.comb(len(dims), k)} projections of size {k}; at most "
                         f"{MAX_HIGHER_PROJECTIONS} (name them, or fewer --dims)")
    return k


def format_t_matrix(result) -> str:
    """The t of every pair as a matrix (rows and columns: the dimensions; diagonal: the 1-D t)."""
    labels = [str(d) for d in result.dims]
    w = max(2, max(len(x) for x in labels), len(str(int(result.matrix.max()))) if result.matrix.size else 1)
    lines = [" " * (w + 1) + " ".join(x.rjust(w) for x in labels)]
    for a, lab in enumerate(labels):
        lines.append(lab.rjust(w) + " " + " ".join(str(int(v)).rjust(w) for v in result.matrix[a]))
    return "\n".join(lines)


def t_report(sampler, m, dims, *, projections=None, failing=None, failing_limit=8, **options):
    """(TValues, text) of ``python -m tracer quality`` for a digital net."""
    whole = len(dims) <= MAX_WHOLE_SET_DIMS
    res = t_value(sampler, m, dims, projections=projections, whole=whole, **options)
    b, lines = res.base, []
    lines.append(f"{res.sampler}: digital net in base {b}, m = {m} ({b}^{m} = {b ** m} points), "
                 f"dimensions {_dims_text(res.dims)}")
    lines.append("t of each pair of dimensions (diagonal: the dimension alone):")
    lines.append(format_t_matrix(res))
    if res.max_pair is not None:
        t, (i, j) = res.max_pair
        lines.append(f"max t over pairs: {t} (dimensions {i},{j})")
    for proj, t in res.projections.items():
        lines.append(f"t of dimensions {','.join(map(str, proj))}: {t}")
    if res.t is None:
        lines.append(f"t of all {len(res.dims)} dimensions together: not computed (more than "
                     f"{MAX_WHOLE_SET_DIMS} dimensions)")
    else:
        lines.append(f"t of dimensions {_dims_text(res.dims)} together: {res.t} "
                     f"(a ({res.t}, {m}, {len(res.dims)})-net)")
    if failing is not None:
        shown = [(p, t) for p, t in list(res.pairs.items()) + list(res.projections.items()) if t > failing]
        if not shown:
            lines.append(f"every projection shown has t <= {failing}: no elementary interval of volume "
                         f"{b}^{failing - m} fails")
        for proj, t in shown:
            bad = res.failing_intervals(proj, failing, limit=failing_limit)
            cells = "; ".join(f"shape {_tuple(f['shape'])} cell {_tuple(f['cell'])}: {f['count']} points"
                              for f in bad)
            lines.append(f"dimensions {','.join(map(str, proj))} (t = {t}): intervals of volume {b}^{failing - m} "
                         f"without {b}^{failing} = {b ** failing} points (first {len(bad)}): {cells}")
    return res, "\n".join(lines)


def lattice_report(sampler, n, dims, *, alpha=2, **options):
    """(P_alpha of the whole set, text) for a lattice sampler: the whole set and the worst pair."""
    z, n = lattice_vector(sampler, n, **options)
    if max(dims) >= len(z):
        raise ValueError(f"--dims: the lattice has {len(z)} dimensions, got {max(dims)}")
    whole = p_alpha_of_vector([z[d] for d in dims], n, alpha)
    lines = [f"lattice: rank-1 lattice of n = {n} points, dimensions {_dims_text(dims)}",
             f"generating vector z (mod n): {', '.join(str(z[d]) for d in dims)}",
             f"P_{alpha} = {whole:.6g}"]
    if len(dims) >= 2:
        worst = max(((p_alpha_of_vector([z[i], z[j]], n, alpha), (i, j))
                     for k, i in enumerate(dims) for j in dims[k + 1:]))
        lines.append(f"largest P_{alpha} of a pair: {worst[0]:.6g} (dimensions {worst[1][0]},{worst[1][1]})")
    return whole, "\n".join(lines)


def pair_t_heat(spec, upper, n):
    """(heat, t matrix, m) for the viewer's pairs matrix with ``--metric t-value``: the t of every pair of
    dimensions 0..upper for n = b^m points; heat = t - (the median pair t), clipped by the viewer."""
    name = spec.sampler
    if name not in DIGITAL_NETS:
        raise ValueError(f"--metric t-value: sampler {name!r} is not a digital net (t-values for "
                         f"{', '.join(DIGITAL_NETS)})")
    _, base = generator_matrices(name, 0, **spec.options_dict)
    m = 0
    while base ** m < n:
        m += 1
    if base ** m != n:
        raise ValueError(f"--metric t-value: -n must be a power of the base {base} (a net of b^m points), got {n}")
    res = t_value(name, m, list(range(upper + 1)), whole=False, **spec.options_dict)
    t = res.matrix.astype(np.float64)
    off = t[~np.eye(t.shape[0], dtype=bool)]
    heat = t - (float(np.median(off)) if off.size else 0.0)
    np.fill_diagonal(heat, np.nan)
    return heat, res.matrix, m


def _tuple(v):
    return "(" + ",".join(map(str, v)) + ")"


def _dims_text(dims):
    dims = list(dims)
    if dims == list(range(dims[0], dims[0] + len(dims))) and len(dims) > 2:
        return f"{dims[0]}..{dims[-1]}"
    return ",".join(map(str, dims))
