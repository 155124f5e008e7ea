"""Samplers that live outside the package: files, modules and installed packages.

A plug-in is one Python file written against the contract of
``docs/samplers-api.md``: a literal ``INFO = SamplerInfo(...)`` (or
``INFO = dict(...)``) catalogue entry, an ``@numba.njit`` ``value`` function
and, optionally, ``block``, ``sample_index``, ``build`` and ``fill_points``.
It is registered by

* ``python -m tracer <command> --sampler-module my_sampler.py --sampler mine``,
* :func:`register_sampler` (``tracer.register_sampler``) from Python,
* the entry-point group ``sampling_lab.samplers`` of an installed package
  (read by :mod:`.catalogue`), or
* the file path field of the Blender panel,

and is then used everywhere the built-ins are: ``points()``, ``render()``, the
viewer, studies, ``integrate``.  Registration validates the entry, compiles the
sampler's entries (announced once; then loaded from the Numba cache, keyed by
the file's content) and checks a sample of its values: in [0, 1), finite,
deterministic, the block entry equal to the value entry.
"""
from __future__ import annotations

import os

import numpy as np

from . import catalogue
from .sampler_modules import (_FILE_MODULES, cache_key, ensure_registered, load_plugin, module_of,  # noqa: F401
                              restore, source_of)

_CHECKED: set = set()


def register_sampler(source, *, check=True) -> str:
    """Register a plug-in sampler; returns its name.

    Parameters
    ----------
    source : str, os.PathLike or module
        A sampler module's file (``my_sampler.py``) or an imported module
        object with an ``INFO`` entry (dict or :class:`SamplerInfo`) and an
        ``@numba.njit`` ``value`` function (see ``docs/samplers-api.md``).
    check : bool, default True
        Compile the sampler now and check a sample of its values (in [0, 1),
        finite, deterministic, block entry equal to value entry).

    Raises
    ------
    ValueError
        Missing file; missing or invalid ``INFO`` fields; a name used by a
        built-in sampler or by another plug-in; ``value`` missing, not
        compiled with Numba, or with the wrong signature; values outside [0, 1).
        Registering the same file (or module) again is a no-op.

    Examples
    --------
    >>> import tracer
    >>> tracer.register_sampler("docs/examples/r2_sampler.py")          # doctest: +SKIP
    'r2'
    >>> tracer.points("r2", 4, 2).shape                                 # doctest: +SKIP
    (4, 2)
    """
    name, previous = load_plugin(source)
    if previous is None:                    # this file is registered already
        return name
    _CHECKED.discard(name)
    if check:
        try:
            check_sampler(name)
        except Exception:
            restore(name, previous)
            raise
    return name


def unregister_sampler(name):
    """Remove plug-in ``name`` from the catalogue (built-ins cannot be removed)."""
    if name in catalogue.builtin_entries():
        raise ValueError(f"sampler {name!r} is built in and cannot be unregistered")
    if name not in catalogue._PLUGINS:
        raise ValueError(f"no plug-in sampler named {name!r} is registered")
    restore(name, (None, None, None))


def check_sampler(name, n=256, dims=8):
    """Compile plug-in ``name`` and check a sample of its values for every
    randomization: finite, in [0, 1), deterministic, block entry equal to the
    value entry.  Raises ValueError naming the first failure."""
    from .block import sample_block           # Numba is imported on first use, not with the module
    from .context import IP_J_LIMIT
    from .kernel import pixel_sample_index, randomization_key
    from .points import _fill_values
    from .registry import make_context
    entry = catalogue.get_entry(name)
    where = entry.path or catalogue.plugin_source(name) or name
    dims = max(1, min(dims, entry.max_dims))
    n = max(1, min(n, entry.max_index))
    if entry.kind == "set":
        n = 1 << max(0, (n.bit_length() - 1))
    for rand in entry.randomizations:
        try:
            ctx = make_context(name, rand, n=n if entry.kind == "set" else 0, seed=1, width=4, height=4)
        except ValueError as e:
            raise ValueError(f"{where}: sampler {name!r} ({rand}): {e}") from None
        except Exception as e:          # Numba typing errors and the like: first line only
            first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
            raise ValueError(f"{where}: sampler {name!r} could not be compiled ({type(e).__name__}: {first}); "
                             f"see docs/samplers-api.md for the contract") from None
        limit = int(ctx.ip[IP_J_LIMIT])          # an index limit the build set (slot 21)
        count = min(n, limit) if limit > 0 else n
        out = np.empty((count, dims))
        for px, py in ((0, 0), (3, 1)):
            _fill_values(ctx.ip, ctx.tu, ctx.tf, np.int64(px), np.int64(py), np.uint64(0), out)
            bad = ~(np.isfinite(out) & (out >= 0.0) & (out < 1.0) & (out.astype(np.float32) < 1.0))
            if bad.any():
                i, d = np.argwhere(bad)[0]
                raise ValueError(f"{where}: sampler {name!r} ({rand}) returned {out[i, d]!r} at pixel ({px}, {py}), "
                                 f"index {i}, dimension {d}: values must be in [0, 1) (also in float32)")
            again = np.empty_like(out)
            _fill_values(ctx.ip, ctx.tu, ctx.tf, np.int64(px), np.int64(py), np.uint64(0), again)
            if not np.array_equal(out, again):
                raise ValueError(f"{where}: sampler {name!r} ({rand}) is not deterministic: two evaluations "
                                 f"of the same (pixel, index, dimension) differ")
            key = randomization_key(ctx.ip, np.int64(px), np.int64(py))
            buf = np.empty(dims)
            for i in range(min(count, 16)):
                idx = pixel_sample_index(ctx.ip, ctx.tu, ctx.tf, np.int64(px), np.int64(py), np.uint64(i))
                sample_block(ctx.ip, ctx.tu, ctx.tf, np.int64(px), np.int64(py), idx, np.int64(0), np.int64(dims),
                             key, buf)
                if not np.array_equal(buf, out[i]):
                    k = int(np.flatnonzero(buf != out[i])[0])
                    raise ValueError(f"{where}: sampler {name!r} ({rand}): block() gives {buf[k]!r} but value() "
                                     f"{out[i, k]!r} at index {i}, dimension {k}")
    _CHECKED.add(name)


def register_files(paths):
    """Register one plug-in file or each of a list (``--sampler-module``,
    ``render(sampler_module=...)``); returns their sampler names."""
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    return [register_sampler(p) for p in paths or ()]


def registered_files():
    """Files of the plug-ins registered in this process (what a Dask worker must register too)."""
    return [src for src in catalogue._SOURCES.values() if src and os.path.isfile(src)]
