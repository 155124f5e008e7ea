"""Sampler names, their valid randomizations and mappings, validation, and the
construction of a :class:`SamplerContext` (the flattened tables the kernels use)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import context as C
from .context import SamplerContext

_ALL_MAPPINGS = ("per-pixel", "global")
_PER_PIXEL = ("per-pixel",)
MAX_SEED = (1 << 63) - 1


@dataclass(frozen=True)
class SamplerSpec:
    """Static description of one sampler (what :func:`samplers` lists)."""
    name: str
    sid: int
    kind: str                 # "sequence" or "set"
    randomizations: tuple
    default: str
    mappings: tuple
    max_dims: int
    max_index: int            # exclusive bound on sample indices (sequences)
    summary: str
    padding: str


SPECS: dict[str, SamplerSpec] = {}


def _add(spec: SamplerSpec):
    SPECS[spec.name] = spec


_BASE2 = ("none", "cranley-patterson", "digit-shift", "permute-digits", "owen", "owen-exact")
_BASEB = ("none", "cranley-patterson", "digit-shift", "permute-digits", "faure", "owen")

_add(SamplerSpec("random", C.S_RANDOM, "sequence", ("none",), "none", _PER_PIXEL, 65536, 1 << 48,
                 "PCG32 (O'Neill 2014); stream = hash(seed, pixel), position = index * 65536 + dim",
                 "native: 65536 dimensions per sample"))
_add(SamplerSpec("xorshift", C.S_XORSHIFT, "sequence", ("none",), "none", _PER_PIXEL, 4096, 1 << 64,
                 "Marsaglia xorshift32 (13, 17, 5), seeded per (pixel, sample); zero state remapped",
                 "native: dimension d = output d + 1 of the sample's stream (4096 at most)"))
_add(SamplerSpec("mt19937", C.S_MT19937, "sequence", ("none",), "none", _PER_PIXEL, 113, 1 << 64,
                 "Mersenne Twister; points() without pixel= is numpy.random.RandomState(seed)'s stream",
                 "native: renderer mode seeds one generator per (pixel, sample), 113 dimensions"))
_add(SamplerSpec("rand15", C.S_RAND15, "sequence", ("none",), "none", _PER_PIXEL, 256, 1 << 24,
                 "the C standard's sample rand(): 15-bit outputs of a 2^32 LCG (deliberately bad)",
                 "native: number index * 256 + dim of one stream per pixel"))
_add(SamplerSpec("halton", C.S_HALTON, "sequence", _BASEB, "permute-digits", _ALL_MAPPINGS, 1000,
                 1 << 64, "radical inverse in the d-th prime base (dimension 0 = van der Corput)",
                 "native: 1000 prime bases (2 .. 7919)"))
_add(SamplerSpec("sobol", C.S_SOBOL, "sequence", _BASE2, "owen", _ALL_MAPPINGS, 1024, 1 << 32,
                 "Sobol' with Joe–Kuo direction numbers (derived from scipy), Gray-code order like scipy",
                 "native: 1024 dimensions"))

_JIT = ("jitter", "cranley-patterson", "none")
_add(SamplerSpec("stratified", C.S_STRATIFIED, "set", _JIT, "jitter", _PER_PIXEL, 1 << 16, 1 << 21,
                 "jittered kx×ky grid per pixel (kx·ky = n, most square)",
                 "pairs (2p, 2p+1): the same construction on an independent shuffle of the strata"))
_add(SamplerSpec("latin-hypercube", C.S_LATIN_HYPERCUBE, "set", _JIT, "jitter", _PER_PIXEL, 1 << 16,
                 1 << 21, "Latin hypercube (N-rooks): each dimension an independent permutation of n strata",
                 "native: every dimension independently permuted"))
_add(SamplerSpec("hammersley", C.S_HAMMERSLEY, "set", _BASEB, "permute-digits", _PER_PIXEL, 1001, 1 << 32,
                 "Hammersley set: i/N then radical inverses in the primes 2, 3, 5, ...",
                 "native: 1001 dimensions (i/N plus 1000 prime bases)"))
_add(SamplerSpec("lattice", C.S_LATTICE, "sequence", ("cranley-patterson", "none"), "cranley-patterson",
                 _PER_PIXEL, 1024, 1 << 32,
                 "rank-1 lattice: extensible Korobov (a = 233) in radical-inverse order, or Fibonacci set "
                 "(option vector='fibonacci', n a Fibonacci number)",
                 "native: generating vector of 1024 components"))
_add(SamplerSpec("cmj", C.S_CMJ, "set", _JIT, "jitter", _PER_PIXEL, 1 << 16, 1 << 21,
                 "Kensler's correlated multi-jittered m×n set",
                 "pairs (2p, 2p+1): independent permutations and jitter per pair"))
_add(SamplerSpec("pmj02", C.S_PMJ02, "set", ("digit-shift", "owen", "cranley-patterson", "none"),
                 "digit-shift", _PER_PIXEL, 1 << 16, 1 << 14,
                 "progressive multi-jittered (0,2) sequence (Christensen et al. 2018), n <= 16384",
                 "pairs (2p, 2p+1): one of 8 independent tables, index shuffled within octaves [2^h, 2^(h+1))"))
_add(SamplerSpec("padded", C.S_PADDED, "sequence", ("owen", "owen-exact", "digit-shift"), "owen",
                 _PER_PIXEL, 1 << 16, 1 << 32,
                 "padded 2D Owen-scrambled Sobol' (Burley 2020; Cycles Sobol-Burley, pbrt PaddedSobol)",
                 "pairs (2p, 2p+1): Sobol' dims 0/1 at an Owen-shuffled index, per-pair seeds"))
_add(SamplerSpec("zsobol", C.S_ZSOBOL, "set", ("owen", "owen-exact", "digit-shift", "none"), "owen",
                 _PER_PIXEL, 1 << 16, 1 << 32,
                 "ZSobol (Ahmed & Wonka 2020): Morton-ordered Sobol' with per-level base-4 permutations",
                 "pairs (2p, 2p+1): index permuted per pair, Sobol' dims 0/1 with per-pair seeds"))



def sampler_names():
    return list(SPECS)


def get_spec(sampler) -> SamplerSpec:
    if not isinstance(sampler, str) or sampler not in SPECS:
        raise ValueError(f"unknown sampler {sampler!r}; valid samplers: {', '.join(SPECS)}")
    return SPECS[sampler]


def resolve_randomization(spec: SamplerSpec, randomize) -> str:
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
        One of :func:`tracer.sampling.samplers` names.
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
    spec = get_spec(sampler)
    rand = resolve_randomization(spec, randomize)
    if mapping not in _ALL_MAPPINGS:
        raise ValueError(f"unknown mapping {mapping!r}; valid: {', '.join(_ALL_MAPPINGS)}")
    if mapping not in spec.mappings:
        raise ValueError(f"mapping {mapping!r} is not valid for sampler {spec.name!r}; "
                         f"valid: {', '.join(spec.mappings)}")
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, bool) and seed < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    seed = _check_int("seed", seed, 0, (1 << 32) - 1 if spec.name == "mt19937" else MAX_SEED)
    n = _check_int("n", n, 0)
    width = _check_int("width", width, 1)
    height = _check_int("height", height, 1)
    decorrelate = bool(options.pop("decorrelate", True))
    random_dims = _random_dims_mask(options.pop("random_dims", None))
    opts = dict(options)

    ip = np.zeros(C.IP_SIZE, dtype=np.int64)
    ip[C.IP_SAMPLER] = spec.sid
    ip[C.IP_RANDOMIZE] = C.RANDOMIZATION_IDS[rand]
    ip[C.IP_MAPPING] = C.MAPPING_PER_PIXEL if mapping == "per-pixel" else C.MAPPING_GLOBAL
    ip[C.IP_SEED] = seed
    ip[C.IP_WIDTH] = width
    ip[C.IP_HEIGHT] = height
    ip[C.IP_MAX_DIMS] = spec.max_dims
    ip[C.IP_DECORRELATE] = 1 if decorrelate else 0
    tu_parts = []
    tf_parts = [np.zeros(1, np.float64)]
    tu_len = 0

    def add_tu(arr):
        nonlocal tu_len
        off = tu_len
        a = np.ascontiguousarray(arr, dtype=np.uint32).ravel()
        tu_parts.append(a)
        tu_len += a.size
        return off

    is_set = spec.kind == "set"
    if is_set:
        if n == 0:
            raise ValueError(f"sampler {spec.name!r} is a set: n (the number of samples per pixel) must be > 0")
        ip[C.IP_N] = n

    from . import builders
    builders.build(spec, rand, mapping, seed, n, width, height, opts, ip, add_tu, tf_parts)
    if opts:
        raise ValueError(f"unknown option(s) for sampler {spec.name!r}: {', '.join(sorted(opts))}")
    if random_dims is not None:
        ip[C.IP_TU_RANDOM_DIMS] = add_tu(random_dims)
        ip[C.IP_RANDOM_DIMS_LEN] = random_dims.size

    tu = np.concatenate(tu_parts) if tu_parts else np.zeros(1, np.uint32)
    if tu.size == 0:
        tu = np.zeros(1, np.uint32)
    tf = np.concatenate(tf_parts)
    is_set = is_set or ip[C.IP_N] > 0      # e.g. the Fibonacci lattice
    return SamplerContext(name=spec.name, randomize=rand, mapping=mapping, ip=ip, tu=tu, tf=tf,
                          max_dims=spec.max_dims, is_set=is_set, n=n if is_set else 0,
                          options=dict(options, decorrelate=decorrelate))
