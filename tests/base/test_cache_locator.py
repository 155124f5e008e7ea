"""Compiled kernels are filed by package, not by path (tracer/base/cache_locator.py): a copy of
the sources elsewhere, with new file times, loads what the first place compiled (before: every
kernel compiled again in each clone, worktree, unpacked extension and ``addon/run.py``)."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys

from tracer_scenes import REPO

# One small kernel (sin_cos_2pi and its two callees): cheap to compile, and Numba says whether
# it was loaded (cache_hits) or compiled (cache_misses).
_PROBE = r"""
import json, sys
import tracer
from tracer.kernel import trig
s, c = trig.sin_cos_2pi(0.125)
assert abs(s - 2 ** -0.5) < 1e-15 and abs(c - 2 ** -0.5) < 1e-15
stats = trig.sin_cos_2pi.stats
print(json.dumps({"file": tracer.__file__, "hits": sum(stats.cache_hits.values()),
                  "misses": sum(stats.cache_misses.values())}))
"""


def _copy_package(dest):
    shutil.copytree(REPO / "tracer", dest / "tracer", ignore=shutil.ignore_patterns("__pycache__"))
    for folder, _dirs, files in os.walk(dest / "tracer"):       # new times, as an unpacked zip has
        for name in files:
            os.utime(os.path.join(folder, name), (1e9, 1e9))


def _probe(where, **cache_env):
    import json
    env = {k: v for k, v in os.environ.items() if not k.startswith(("NUMBA_", "SAMPLING_LAB_"))}
    env.update(PYTHONPATH=str(where), **{k: str(v) for k, v in cache_env.items()})
    p = subprocess.run([sys.executable, "-c", _PROBE], cwd=where, env=env, capture_output=True, text=True,
                       timeout=600)
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout.strip().splitlines()[-1])
    assert out["file"].startswith(str(where)), out
    return out


def test_a_copy_elsewhere_with_new_file_times_loads_the_first_copys_kernels(tmp_path):
    from tracer.base import jit_cache
    base = tmp_path / "cache"
    first, second = tmp_path / "a", tmp_path / "elsewhere" / "b"
    _copy_package(first)
    _copy_package(second)
    assert _probe(first, SAMPLING_LAB_CACHE_DIR=base) == {"file": str(first / "tracer" / "__init__.py"),
                                                         "hits": 0, "misses": 1}
    assert _probe(second, SAMPLING_LAB_CACHE_DIR=base) == {"file": str(second / "tracer" / "__init__.py"),
                                                          "hits": 1, "misses": 0}
    keyed = base / jit_cache.source_fingerprint(str(second / "tracer"))
    assert sorted(p.name for p in keyed.iterdir() if p.is_dir()) == ["pkg-tracer.kernel"]


def test_a_users_own_cache_folder_keeps_numbas_filing_by_path(tmp_path):
    # one folder of the user's own may serve checkouts of different versions: filing by package
    # there would load a kernel with another version's callees compiled in
    cache = tmp_path / "mine"
    first, second = tmp_path / "a", tmp_path / "elsewhere" / "b"
    _copy_package(first)
    _copy_package(second)
    assert _probe(first, NUMBA_CACHE_DIR=cache)["misses"] == 1
    assert _probe(second, NUMBA_CACHE_DIR=cache)["misses"] == 1
    names = sorted(p.name for p in cache.iterdir())
    assert len(names) == 2 and all(n.startswith("kernel_") for n in names), names


def test_folders_name_the_package_and_leave_other_functions_to_numba(tmp_path, monkeypatch):
    from numba.core import config

    from tracer.base import cache_locator, jit_cache
    from tracer.kernel import trig
    tmp_path = tmp_path / jit_cache.source_fingerprint()
    tmp_path.mkdir()
    monkeypatch.setattr(config, "CACHE_DIR", str(tmp_path))
    assert cache_locator._relative_folder(trig.sin_cos_2pi.py_func, trig.__file__) == "pkg-tracer.kernel"
    # a function in a file inside the cache folder (the generated sampler entries)
    (tmp_path / "entries" / "k1").mkdir(parents=True)
    inside = tmp_path / "entries" / "k1" / "w.py"
    inside.write_text("def f():\n    return 1\n")
    namespace = {"__name__": "w"}
    exec(compile(inside.read_text(), str(inside), "exec"), namespace)
    assert cache_locator._relative_folder(namespace["f"], str(inside)) == "cache-entries.k1"
    # a researcher's plug-in file elsewhere: Numba's own locators
    outside = tmp_path.parent / "plugin_file.py"
    assert cache_locator._relative_folder(namespace["f"], str(outside)) is None
    assert cache_locator.PackageRelativeLocator.from_function(namespace["f"], str(outside)) is None
    # a folder not keyed by these sources: Numba's own locators for the package's kernels too
    monkeypatch.setattr(config, "CACHE_DIR", str(tmp_path.parent / "mine"))
    assert cache_locator.PackageRelativeLocator.from_function(trig.sin_cos_2pi.py_func, trig.__file__) is None
