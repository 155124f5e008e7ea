"""Fixtures for the add-on tests: the real ``bpy`` module (PyPI bpy==5.0.1 on Python 3.11,
bpy==5.3.1 on Python 3.13).

The repository root is the extension package; it is imported as
``sampling_lab`` through a symlink in ``.pytest_cache/sampling_lab_pkg`` (so ``addon/``'s
relative imports of ``..tracer`` work exactly as in the installed extension),
registered once per session, and every test starts from an empty scene.
"""
from __future__ import annotations

import os
import pathlib
import sys

import pytest

bpy = pytest.importorskip("bpy", reason="the add-on tests need the bpy module (pip install -e '.[test]')")

ROOT = pathlib.Path(__file__).resolve().parents[2]
HERE = pathlib.Path(__file__).resolve().parent
for _p in (HERE, ROOT / "scripts"):          # test helpers, scene_builders.py
    if str(_p) not in sys.path:
        sys.path.insert(0, str(_p))

# A fixed folder (kept between sessions; parallel sessions share it).
_LINK_DIR = ROOT / ".pytest_cache" / "sampling_lab_pkg"
_LINK_DIR.mkdir(parents=True, exist_ok=True)
_link = _LINK_DIR / "sampling_lab"
if not (_link.is_symlink() and _link.resolve() == ROOT):
    tmp_link = _LINK_DIR / f"sampling_lab.{os.getpid()}"
    os.symlink(ROOT, tmp_link)
    os.replace(tmp_link, _link)          # atomic: parallel sessions never see a half-made link
sys.path.insert(0, str(_LINK_DIR))

import sampling_lab  # noqa: E402

# One Numba cache for this process and the add-on subprocesses of the tests: the keyed
# folder that `python -m tracer` of this checkout uses (README command 1 fills it), since a
# folder serves the same sources under every package name (kernels filed by package:
# tracer/base/cache_locator.py).  Claimed before Numba compiles anything of the add-on,
# and kept by the subprocesses (SAMPLING_LAB_NUMBA_SOURCES: the same sources).
# The install test (test_install.py) checks the add-on's user-folder cache.
from sampling_lab.tracer.base import jit_cache  # noqa: E402

jit_cache.claim(jit_cache.configure())


@pytest.fixture(scope="session")
def addon():
    """The registered add-on package (``sampling_lab``)."""
    sampling_lab.register()
    yield sampling_lab
    sampling_lab.unregister()


@pytest.fixture
def empty_scene(addon):
    """An empty factory scene with the Sampling Lab engine selected."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = "SAMPLING_LAB"
    yield scene
