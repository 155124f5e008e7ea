"""The Numba cache folders: one version never deletes another's, only folders unused
for days and not locked by a running process go, and nothing is ever cached in the
source tree (before: 22 cache files in tracer/sampling/__pycache__ when Numba was
imported before the tracer, or when the cache base could not be written)."""
import os
import shutil
import subprocess
import sys
import time

import pytest

from tracer.base import jit_cache
from session_kernels import seed_keyed_folder
from tracer_scenes import REPO

DAY = 86400.0
_HOLD = r"""
import sys, time
from tracer.base import jit_cache
jit_cache.keyed_cache_dir(sys.argv[1], sys.argv[2])
print("holding", flush=True)
time.sleep(60)
"""


def _age(folder, days):
    t = time.time() - days * DAY
    os.utime(os.path.join(folder, jit_cache.STAMP), (t, t))


def test_two_versions_in_one_base_both_survive(tmp_path):
    a = jit_cache.keyed_cache_dir(str(tmp_path), "aaaaaaaaaaaa")
    b = jit_cache.keyed_cache_dir(str(tmp_path), "bbbbbbbbbbbb")
    a2 = jit_cache.keyed_cache_dir(str(tmp_path), "aaaaaaaaaaaa")
    assert a2 == a and os.path.isdir(a) and os.path.isdir(b)
    # Before: each call removed every other 12-character folder, so a and b deleted each other.
    assert {"aaaaaaaaaaaa", "bbbbbbbbbbbb"} <= set(os.listdir(tmp_path))


def test_only_folders_unused_for_days_and_not_in_use_are_removed(tmp_path):
    base = str(tmp_path)
    old = jit_cache.keyed_cache_dir(base, "0123456789ab")
    recent = jit_cache.keyed_cache_dir(base, "cccccccccccc")
    jit_cache._held.pop(old).close()          # this process stops using both
    jit_cache._held.pop(recent).close()
    _age(old, jit_cache.MAX_UNUSED_DAYS + 1)
    _age(recent, jit_cache.MAX_UNUSED_DAYS - 1)
    os.makedirs(os.path.join(base, "not-a-cache"))
    holder = subprocess.Popen([sys.executable, "-c", _HOLD, base, "dddddddddddd"], cwd=REPO,
                              env=dict(os.environ, PYTHONPATH=str(REPO)), stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "holding"
        _age(os.path.join(base, "dddddddddddd"), 30)      # old stamp, but a running process uses it
        jit_cache.keyed_cache_dir(base, "eeeeeeeeeeee")
        names = set(os.listdir(base))
    finally:
        holder.kill()
        holder.wait()
        holder.stdout.close()
    assert "0123456789ab" not in names
    assert {"cccccccccccc", "dddddddddddd", "eeeeeeeeeeee", "not-a-cache"} <= names
    jit_cache.keyed_cache_dir(base, "ffffffffffff")        # the holder is gone: its old folder goes too
    assert "dddddddddddd" not in os.listdir(base)


def _cache_files_in_tree():
    return {str(p) for p in (REPO / "tracer").rglob("__pycache__/*") if p.suffix in (".nbi", ".nbc")}


_RENDER = r"""
import numba                       # Numba first: it has read its configuration already
import tracer
r = tracer.render(tracer.cornell_box(4, 4), spp=1, sampler="random")
tracer.points("sobol", 4, 3)
print(numba.config.CACHE_DIR)
"""


def test_no_cache_file_in_the_source_tree(tmp_path):
    """Numba imported first and an unwritable cache base: the kernels are cached in the
    per-user temporary folder, none under tracer/**/__pycache__."""
    before = _cache_files_in_tree()
    (tmp_path / "file").write_text("")
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    fallback = os.path.join(str(tmp), os.path.basename(jit_cache.fallback_dir()))
    # Start from this session's kernels (same sources; filed by package, so a copy elsewhere
    # serves: tracer/base/cache_locator.py); before, the add-on tests' own folder was copied
    # and held none of `tracer`'s kernels: a full compile, 170 s in CI.
    seed_keyed_folder(fallback)
    env = {k: v for k, v in os.environ.items() if not k.startswith(("NUMBA_", "SAMPLING_LAB_"))}
    env.update(PYTHONPATH=str(REPO), TMPDIR=str(tmp), SAMPLING_LAB_CACHE_DIR=str(tmp_path / "file" / "numba"))
    p = subprocess.run([sys.executable, "-c", _RENDER], cwd=REPO, env=env, capture_output=True, text=True,
                       timeout=600)
    assert p.returncode == 0, p.stderr
    used = p.stdout.strip().splitlines()[-1]
    assert used.startswith(fallback + os.sep), used
    assert any(f.endswith(".nbi") for _, _, files in os.walk(used) for f in files)
    assert _cache_files_in_tree() - before == set()


def test_configure_never_returns_none(tmp_path, monkeypatch):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setenv("SAMPLING_LAB_CACHE_DIR", str(tmp_path / "f" / "x"))
    (tmp_path / "f").write_text("")
    monkeypatch.setattr(jit_cache, "fallback_dir", lambda: str(tmp_path / "f" / "y"))   # unwritable too
    monkeypatch.setitem(sys.modules, "numba", None)      # not imported: leave Numba's config alone
    path = jit_cache.configure()
    assert path and os.path.isdir(path) and not path.startswith(str(REPO))
    assert os.environ["NUMBA_CACHE_DIR"] == path
    shutil.rmtree(path)


@pytest.fixture(autouse=True)
def _keep_environment(monkeypatch):
    # configure() claims NUMBA_CACHE_DIR for the process; give the session's value back.
    for k in ("NUMBA_CACHE_DIR", jit_cache.OWNER_VARIABLE):
        if k in os.environ:
            monkeypatch.setenv(k, os.environ[k])
        else:
            monkeypatch.delenv(k, raising=False)
