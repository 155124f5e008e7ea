"""Scripted runs: ``addon/run.py`` with the bpy module, as ``blender -b`` would run them."""
from __future__ import annotations

import os
import pathlib
import subprocess
import sys

import bpy
import numpy as np
import pytest

import scene_builders as sb
from sampling_lab import tracer

ROOT = pathlib.Path(__file__).resolve().parents[2]
RUN = ROOT / "addon" / "run.py"
IGNORE = {"seconds", "samples_per_second", "export_seconds", "threads"}


@pytest.fixture(scope="module")
def user_dir(tmp_path_factory):
    """One Blender user folder for the module's subprocesses (they share one Numba cache)."""
    return tmp_path_factory.mktemp("blender_user")


@pytest.fixture
def blend(empty_scene, tmp_path):
    """A saved .blend with Sampling Lab settings stored in it."""
    scene = empty_scene
    sb.add_camera(location=(0, -5, 0.5))
    sb.set_resolution(20, 16)
    sb.add_box("Floor", (-3, -3, -1.1), (3, 3, -1.0), sb.new_material("Grey", color=(0.5, 0.5, 0.5)))
    sb.add_box("Block", (-0.5, -0.5, -1.0), (0.5, 0.5, 0.0), sb.new_material("Red", color=(0.8, 0.1, 0.1)))
    sb.set_world((0.4, 0.5, 0.6))
    s = scene.sampling_lab
    s.sampler, s.randomize, s.spp, s.seed, s.integrator, s.max_depth = "random", "none", 3, 7, "path", 5
    s.exr_path = "//stored.exr"
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_depth = "8"
    path = tmp_path / "scene.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    return path


def run(args, user_dir, cwd):
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(user_dir))      # NUMBA_CACHE_DIR: conftest's
    return subprocess.run([sys.executable, str(RUN), *map(str, args)], capture_output=True, text=True, env=env,
                          cwd=cwd, timeout=600)


def test_blender_style_frame_render_uses_stored_settings(blend, user_dir, tmp_path):
    # = blender -b scene.blend -E SAMPLING_LAB -o //render_ -F OPEN_EXR -f 1
    proc = run([blend, "-E", "SAMPLING_LAB", "-o", "//render_", "-F", "OPEN_EXR", "-f", "1"], user_dir, tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    frame, _ = tracer.read_exr(tmp_path / "render_0001.exr")
    ours, header = tracer.read_exr(tmp_path / "stored.exr")
    assert (header["sampler"], int(header["spp"]), int(header["seed"]), header["integrator"],
            header["max_depth"]) == ("random", 3, 7, "path", 5)
    assert frame.shape[:2] == (16, 20)
    np.testing.assert_allclose(frame[..., :3], ours, rtol=2e-3, atol=1e-3)       # half-float EXR of our image


def test_overrides_from_the_command_line(blend, user_dir, tmp_path):
    out = tmp_path / "out.exr"
    proc = run([blend, "--", "--sampler", "halton", "--randomize", "owen", "--spp", "4", "--seed", "2",
                "-o", out], user_dir, tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    image, header = tracer.read_exr(out)
    assert (header["sampler"], header["randomize"], int(header["spp"]), int(header["seed"])) == \
        ("halton", "owen", 4, 2)
    assert not (tmp_path / "stored.exr").exists()          # -o replaced the stored EXR path
    # identical to rendering the same file in this process with the same settings
    bpy.ops.wm.open_mainfile(filepath=str(blend))
    scene = bpy.context.scene
    s = scene.sampling_lab
    s.sampler, s.randomize, s.spp, s.seed = "halton", "owen", 4, 2
    s.exr_path = str(tmp_path / "inproc.exr")
    bpy.ops.render.render()
    again, _ = tracer.read_exr(tmp_path / "inproc.exr")
    _, h2 = tracer.read_exr(tmp_path / "inproc.exr")
    assert {k: v for k, v in header.items() if k not in IGNORE} == {k: v for k, v in h2.items() if k not in IGNORE}
    assert np.array_equal(image, again)


@pytest.mark.parametrize("args,message", [
    (["--", "--sampler", "nope"], "error: --sampler: unknown value 'nope'; valid: random, xorshift"),
    (["--", "--spp", "0"], "error: --spp: 0 is outside [1, 1048576]"),
    (["--", "--bogus"], "error: addon/run.py --: unrecognized arguments: --bogus"),
    # valid values, an invalid combination: the add-on's prepare_render line, before anything is rendered
    (["--", "--sampler", "sobol", "--randomize", "jitter"],
     "error: Randomization: sobol does not support jitter randomization; choose one of: none, cranley-patterson"),
])
def test_bad_arguments_exit_2_with_one_line(blend, user_dir, tmp_path, args, message):
    proc = run([blend, *args], user_dir, tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines()[-1].startswith(message), proc.stderr


def test_missing_blend_file(user_dir, tmp_path):
    proc = run([tmp_path / "missing.blend", "-f", "1"], user_dir, tmp_path)
    assert proc.returncode == 2 and proc.stderr.strip().endswith("missing.blend: no such .blend file")


@pytest.mark.skipif(os.environ.get("SAMPLING_LAB_NO_BLENDER_MATRIX") == "1",
                    reason="SAMPLING_LAB_NO_BLENDER_MATRIX=1 (no PyPI access for the bpy venvs)")
def test_bpy_without_the_tracer_packages_says_what_to_install(tmp_path):
    """A clean bpy 4.2.0 venv (bpy only): one error line naming the packages, status 2 --
    not a traceback per package, and not bpy 4.2's SIGSEGV (139) at shutdown."""
    sys.path.insert(0, str(ROOT / "scripts"))
    import blender_matrix
    exe = blender_matrix.bpy_venvs.ensure_venv("4.2.0")
    proc = subprocess.run([str(exe), str(RUN), str(ROOT / "sample_scenes" / "cornell.blend"), "--", "--spp", "1",
                           "-o", str(tmp_path / "x.exr")], capture_output=True, text=True,
                          env=blender_matrix.clean_env(tmp_path / "user"), cwd=tmp_path, timeout=300)
    log = proc.stdout + proc.stderr
    assert proc.returncode == 2, log
    errors = [line for line in proc.stderr.splitlines() if line.startswith("error:")]
    assert errors == [f"error: missing Python packages numba llvmlite OpenEXR for Python 3.11: install the "
                      f"Sampling Lab extension zip made for this Blender (it bundles them), or run: {exe} -m pip "
                      f"install numba llvmlite OpenEXR"], log
    assert "Traceback" not in log and "compiling kernels" not in log and not (tmp_path / "x.exr").exists()
