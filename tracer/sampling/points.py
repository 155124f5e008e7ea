"""Python-facing API: ``points`` and ``samplers``, built on the renderer's kernels."""
from __future__ import annotations

import numpy as np
from numba import njit


from .kernel import pixel_sample_index, sample_value
from .registry import _check_int, check_sample_count, get_spec, make_context, sampler_module
from .sampler_text import read_sampler


@njit(cache=True, nogil=True)
def _fill_values(ip, tu, tf, px, py, start, out):
    """Row r = the pixel's sample start + r, exactly as the renderer draws it:
    ``pixel_sample_index`` then ``sample_value`` per dimension."""
    n, dims = out.shape
    for r in range(n):
        idx = pixel_sample_index(ip, tu, tf, px, py, np.uint64(start) + np.uint64(r))
        for d in range(dims):
            out[r, d] = sample_value(ip, tu, tf, px, py, idx, d)


def _fill_any(ctx, px, py, start, out, pixel_given=True):
    """A sampler module's own ``fill_points`` (same values, faster) where it
    has one and accepts the request, else the generic value-by-value fill."""
    fast = getattr(sampler_module(ctx.name), "fill_points", None)
    if fast is not None and not ctx.ip_random_dims and fast(ctx, px, py, start, out, pixel_given):
        return
    _fill_values(ctx.ip, ctx.tu, ctx.tf, np.int64(px), np.int64(py), np.uint64(start), out)


def points(sampler, n, dims, *, seed=0, randomize=None, start=0, **options):
    """Points of a sampler, computed by the same Numba kernels the renderer calls.

    Parameters
    ----------
    sampler : str
        Sampler name (see :func:`samplers`), or a label with options and
        randomization, ``"oa-bush{strength=3}:jitter"`` (:mod:`tracer.base.labels`;
        merged with ``randomize`` and ``**options``, a conflict is an error).
    n : int
        Number of points (> 0).
    dims : int
        Dimensions per point, 1 <= dims <= the sampler's maximum.
    seed : int, default 0
        Non-negative seed of the randomization.
    randomize : str or None
        Randomization; None = the sampler's default (see :func:`samplers`).
    start : int, default 0
        Index of the first point (like scipy's ``fast_forward``).  For a set,
        ``start + n`` must not exceed the set size.
    **options
        ``pixel=(x, y)`` (default (0, 0)), ``width``, ``height``, ``mapping``
        reproduce what the renderer consumed for that pixel: row j is the
        pixel's j-th sample, ``pixel_sample_index`` then ``sample_value``
        (dimensions 0, 1 are in-pixel offsets).  ``set_size`` (sets; default
        ``start + n``).  Other options go to :func:`make_context`: the
        sampler's own (``strength=3`` for ``oa-bush``, ``base=7`` for
        ``faure-sequence``, see ``samplers()[i]["options"]``), ``decorrelate``,
        ``random_dims``.

    Returns
    -------
    ndarray of shape (n, dims), float64, every value in [0, 1) (and < 1 in float32).

    Raises
    ------
    ValueError
        Bad sampler/randomization/option, n <= 0, dims out of range, negative
        seed or start, indices beyond the sampler's range or the set size.
    """
    return points_and_warnings(sampler, n, dims, seed=seed, randomize=randomize, start=start, **options)[0]


def points_and_warnings(sampler, n, dims, *, seed=0, randomize=None, start=0, **options):
    """:func:`points` and the sampler's one-line notes on the configuration (a tuple of str,
    e.g. a blue-noise sampler beyond the spp its tiles were optimized for), which the CLI
    prints as ``warning: ...`` lines, as it prints a render's."""
    sampler, randomize, options = read_sampler(sampler, randomize, options)
    spec = get_spec(sampler)
    n = _check_int("n", n, 1)
    dims = _check_int("dims", dims, 1)
    start = _check_int("start", start, 0)
    pixel = options.pop("pixel", None)
    mapping = options.pop("mapping", "per-pixel")
    width = options.pop("width", None)
    height = options.pop("height", None)
    if pixel is None:
        px, py = 0, 0
    else:
        try:
            px, py = (int(pixel[0]), int(pixel[1]))
        except (TypeError, ValueError, IndexError):
            raise ValueError(f"pixel must be a pair of integers (x, y), got {pixel!r}") from None
    if px < 0 or py < 0:
        raise ValueError(f"pixel coordinates must be >= 0, got {(px, py)}")
    width = px + 1 if width is None else width
    height = py + 1 if height is None else height
    if px >= width or py >= height:
        raise ValueError(f"pixel {(px, py)} lies outside the {width}x{height} image")

    if dims > spec.max_dims:
        raise ValueError(f"sampler {spec.name!r} supports at most {spec.max_dims} dimensions, got {dims}")
    set_n = 0
    set_for = getattr(sampler_module(spec.name), "is_set_for", None)     # a sequence that options make a set
    if spec.kind == "set" or (set_for is not None and set_for(options)):
        set_n = _check_int("set_size", options.pop("set_size", start + n), 1)
        if start + n > set_n:
            raise ValueError(f"sampler {spec.name!r} is a set of N = {set_n} points: indices "
                             f"{start}..{start + n - 1} reach beyond N")
    else:
        options.pop("set_size", None)
    ctx = make_context(sampler, randomize, mapping=mapping, seed=seed, n=set_n, width=width,
                       height=height, **options)
    check_sample_count(ctx, n, what="start + n", start=start)
    out = np.empty((n, dims), dtype=np.float64)
    _fill_any(ctx, px, py, start, out, pixel_given=pixel is not None)
    return out, ctx.warnings


from .catalogue import samplers  # noqa: E402  (re-exported: tracer.sampling.points.samplers)

__all__ = ["points", "points_and_warnings", "samplers"]
