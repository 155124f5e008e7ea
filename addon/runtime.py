"""Where the add-on keeps its files, and the Numba cache set-up.

``NUMBA_CACHE_DIR`` must be set before Numba is first imported (Numba reads it
once); :func:`configure_numba_cache` runs from ``register()``, which imports
neither Numba nor the tracer.
"""
from __future__ import annotations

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
