"""Where Numba keeps compiled kernels.

Numba's on-disk cache checks only the source file that defines a kernel, not
the files of the functions it calls, so after an update of (say) the sampler
library a cached render kernel would still run the old samplers.  The tracer
therefore keeps its cache in a folder keyed by a fingerprint of all its
sources: ``$SAMPLING_LAB_CACHE_DIR`` or ``$XDG_CACHE_HOME/sampling-lab/numba``
(default ``~/.cache/sampling-lab/numba``) ``/<fingerprint>``.  A user's own
``NUMBA_CACHE_DIR`` is respected; inside Blender the add-on chooses the folder.

The same sources imported under another package name (``sampling_lab.tracer``
in Blender and its tests, ``tracer`` on the command line) must not share cache
files: Numba locates them by the source path and would load kernels that refer
to the other package.  The fingerprint therefore includes the package name, and
whoever sets ``NUMBA_CACHE_DIR`` for a Sampling Lab package records that
package in ``SAMPLING_LAB_NUMBA_PACKAGE``; a process of another package (e.g. a
``python -m tracer`` subprocess of Blender) then uses its own folder.
This module must not import Numba: it runs before Numba reads its config.
"""
from __future__ import annotations

import hashlib
import os
import shutil
import sys

_ROOT = os.path.dirname(os.path.abspath(__file__))
PACKAGE = __package__ or "tracer"
OWNER_VARIABLE = "SAMPLING_LAB_NUMBA_PACKAGE"


def source_fingerprint(root: str = _ROOT, package: str = PACKAGE) -> str:
    """Short SHA-1 of the package name and of the names and contents of every
    ``.py`` file under ``root`` (``package``: the name the sources are imported
    under; a Dask worker imports them as ``tracer`` also when the client is Blender)."""
    h = hashlib.sha1(package.encode())
    for folder, dirs, files in sorted(os.walk(root)):
        dirs[:] = sorted(d for d in dirs if d != "__pycache__")
        for name in sorted(files):
            if name.endswith(".py"):
                path = os.path.join(folder, name)
                h.update(os.path.relpath(path, root).replace(os.sep, "/").encode())
                with open(path, "rb") as f:
                    h.update(f.read())
    return h.hexdigest()[:12]


def keyed_cache_dir(base: str) -> str:
    """``base/<fingerprint>``, created; sibling folders of other versions are removed."""
    fp = source_fingerprint()
    path = os.path.join(base, fp)
    os.makedirs(path, exist_ok=True)
    for old in os.listdir(base):
        full = os.path.join(base, old)
        if old != fp and len(old) == len(fp) and os.path.isdir(full):
            shutil.rmtree(full, ignore_errors=True)
    return path


def default_base() -> str:
    if os.environ.get("SAMPLING_LAB_CACHE_DIR"):
        return os.environ["SAMPLING_LAB_CACHE_DIR"]
    xdg = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(xdg, "sampling-lab", "numba")


def claim(path: str) -> str:
    """Use ``path`` as this process's Numba cache, recorded as this package's."""
    os.environ["NUMBA_CACHE_DIR"] = path
    os.environ[OWNER_VARIABLE] = PACKAGE
    return path


def configure() -> str | None:
    """Set ``NUMBA_CACHE_DIR`` to the keyed folder unless the user set it or Numba
    is already imported.  Returns the folder in use (None if unknown)."""
    inherited = os.environ.get("NUMBA_CACHE_DIR")
    owner = os.environ.get(OWNER_VARIABLE)
    if inherited and (owner is None or owner == PACKAGE):
        return inherited            # the user's choice, or ours already
    if "numba" in sys.modules:
        return inherited
    try:
        path = keyed_cache_dir(default_base())
    except OSError:
        return None                 # unwritable home: Numba falls back to __pycache__
    return claim(path)
