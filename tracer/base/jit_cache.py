"""Where Numba keeps compiled kernels.

Numba's on-disk cache checks only the source file that defines a kernel, not
the files of the functions it calls, so after an update of (say) the sampler
library a cached render kernel would still run the old samplers.  The tracer
therefore keeps its cache in a folder keyed by a fingerprint of all its
sources: ``$SAMPLING_LAB_CACHE_DIR`` or ``$XDG_CACHE_HOME/sampling-lab/numba``
(default ``~/.cache/sampling-lab/numba``) ``/<fingerprint>``.  A user's own
``NUMBA_CACHE_DIR`` is respected; inside Blender the add-on chooses the folder.

The kernels are filed inside that folder by package and module
(:mod:`.cache_locator`: ``pkg-tracer.kernel``, ``pkg-sampling_lab.tracer.kernel``), not
by their path on disk, so one folder serves the same sources wherever they lie and
under whatever package name they are imported (``tracer`` on the command line,
``sampling_lab.tracer`` in the tests and ``addon/run.py``, ``bl_ext.<repo>.sampling_lab.tracer``
in Blender) without one package ever loading another's kernels.  Whoever sets
``NUMBA_CACHE_DIR`` for these sources records their fingerprint in
``SAMPLING_LAB_NUMBA_SOURCES``; a process of other sources (another version's
``python -m tracer`` started from Blender) then uses its own folder.
This module must not import Numba: it runs before Numba reads its config.
"""
from __future__ import annotations

import contextlib
import hashlib
import os
import shutil
import sys
import tempfile
import time

try:
    import fcntl
except ImportError:               # Windows: stamps and an O_EXCL lock file only
    fcntl = None

_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))     # the tracer package (this is base/)
OWNER_VARIABLE = "SAMPLING_LAB_NUMBA_SOURCES"      # the fingerprint of the sources NUMBA_CACHE_DIR was set for


def source_fingerprint(root: str = _ROOT) -> str:
    """Short SHA-1 of the names and contents of every ``.py`` file under ``root``
    (the same for every package name the sources are imported under: a Dask worker's
    ``tracer`` and a Blender client's ``bl_ext.user_default.sampling_lab.tracer``)."""
    h = hashlib.sha1()
    for folder, dirs, files in sorted(os.walk(root)):
        dirs[:] = sorted(d for d in dirs if d != "__pycache__")
        for name in sorted(files):
            if name.endswith(".py"):
                path = os.path.join(folder, name)
                h.update(os.path.relpath(path, root).replace(os.sep, "/").encode())
                with open(path, "rb") as f:
                    h.update(f.read())
    return h.hexdigest()[:12]


STAMP = "last-used"           # touched on every use of a keyed folder (its mtime is the last use)
IN_USE = "in-use.lock"        # every process using a folder holds a shared lock on this file
LOCK = ".prune.lock"          # in the base folder: one pruner at a time
MAX_UNUSED_DAYS = 14          # folders of other versions unused this long are removed
_held = {}                    # folder -> open file holding this process's shared lock


def keyed_cache_dir(base: str, fingerprint: str | None = None, max_unused_days: float = MAX_UNUSED_DAYS) -> str:
    """``base/<fingerprint>``, created and marked as used by this process.

    Folders of other versions are removed only when unused for ``max_unused_days``
    (their stamp file's age) and not in use by a running process (none holds
    the lock on their ``in-use.lock``), one pruner at a time (a lock on the base
    folder): two versions running side by side never delete each other's cache.
    """
    fp = fingerprint or _own_fingerprint()
    path = os.path.join(base, fp)
    os.makedirs(path, exist_ok=True)
    _mark_used(path)
    _prune(base, fp, max_unused_days)
    return path


def _mark_used(path):
    with open(os.path.join(path, STAMP), "a"):
        pass
    os.utime(os.path.join(path, STAMP))
    if fcntl is not None and path not in _held:
        fh = open(os.path.join(path, IN_USE), "a")
        fcntl.flock(fh, fcntl.LOCK_SH)
        _held[path] = fh                  # released when the process ends


def _last_use(path):
    try:
        return os.path.getmtime(os.path.join(path, STAMP))
    except OSError:
        return os.path.getmtime(path)


def _in_use(path):
    """True if a running process holds the folder's lock (unknown without fcntl: no)."""
    if fcntl is None:
        return False
    try:
        fh = open(os.path.join(path, IN_USE), "a")
    except OSError:
        return True
    with fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            return True
        fcntl.flock(fh, fcntl.LOCK_UN)
        return False


def _prune(base, keep, max_unused_days):
    limit = time.time() - max_unused_days * 86400.0
    with _base_lock(base) as locked:
        if not locked:
            return                        # another process prunes now
        for name in os.listdir(base):
            full = os.path.join(base, name)
            if name == keep or not _is_fingerprint(name) or not os.path.isdir(full):
                continue
            try:
                if _last_use(full) < limit and not _in_use(full):
                    shutil.rmtree(full, ignore_errors=True)
            except OSError:
                continue


def _is_fingerprint(name):
    return len(name) == 12 and all(ch in "0123456789abcdef" for ch in name)


@contextlib.contextmanager
def _base_lock(base):
    """Exclusive, non-blocking lock of ``base`` (flock, else an O_EXCL lock file);
    yields whether it was obtained."""
    lock_path = os.path.join(base, LOCK)
    if fcntl is not None:
        with open(lock_path, "a") as fh:
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                yield False
                return
            try:
                yield True
            finally:
                fcntl.flock(fh, fcntl.LOCK_UN)
        return
    try:
        fd = os.open(lock_path, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        # A lock file older than an hour was left by a process that died while pruning.
        with contextlib.suppress(OSError):
            if time.time() - os.path.getmtime(lock_path) > 3600:
                os.unlink(lock_path)
        yield False
        return
    os.close(fd)
    try:
        yield True
    finally:
        with contextlib.suppress(OSError):
            os.unlink(lock_path)


def fallback_dir() -> str:
    """A per-user folder in the temporary directory, for when the default base
    cannot be written (never the source tree, where Numba would fall back to)."""
    user = getattr(os, "getuid", lambda: os.environ.get("USERNAME", "user"))()
    return os.path.join(tempfile.gettempdir(), f"sampling-lab-numba-{user}")


def _writable(path):
    try:
        tempfile.TemporaryFile(dir=path).close()       # Numba's own test of a cache folder
        return True
    except OSError:
        return False


def default_base() -> str:
    if os.environ.get("SAMPLING_LAB_CACHE_DIR"):
        return os.environ["SAMPLING_LAB_CACHE_DIR"]
    xdg = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(xdg, "sampling-lab", "numba")


def claim(path: str) -> str:
    """Use ``path`` as this process's Numba cache, recorded as these sources'."""
    os.environ["NUMBA_CACHE_DIR"] = path
    os.environ[OWNER_VARIABLE] = _own_fingerprint()
    return path


_FINGERPRINT = None


def _own_fingerprint():
    global _FINGERPRINT
    if _FINGERPRINT is None:
        _FINGERPRINT = source_fingerprint()
    return _FINGERPRINT


def inherited() -> str | None:
    """``NUMBA_CACHE_DIR`` when it serves these sources: the user's own (no record) or one
    set for the same sources (e.g. by the Blender process that started this one); else None."""
    path = os.environ.get("NUMBA_CACHE_DIR")
    owner = os.environ.get(OWNER_VARIABLE)
    return path if path and owner in (None, _own_fingerprint()) else None


class _AfterNumbaCaching:
    """A ``sys.meta_path`` finder that runs :func:`.cache_locator.install` right after
    ``numba.core.caching`` is first executed, whoever imports Numba first."""

    def find_spec(self, name, path=None, target=None):
        if name != "numba.core.caching" or getattr(self, "_busy", False):
            return None
        import importlib.util
        self._busy = True              # the lookup below goes through sys.meta_path again
        try:
            spec = importlib.util.find_spec(name)
        finally:
            self._busy = False
        if spec is None or spec.loader is None or not hasattr(spec.loader, "exec_module"):
            return spec
        run = spec.loader.exec_module

        def exec_module(module, _run=run):
            _run(module)
            _install_locator()
        spec.loader.exec_module = exec_module
        return spec


def _install_locator():
    from .cache_locator import install
    install(_own_fingerprint())


def file_kernels_by_package() -> None:
    """Have Numba file this package's kernels by package, not by path on disk
    (:mod:`.cache_locator`): at once if Numba's caching module is loaded, else the
    moment it is (this module must not import Numba itself)."""
    if "numba.core.caching" in sys.modules:
        _install_locator()
    elif not any(isinstance(f, _AfterNumbaCaching) for f in sys.meta_path):
        sys.meta_path.insert(0, _AfterNumbaCaching())


def configure() -> str | None:
    """Set Numba's cache folder to the keyed folder unless the user set
    ``NUMBA_CACHE_DIR``.  Returns the folder in use.

    The keyed folder is under :func:`default_base`, else (not writable) under
    :func:`fallback_dir`, else a new temporary folder: never None, since Numba
    would then write its cache next to the sources.  If Numba is already
    imported, its configuration is updated too (it reads the folder when the
    tracer's kernels are defined, which happens after this)."""
    kept = inherited()
    if kept:
        return kept                 # the user's choice, or one for these sources already
    path = None
    for base in (default_base(), fallback_dir()):
        try:
            candidate = keyed_cache_dir(base)
        except OSError:
            continue
        if _writable(candidate):
            path = candidate
            break
    if path is None:
        path = tempfile.mkdtemp(prefix="sampling-lab-numba-")
    claim(path)
    numba = sys.modules.get("numba")
    if numba is not None:
        numba.config.CACHE_DIR = path
    return path
