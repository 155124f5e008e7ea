"""Where the add-on keeps its files, the Numba cache set-up, the add-on
preferences' values and the background kernel compilation.

``NUMBA_CACHE_DIR`` must be set before Numba is first imported (Numba reads it
once); :func:`configure_numba_cache` runs from ``register()``, which imports
neither Numba nor the tracer.  :func:`start_background_compile` compiles (or
loads from the cache) the tracer's kernels in a worker thread that touches no
bpy data, so that the first F12 or Rendered viewport does not wait for it.
"""
from __future__ import annotations

import importlib
import os
import shutil
import sys
import threading
import time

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
    (:mod:`tracer.base.jit_cache`, which does not import Numba).
    """
    from ..tracer.base.jit_cache import keyed_cache_dir
    return keyed_cache_dir(base)


def preferences():
    """The add-on's preferences (``AddonPreferences``), or None while not enabled."""
    addon = bpy.context.preferences.addons.get(ROOT_PACKAGE)
    return getattr(addon, "preferences", None) if addon is not None else None


def cache_base() -> str:
    """The folder holding the kernel cache: the preference's folder (a ``sampling_lab_numba``
    folder inside it, so clearing never touches the user's files) or the extension's user folder."""
    prefs = preferences()
    chosen = getattr(prefs, "cache_dir", "") if prefs is not None else ""
    if chosen:
        path = os.path.join(bpy.path.abspath(chosen), "sampling_lab_numba")
        os.makedirs(path, exist_ok=True)
        return path
    return user_dir("numba_cache")


def default_threads() -> int | None:
    """Worker threads for scenes whose Threads setting is 0 (None: all cores)."""
    prefs = preferences()
    n = int(getattr(prefs, "default_threads", 0)) if prefs is not None else 0
    return min(n, os.cpu_count() or n) if n > 0 else None


def configure_numba_cache() -> str | None:
    """Point Numba's on-disk cache at the add-on's folder (before Numba is imported).

    The folder is ``<cache_base()>/<tracer fingerprint>``.
    Returns it, or the user's own ``NUMBA_CACHE_DIR`` when that is set, or None
    when Numba was already imported by someone else (then its cache location
    cannot change; kernels still work, cached wherever that process said).
    """
    if "numba" in sys.modules:
        return None
    from ..tracer.base import jit_cache
    kept = jit_cache.inherited()
    if kept:
        return kept             # the user's cache, or one for these sources already: keep it
    return jit_cache.claim(numba_cache_dir(cache_base()))


def _cache_folder() -> str:
    return os.environ.get("NUMBA_CACHE_DIR") or numba_cache_dir(cache_base())


def cache_folder() -> str:
    """The kernel cache folder this process uses."""
    return _cache_folder()


def folder_size(path: str) -> int:
    """Bytes in the files under ``path`` (0 if it does not exist)."""
    total = 0
    for folder, _dirs, files in os.walk(path):
        for f in files:
            try:
                total += os.path.getsize(os.path.join(folder, f))
            except OSError:
                pass
    return total


def clear_cache() -> int:
    """Delete the compiled kernels of the cache folder in use; returns the bytes freed.

    Kernels already loaded in this Blender keep working; the next Blender
    compiles them again (about half a minute).
    """
    folder = _cache_folder()
    freed = folder_size(folder)
    for name in os.listdir(folder) if os.path.isdir(folder) else ():
        full = os.path.join(folder, name)
        if os.path.isdir(full):
            shutil.rmtree(full, ignore_errors=True)
        else:
            try:
                os.remove(full)
            except OSError:
                pass
    return freed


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


class CompileState:
    """What the background compilation is doing (read by the preferences panel)."""

    def __init__(self):
        self.thread = None
        self.started = None
        self.seconds = None
        self.error = None

    @property
    def running(self) -> bool:
        return self.thread is not None and self.thread.is_alive()

    def describe(self) -> str:
        if self.running:
            return f"compiling kernels in the background ({time.perf_counter() - self.started:.0f} s so far)"
        if self.error:
            return f"background compilation failed: {self.error}"
        if self.seconds is not None:
            return f"kernels ready ({self.seconds:.1f} s after enabling)"
        return "kernels ready" if kernels_warm() else "kernels not compiled yet (the first render compiles them)"


COMPILE = CompileState()


def warm_up() -> None:
    """Compile (or load from the cache) every kernel a default render uses: a 4x4 Cornell box
    with the default sampler (Sobol', Owen) and integrator (next-event estimation), 1 spp."""
    from ..tracer import render
    from ..tracer.scene.scenes import cornell_box
    render(cornell_box(width=4, height=4), sampler="sobol", randomize="owen", spp=1, integrator="nee")
    mark_kernels_warm()


def _compile_worker(state: CompileState) -> None:
    try:
        problem = dependency_problem()
        if problem:
            state.error = problem
            return
        warm_up()
        state.seconds = time.perf_counter() - state.started
    except Exception as exc:            # shown in the preferences; a render would report it too
        state.error = f"{type(exc).__name__}: {exc}"


def start_background_compile(state: CompileState = COMPILE) -> CompileState:
    """Start :func:`warm_up` in a daemon thread (once; touches no bpy data)."""
    if state.running or state.seconds is not None:
        return state
    state.error = None
    state.started = time.perf_counter()
    state.thread = threading.Thread(target=_compile_worker, args=(state,), name="sampling-lab-compile", daemon=True)
    state.thread.start()
    return state


def compile_on_enable_wanted(prefs, background: bool) -> bool:
    """Background compilation after enabling: on by preference, never in ``blender -b`` runs
    (their render follows at once and would only wait for the same compile lock)."""
    return not background and bool(getattr(prefs, "background_compile", True))


def _compile_timer():
    """Runs on the main thread shortly after register(), when the preferences exist."""
    if compile_on_enable_wanted(preferences(), bpy.app.background):
        start_background_compile()
    return None


def schedule_background_compile() -> None:
    if not bpy.app.background and not bpy.app.timers.is_registered(_compile_timer):
        bpy.app.timers.register(_compile_timer, first_interval=0.5)


def cancel_background_compile_timer() -> None:
    if bpy.app.timers.is_registered(_compile_timer):
        bpy.app.timers.unregister(_compile_timer)
