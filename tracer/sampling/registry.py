"""Sampler configurations: validation, and the :class:`SamplerContext` (the
flattened tables and entry addresses the kernels use).

The catalogue (:mod:`.catalogue`) says which samplers exist; this module
imports a sampler's module on first use, lets its ``build`` fill the tables,
and stores the addresses of its compiled entries (:mod:`.entries`).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import catalogue
from . import context as C
from .context import IP_RANDOM_DIMS_LEN
from .sampler_modules import cache_key, ensure_registered, sampler_module, source_of
from .sampler_text import read_sampler
from .tables import BuildConfig, TableWriter

MAX_SEED = (1 << 63) - 1
MAX_IMAGE_SIDE = 1 << 16      # the renderer's largest film side (tracer.cli.MAX_SIDE)


@dataclass(frozen=True)
class SamplerContext:
    """A configured sampler, ready for the Numba kernels.

    Attributes
    ----------
    name, randomize, mapping : str
        The configuration, as the user typed it (randomize resolved to the default).
    ip, tu, tf : ndarray
        Flattened parameters and tables (int64, uint32, float64), see module doc;
        ``ip`` also holds the addresses of the sampler's compiled entries, valid
        in this process only (a pickled context is rebuilt from its
        configuration where it is unpickled, e.g. on a Dask worker).
    max_dims : int
        Number of dimensions the sampler supports; the renderer switches higher
        dimensions to a hashed PRNG and counts them.
    is_set : bool
        True when the sampler needs N up front (``n`` below); indices >= n are invalid.
    n : int
        The set size (0 for sequences).
    """

    name: str
    randomize: str
    mapping: str
    ip: np.ndarray
    tu: np.ndarray
    tf: np.ndarray
    max_dims: int
    is_set: bool
    n: int = 0
    options: dict = field(default_factory=dict)
    seed: int = 0
    width: int = 1
    height: int = 1
    set_size: int = 0
    entries: object = field(default=None, repr=False, compare=False)
    warnings: tuple = field(default=(), compare=False)    # the sampler's notes on this configuration

    @property
    def args(self):
        """The (ip, tu, tf) tuple the kernels take."""
        return (self.ip, self.tu, self.tf)

    @property
    def label(self) -> str:
        """``sampler{options}:randomize``, the one label format (CLI specs, studies, plots)."""
        from ..base.labels import sampler_label
        from .sampler_text import own_options
        return sampler_label(self.name, self.randomize, own_options(self.name, self.options))

    @property
    def ip_random_dims(self) -> bool:
        """True when the option ``random_dims`` replaces some dimensions."""
        return bool(self.ip[IP_RANDOM_DIMS_LEN] > 0)

    def __reduce__(self):
        return (_rebuild, (self.name, self.randomize, self.mapping, self.seed, self.set_size, self.width,
                           self.height, dict(self.options), source_of(self.name)))


def _rebuild(name, randomize, mapping, seed, n, width, height, options, plugin):
    ensure_registered(name, plugin)
    return make_context(name, randomize, mapping=mapping, seed=seed, n=n, width=width, height=height, **options)


def get_spec(sampler):
    """The catalogue entry of ``sampler`` (ValueError naming the valid ones)."""
    return catalogue.get_entry(sampler)


def sampler_names():
    return catalogue.sampler_names()


def resolve_randomization(spec, randomize) -> str:
    if randomize is None:
        return spec.default
    if not isinstance(randomize, str) or randomize not in spec.randomizations:
        raise ValueError(f"randomization {randomize!r} is not valid for sampler {spec.name!r}; "
                         f"valid: {', '.join(spec.randomizations)} (default {spec.default})")
    return randomize


def _check_int(name, value, lo, hi=None):
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    value = int(value)
    if value < lo or (hi is not None and value > hi):
        rng = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise ValueError(f"{name} must be {rng}, got {value}")
    return value


def _random_dims_mask(dims):
    """uint32 mask (1 = replaced by ``hashed_uniform``) for the option ``random_dims``, or None."""
    if dims is None:
        return None
    try:
        d = np.asarray(sorted(int(v) for v in dims), dtype=np.int64)
    except (TypeError, ValueError):
        raise ValueError(f"random_dims must be a list of dimension indices, got {dims!r}") from None
    if d.size == 0:
        return None
    if d[0] < 0 or d[-1] >= 1 << 20:
        raise ValueError(f"random_dims: dimension indices must be in [0, 2^20), got {int(d[0])}..{int(d[-1])}")
    mask = np.zeros(int(d[-1]) + 1, np.uint32)
    mask[d] = 1
    return mask


def make_context(sampler="random", randomize=None, *, mapping="per-pixel", seed=0, n=0,
                 width=1, height=1, **options) -> SamplerContext:
    """Validate a sampler configuration and flatten it for the Numba kernels.

    Parameters
    ----------
    sampler : str
        One of :func:`tracer.sampling.samplers` names, or a label
        ``name{key=value,...}:randomize`` (:func:`.sampler_text.read_sampler`).
    randomize : str or None
        Randomization; None selects the sampler's documented default.
    mapping : {"per-pixel", "global"}
        Per-pixel decorrelated sequences, or one sequence over the image plane
        (``halton`` and ``sobol`` only).
    seed : int
        Non-negative seed (< 2^63; ``mt19937`` needs < 2^32 like numpy).
    n : int
        Set size N (samples per pixel) for sets; ignored by sequences.
    width, height : int
        Image size in pixels (global mapping and ``zsobol``).
    **options
        ``decorrelate`` (bool, default True): hash the pixel into the
        randomization key; False gives every pixel the same points.
        ``random_dims`` (iterable of int): these dimensions come from
        ``hashed_uniform`` (independent random numbers) instead of the sampler,
        all others unchanged (``python -m tracer dimensions``).  Sampler
        specific options are documented with each sampler.

    Raises
    ------
    ValueError
        Unknown sampler, randomization, mapping or option; negative seed;
        n = 0 for a set; image too large for the global mapping.
    """
    sampler, randomize, options = read_sampler(sampler, randomize, options)
    spec = get_spec(sampler)
    rand = resolve_randomization(spec, randomize)
    if mapping not in catalogue.MAPPINGS:
        raise ValueError(f"unknown mapping {mapping!r}; valid: {', '.join(catalogue.MAPPINGS)}")
    if mapping not in spec.mappings:
        raise ValueError(f"mapping {mapping!r} is not valid for sampler {spec.name!r}; "
                         f"valid: {', '.join(spec.mappings)}")
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool) and seed < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    seed = _check_int("seed", seed, 0, MAX_SEED)
    n = _check_int("n", n, 0)
    width = _check_int("width", width, 1, MAX_IMAGE_SIDE)
    height = _check_int("height", height, 1, MAX_IMAGE_SIDE)
    user_options = dict(options)
    decorrelate = bool(options.pop("decorrelate", True))
    random_dims = _random_dims_mask(options.pop("random_dims", None))
    if spec.is_set and n == 0:
        raise ValueError(f"sampler {spec.name!r} is a set: n (the number of samples per pixel) must be > 0")

    tables = TableWriter()
    ip = tables.ip
    ip[C.IP_SAMPLER] = spec.sid
    ip[C.IP_RANDOMIZE] = catalogue.RANDOMIZATION_IDS[rand]
    ip[C.IP_MAPPING] = C.MAPPING_PER_PIXEL if mapping == "per-pixel" else C.MAPPING_GLOBAL
    ip[C.IP_SEED] = seed
    ip[C.IP_WIDTH] = width
    ip[C.IP_HEIGHT] = height
    ip[C.IP_MAX_DIMS] = spec.max_dims
    ip[C.IP_DECORRELATE] = 1 if decorrelate else 0
    if spec.is_set:
        ip[C.IP_N] = n
    cfg = BuildConfig(name=spec.name, randomize=rand, rand_id=int(ip[C.IP_RANDOMIZE]), mapping=mapping,
                      seed=seed, n=n, width=width, height=height, options=options)
    module = sampler_module(spec.name)
    build = getattr(module, "build", None)
    if build is not None:
        build(cfg, tables)
    if options:
        valid = tuple(spec.options) + ("decorrelate", "random_dims")
        raise ValueError(f"unknown option(s) for sampler {spec.name!r}: {', '.join(sorted(options))}; "
                         f"valid: {', '.join(valid)}")
    if random_dims is not None:
        ip[C.IP_TU_RANDOM_DIMS] = tables.add_u32(random_dims)
        ip[C.IP_RANDOM_DIMS_LEN] = random_dims.size

    from .entries import entries_for          # imports Numba: on first use, not with the module
    fns = entries_for(module, cache_key(module), spec.name)
    ip[C.IP_FN_VALUE] = fns.value
    ip[C.IP_FN_BLOCK] = fns.block
    ip[C.IP_FN_INDEX] = fns.index if tables.custom_index else 0
    ip_arr, tu, tf = tables.arrays()
    is_set = spec.is_set or ip[C.IP_N] > 0      # e.g. the Fibonacci lattice
    return SamplerContext(name=spec.name, randomize=rand, mapping=mapping, ip=ip_arr, tu=tu, tf=tf,
                          max_dims=int(ip_arr[C.IP_MAX_DIMS]), is_set=is_set, n=n if is_set else 0,
                          options=dict(user_options, decorrelate=decorrelate), seed=seed,
                          width=width, height=height, set_size=n, entries=fns, warnings=tuple(tables.warnings))


def check_sample_count(ctx, count, *, what="spp", start=0):
    """Refuse ``start + count`` samples per pixel (indices start..start+count-1) beyond what
    ``ctx`` supports, with one line naming the sampler (and a plug-in's file): the entry's
    ``max_index`` (an exclusive bound on indices: a sequence gives at most max_index samples,
    a set of N uses 0..N-1) and an index limit its ``build`` set (``ip[IP_J_LIMIT]``)."""
    spec = get_spec(ctx.name)
    top = int(start) + int(count)
    where = f" ({spec.path})" if not spec.module.startswith(catalogue._PACKAGE_PREFIX) and spec.path else ""
    if ctx.is_set and ctx.n > spec.max_index:
        raise ValueError(f"sampler {ctx.name!r}{where} is a set of at most max_index = {spec.max_index} points, "
                         f"got N = {ctx.n}")
    if top > spec.max_index:
        raise ValueError(f"sampler {ctx.name!r}{where} supports sample indices below {spec.max_index} (its "
                         f"max_index): {what} = {top} needs index {top - 1}")
    limit = int(ctx.ip[C.IP_J_LIMIT])
    if limit > 0 and top > limit:
        raise ValueError(f"sampler {ctx.name!r}{where}: this configuration has {limit} samples per pixel at most "
                         f"(the index limit its build set, ip[{C.IP_J_LIMIT}]); {what} = {top} needs index {top - 1}")

