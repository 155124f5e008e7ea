"""Where a sampler's Python module comes from: the built-in ``samplers/`` package,
an installed plug-in package, or a plug-in file loaded by path.

Below :mod:`.registry` (which asks it for a sampler's module and the key of its
compiled entries) and :mod:`.plugins` (which checks a plug-in after loading it
here): :func:`load_plugin` reads, imports and catalogues a plug-in without
checking its values, which is all a pickled context needs to be rebuilt on a
Dask worker (:func:`ensure_registered`).
"""
from __future__ import annotations

import hashlib
import importlib
import importlib.util
import os
import sys
import types

from . import catalogue

_MODULES: dict = {}          # sampler name -> imported module
_FILE_MODULES: dict = {}     # plug-in name -> module loaded from a file (or given as an object)


def _content_hash(path) -> str:
    with open(path, "rb") as f:
        return hashlib.sha1(f.read()).hexdigest()[:12]


def sampler_module(sampler):
    """The module of ``sampler`` (imported once)."""
    entry = catalogue.get_entry(sampler)
    mod = _MODULES.get(entry.name)
    if mod is None:
        mod = module_of(entry) or importlib.import_module(entry.module)
        _MODULES[entry.name] = mod
    return mod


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


def load_plugin(source):
    """Read, import and catalogue a plug-in (a file path or a module object) without
    checking its values.  Returns ``(name, previous)``: ``previous`` is what
    :func:`restore` puts back if the caller's check fails, or None when ``source``
    was registered already (same file, same content: nothing to do)."""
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
            return entry.name, None
        module = _import_file(path, entry.name)
        entry = catalogue.SamplerInfo(**{**_fields(entry), "module": module.__name__, "path": path})
    _check_functions(module, where)
    previous = (catalogue._PLUGINS.get(entry.name), catalogue._SOURCES.get(entry.name),
                _FILE_MODULES.get(entry.name))
    catalogue.add_plugin(entry, source=where)
    _FILE_MODULES[entry.name] = module
    _MODULES.pop(entry.name, None)
    return entry.name, previous


def restore(name, previous):
    """Put back what :func:`load_plugin` replaced (``(None, None, None)``: remove ``name``)."""
    entry, source, module = previous
    _MODULES.pop(name, None)
    if entry is None:
        catalogue._PLUGINS.pop(name, None)
        catalogue._SOURCES.pop(name, None)
        _FILE_MODULES.pop(name, None)
    else:
        catalogue._PLUGINS[name], catalogue._SOURCES[name], _FILE_MODULES[name] = entry, source, module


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
    load_plugin(source)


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
