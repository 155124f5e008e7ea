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

import hashlib
import importlib.util
import os
import sys
import types

import numpy as np

from . import catalogue

_FILE_MODULES: dict = {}     # plug-in name -> module loaded from a file (or given as an object)
_CHECKED: set = set()


def _content_hash(path) -> str:
    with open(path, "rb") as f:
        return hashlib.sha1(f.read()).hexdigest()[:12]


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
    if isinstance(source, types.ModuleType):
        module, entry, where = _from_module(source)
    else:
        path = os.path.abspath(os.fspath(source))
        if not os.path.isfile(path):
            raise ValueError(f"sampler module {os.fspath(source)}: no such file")
        if not path.endswith(".py"):
            raise ValueError(f"sampler module {os.fspath(source)}: expected a Python file (.py)")
        where = path
        known = [n for n, src in catalogue._SOURCES.items() if src == path]
        entry = catalogue.read_entry(path, default_sid=_next_sid())
        if known and known[0] == entry.name and entry.name in _FILE_MODULES \
                and _FILE_MODULES[entry.name].__sampling_lab_hash__ == _content_hash(path):
            return entry.name
        module = _import_file(path, entry.name)
        entry = catalogue.SamplerInfo(**{**_fields(entry), "module": module.__name__, "path": path})
    _check_functions(module, where)
    previous = (catalogue._PLUGINS.get(entry.name), catalogue._SOURCES.get(entry.name),
                _FILE_MODULES.get(entry.name))
    catalogue.add_plugin(entry, source=where)
    _FILE_MODULES[entry.name] = module
    from . import registry
    registry._MODULES.pop(entry.name, None)
    _CHECKED.discard(entry.name)
    if check:
        try:
            check_sampler(entry.name)
        except Exception:
            _restore(entry.name, previous)
            raise
    return entry.name


def unregister_sampler(name):
    """Remove plug-in ``name`` from the catalogue (built-ins cannot be removed)."""
    if name in catalogue.builtin_entries():
        raise ValueError(f"sampler {name!r} is built in and cannot be unregistered")
    if name not in catalogue._PLUGINS:
        raise ValueError(f"no plug-in sampler named {name!r} is registered")
    _restore(name, (None, None, None))


def _restore(name, previous):
    entry, source, module = previous
    from . import registry
    registry._MODULES.pop(name, None)
    if entry is None:
        catalogue._PLUGINS.pop(name, None)
        catalogue._SOURCES.pop(name, None)
        _FILE_MODULES.pop(name, None)
    else:
        catalogue._PLUGINS[name], catalogue._SOURCES[name], _FILE_MODULES[name] = entry, source, module


def _fields(entry):
    return {k: getattr(entry, k) for k in entry.__dataclass_fields__}


def _next_sid():
    return catalogue.PLUGIN_SID_BASE + len(catalogue._PLUGINS)


def _from_module(module):
    info = getattr(module, "INFO", None)
    where = getattr(module, "__file__", None) or f"module {module.__name__}"
    if isinstance(info, catalogue.SamplerInfo):
        fields = _fields(info)
    elif isinstance(info, dict):
        fields = dict(info)
    else:
        raise ValueError(f"{where}: a sampler module needs INFO = SamplerInfo(...) or INFO = dict(...)")
    if fields.get("sid") is not None:
        raise ValueError(f"{where}: INFO gives sid={fields['sid']!r}; plug-ins leave sid out (ids of built-ins are "
                         "fixed; a plug-in gets one at registration)")
    missing = [k for k in catalogue.REQUIRED_FIELDS if k not in fields]
    if missing:
        raise ValueError(f"{where}: INFO lacks the field(s) {', '.join(missing)} (required: "
                         f"{', '.join(catalogue.REQUIRED_FIELDS)})")
    fields["sid"] = _next_sid()
    fields.update(module=module.__name__, path=getattr(module, "__file__", "") or "")
    for key in ("randomizations", "mappings", "options"):
        if isinstance(fields.get(key), list):
            fields[key] = tuple(fields[key])
    known = set(catalogue.SamplerInfo.__dataclass_fields__)
    unknown = sorted(set(fields) - known)
    if unknown:
        raise ValueError(f"{where}: unknown field(s) {', '.join(unknown)} in INFO")
    try:
        entry = catalogue.SamplerInfo(**fields)
    except TypeError as e:
        raise ValueError(f"{where}: INFO: {e}") from None
    except ValueError as e:
        raise ValueError(f"{where}: {e}") from None
    module.__sampling_lab_hash__ = getattr(module, "__sampling_lab_hash__", "")
    return module, entry, where


def _import_file(path, name):
    digest = _content_hash(path)
    stem = "".join(c if c.isalnum() else "_" for c in os.path.splitext(os.path.basename(path))[0])
    modname = f"_sampling_lab_plugin_{stem}_{digest}"
    if modname in sys.modules:
        return sys.modules[modname]
    spec = importlib.util.spec_from_file_location(modname, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[modname] = module
    try:
        spec.loader.exec_module(module)
    except Exception as e:
        sys.modules.pop(modname, None)
        raise ValueError(f"{path}: importing the sampler module failed: {type(e).__name__}: {e}") from None
    module.__sampling_lab_hash__ = digest
    return module


def _is_dispatcher(f):
    return hasattr(f, "py_func") and hasattr(f, "compile")


def _check_functions(module, where):
    value = getattr(module, "value", None)
    if value is None:
        raise ValueError(f"{where}: the sampler module defines no 'value' function")
    for name in ("value", "block", "sample_index"):
        f = getattr(module, name, None)
        if f is None:
            continue
        if not _is_dispatcher(f):
            raise ValueError(f"{where}: '{name}' must be compiled with @numba.njit")
        want = {"value": 8, "block": 10, "sample_index": 6}[name]
        got = f.py_func.__code__.co_argcount
        if got != want:
            sig = {"value": "value(ip, tu, tf, px, py, index, dim, key)",
                   "block": "block(ip, tu, tf, px, py, index, d0, count, key, out)",
                   "sample_index": "sample_index(ip, tu, tf, px, py, j)"}[name]
            raise ValueError(f"{where}: '{name}' takes {got} arguments; the contract is {sig}")
    build = getattr(module, "build", None)
    if build is not None and not callable(build):
        raise ValueError(f"{where}: 'build' must be a function build(cfg, tables)")


def check_sampler(name, n=256, dims=8):
    """Compile plug-in ``name`` and check a sample of its values for every
    randomization: finite, in [0, 1), deterministic, block entry equal to the
    value entry.  Raises ValueError naming the first failure."""
    from .block import sample_block
    from .kernel import randomization_key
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
        from .context import IP_J_LIMIT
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
            from .kernel import pixel_sample_index
            for i in range(min(count, 16)):
                idx = pixel_sample_index(ctx.ip, ctx.tu, ctx.tf, np.int64(px), np.int64(py), np.uint64(i))
                sample_block(ctx.ip, ctx.tu, ctx.tf, np.int64(px), np.int64(py), idx, np.int64(0), np.int64(dims),
                             key, buf)
                if not np.array_equal(buf, out[i]):
                    k = int(np.flatnonzero(buf != out[i])[0])
                    raise ValueError(f"{where}: sampler {name!r} ({rand}): block() gives {buf[k]!r} but value() "
                                     f"{out[i, k]!r} at index {i}, dimension {k}")
    _CHECKED.add(name)


def module_of(entry):
    """The module object of a plug-in registered from a file or object (None otherwise)."""
    return _FILE_MODULES.get(entry.name)


def cache_key(module):
    """Key of the folder of a module's compiled entries: None (the tracer's
    fingerprint) for built-ins; fingerprint + the file's content hash for plug-ins."""
    name = module.__name__
    if name.startswith(catalogue._PACKAGE_PREFIX):
        return None
    from .entries import tracer_fingerprint
    digest = getattr(module, "__sampling_lab_hash__", "") or ""
    path = getattr(module, "__file__", None)
    if not digest and path and os.path.isfile(path):
        digest = _content_hash(path)
    return f"{tracer_fingerprint()}-{digest or 'nofile'}-{name.replace('.', '_')[-40:]}"


def source_of(name):
    """What a pickled context needs to re-register plug-in ``name`` (a path), or None."""
    src = catalogue.plugin_source(name)
    if src and os.path.isfile(src):
        return src
    return None


def ensure_registered(name, source):
    """Register ``source`` (a plug-in file) if ``name`` is not known here (e.g. on a Dask worker)."""
    if name in catalogue.entries() or not source:
        return
    register_sampler(source, check=False)


def register_files(paths):
    """Register one plug-in file or each of a list (``--sampler-module``,
    ``render(sampler_module=...)``); returns their sampler names."""
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    return [register_sampler(p) for p in paths or ()]


def registered_files():
    """Files of the plug-ins registered in this process (what a Dask worker must register too)."""
    return [src for src in catalogue._SOURCES.values() if src and os.path.isfile(src)]
