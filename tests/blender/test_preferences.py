"""Add-on preferences (cache folder and size, Clear Cache, default threads, background compile)."""
from __future__ import annotations

import os
import threading

import bpy
import pytest

from sampling_lab.addon import preferences, runtime
from sampling_lab.addon.prepare import render_arguments


@pytest.fixture
def prefs(empty_scene):
    """The add-on's preferences entry, as Blender creates it when the add-on is enabled
    (after empty_scene: loading factory settings resets the preferences)."""
    addons = bpy.context.preferences.addons
    entry = addons.get(runtime.ROOT_PACKAGE)
    if entry is None:
        entry = addons.new()
        entry.module = runtime.ROOT_PACKAGE
    p = entry.preferences
    yield p
    p.default_threads, p.cache_dir, p.background_compile = 0, "", True


def test_defaults_follow_the_issue(prefs):
    assert runtime.preferences() == prefs
    assert (prefs.background_compile, prefs.default_threads, prefs.cache_dir) == (True, 0, "")
    assert type(prefs).bl_idname == runtime.ROOT_PACKAGE


def test_default_threads_apply_when_the_scene_says_0(prefs, empty_scene):
    s = empty_scene.sampling_lab
    assert s.threads == 0 and render_arguments(s)["threads"] is None          # all cores
    prefs.default_threads = 1
    assert render_arguments(s)["threads"] == 1
    s.threads = 2
    assert render_arguments(s)["threads"] == 2                                # the scene's own value wins
    prefs.default_threads = 4096
    s.threads = 0
    assert render_arguments(s)["threads"] == os.cpu_count()                   # never more than the cores


def test_cache_folder_preference_gets_its_own_subfolder(prefs, tmp_path):
    (tmp_path / "abcdefabcdef").mkdir()          # a user folder named like a fingerprint: never touched
    prefs.cache_dir = str(tmp_path)
    assert runtime.cache_base() == str(tmp_path / "sampling_lab_numba")
    assert (tmp_path / "abcdefabcdef").is_dir()


def test_clear_cache_reports_and_removes_the_cache(prefs, tmp_path, monkeypatch):
    cache = tmp_path / "numba" / "0123456789ab"
    (cache / "sub").mkdir(parents=True)
    (cache / "k.nbi").write_bytes(b"x" * 1000)
    (cache / "sub" / "k.nbc").write_bytes(b"y" * 2345)
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(cache))
    assert runtime.cache_folder() == str(cache)
    assert runtime.folder_size(str(cache)) == 3345
    assert bpy.ops.sampling_lab.clear_cache() == {"FINISHED"}
    assert cache.is_dir() and list(cache.iterdir()) == []
    assert preferences._cache_size(str(cache)) == 0


def test_background_compile_compiles_and_marks_the_cache_warm(addon):
    state = runtime.CompileState()
    runtime.start_background_compile(state)
    assert isinstance(state.thread, threading.Thread) and state.thread.daemon
    state.thread.join(600)
    assert state.error is None and state.seconds is not None, state.error
    assert runtime.kernels_warm()
    assert state.describe().startswith("kernels ready (")
    assert runtime.start_background_compile(state).thread is state.thread       # once per session


def test_background_compile_is_off_in_background_runs_and_by_preference():
    on, off = type("P", (), {"background_compile": True}), type("P", (), {"background_compile": False})
    assert runtime.compile_on_enable_wanted(on, background=False)
    assert not runtime.compile_on_enable_wanted(off, background=False)
    assert not runtime.compile_on_enable_wanted(on, background=True)        # blender -b: the render follows
    assert runtime.compile_on_enable_wanted(None, background=False)         # preferences not created yet
