"""Where the add-on keeps its files, and the Numba cache set-up.

``NUMBA_CACHE_DIR`` must be set before Numba is first imported (Numba reads it
once); :func:`configure_numba_cache` runs from ``register()``, which imports
neither Numba nor the tracer.
"""
from __future__ import annotations

import importlib
import os
import sys

import bpy

ROOT_PACKAGE = __package__.rsplit(".", 1)[0]      # bl_ext.<repo>.sampling_lab (or the dev name)
WARM_MARKER = ".kernels-compiled"


def user_dir(sub: str) -> str:
    """A writable folder of the add-on: the extension's user folder, or the user
    config folder when the add-on is not installed as an extension (development)."""
    try:
        path = bpy.utils.extension_path_user(ROOT_PACKAGE, path=sub, create=True)
    except ValueError:
        path = os.path.join(bpy.utils.user_resource("CONFIG"), "sampling_lab", sub)
        os.makedirs(path, exist_ok=True)
    return path


def numba_cache_dir(base: str) -> str:
    """``base/<fingerprint of the tracer sources>`` (created; folders of other versions removed).

    Numba's cache checks only the file that defines a kernel, not the files of
    the functions it calls, so the folder is keyed by all tracer sources
    (:mod:`tracer.jit_cache`, which does not import Numba).
    """
    from ..tracer.jit_cache import keyed_cache_dir
    return keyed_cache_dir(base)


def configure_numba_cache() -> str | None:
    """Point Numba's on-disk cache at the add-on's user folder (before Numba is imported).

    The folder is ``<extension user folder>/numba_cache/<tracer fingerprint>``.
    Returns it, or the user's own ``NUMBA_CACHE_DIR`` when that is set, or None
    when Numba was already imported by someone else (then its cache location
    cannot change; kernels still work, cached wherever that process said).
    """
    if "numba" in sys.modules:
        return None
    from ..tracer import jit_cache
    if os.environ.get("NUMBA_CACHE_DIR") and os.environ.get(jit_cache.OWNER_VARIABLE) in (None, jit_cache.PACKAGE):
        return os.environ["NUMBA_CACHE_DIR"]      # the user's cache, or ours already: keep it
    return jit_cache.claim(numba_cache_dir(user_dir("numba_cache")))


def _cache_folder() -> str:
    return os.environ.get("NUMBA_CACHE_DIR") or numba_cache_dir(user_dir("numba_cache"))


def kernels_warm() -> bool:
    """True once a render finished with this cache (later renders load cached kernels)."""
    return os.path.exists(os.path.join(_cache_folder(), WARM_MARKER))


def mark_kernels_warm() -> None:
    folder = _cache_folder()
    try:
        with open(os.path.join(folder, WARM_MARKER), "w") as f:
            f.write("compiled\n")
    except OSError:
        pass


# (module, pip distribution) the tracer imports besides numpy (which Blender ships).
DEPENDENCIES = (("numba", "numba"), ("llvmlite", "llvmlite"), ("OpenEXR", "OpenEXR"))
_DEPENDENCIES_OK = {"ok": False}


def dependency_problem() -> str | None:
    """One line saying what to install when the tracer's packages are missing or
    broken, else None.  Imports them (after :func:`configure_numba_cache`)."""
    if _DEPENDENCIES_OK["ok"]:
        return None
    missing, broken = [], []
    for module, dist in DEPENDENCIES:
        try:
            importlib.import_module(module)
        except ModuleNotFoundError as exc:
            (missing if exc.name == module else broken).append((dist, exc))
        except Exception as exc:        # e.g. a wheel for another Python: ImportError deep inside numba
            broken.append((dist, exc))
    py = f"{sys.version_info.major}.{sys.version_info.minor}"
    if missing:
        names = " ".join(d for d, _ in missing)
        return (f"missing Python packages {names} for Python {py}: install the Sampling Lab extension zip "
                f"made for this Blender (it bundles them), or run: {sys.executable} -m pip install {names}")
    if broken:
        dist, exc = broken[0]
        detail = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        return (f"{dist} cannot be imported under Python {py} ({type(exc).__name__}: {detail}); install the "
                f"extension zip built for Python {py} (sampling_lab-*-cp{py.replace('.', '')}.zip)")
    _DEPENDENCIES_OK["ok"] = True
    return None
