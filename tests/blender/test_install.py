"""Build the linux-x64 zip with Blender's extension tool, install it into a temporary
user folder, enable it, render with the engine and read the EXRs back.

Runs in a fresh process (tests/blender/install_check.py) because
BLENDER_USER_RESOURCES is read when bpy is imported.  Needs the linux-x64 cp311
wheels: downloaded into wheels/ when missing (PyPI).
"""
from __future__ import annotations

import json
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
HERE = pathlib.Path(__file__).resolve().parent


def _build_zip(out: pathlib.Path) -> pathlib.Path:
    sys.path.insert(0, str(ROOT / "scripts"))
    from wheel_matrix import PACKAGES
    have = [p.name.lower() for p in (ROOT / "wheels").glob("*cp311*manylinux*.whl")] \
        if (ROOT / "wheels").is_dir() else []
    if not all(any(h.startswith(f"{n.lower()}-{v}-") for h in have) for n, v in PACKAGES.items()):
        subprocess.run([sys.executable, str(ROOT / "scripts/download_wheels.py"), "--platform", "linux-x64",
                        "--python", "3.11"], check=True)
    proc = subprocess.run([sys.executable, str(ROOT / "scripts/build_extension.py"), "--platform", "linux-x64",
                           "--python", "3.11", "--output-dir", str(out)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    (zip_path,) = out.glob("sampling_lab-*-linux_x64-cp311.zip")
    return zip_path


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the CI build is the linux-x64 zip")
def test_zip_builds_installs_renders_and_reenables(tmp_path):
    zip_path = _build_zip(tmp_path / "dist")
    user = tmp_path / "user"
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(user))
    env.pop("NUMBA_CACHE_DIR", None)
    proc = subprocess.run([sys.executable, str(HERE / "install_check.py"), str(zip_path), str(tmp_path)],
                          capture_output=True, text=True, env=env, cwd=tmp_path, timeout=900)
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0, log
    assert "Policy violation" not in log, log
    info = json.loads(next(line for line in log.splitlines() if line.startswith("RESULT "))[7:])
    assert info["install"] == ["FINISHED"] and info["enabled"], log
    assert info["addon_warnings"] == {}, info["addon_warnings"]
    assert info["prefs"] == [True, 0, ""]          # AddonPreferences under the extension's package name
    # Numba's cache lives in the extension's user folder and was set before numba was imported.
    assert not info["numba_imported_at_enable"]
    assert pathlib.Path(info["numba_cache_dir"]).is_relative_to(user / "extensions")
    assert info["cache_files"] > 0
    assert "Sampling Lab | compiling kernels (first run only)" in log
    assert [info[k] for k in ("engine_after_disable", "settings_after_disable", "engine_after_enable",
                              "settings_after_enable")] == [False, False, True, True]

    from sampling_lab.tracer import read_exr
    ours, header = read_exr(tmp_path / "engine.exr")
    blenders, _ = read_exr(tmp_path / "blender.exr")
    assert ours.shape == (16, 24, 3) and np.isfinite(ours).all()
    assert (header["sampler"], header["randomize"], int(header["spp"]), header["integrator"]) == \
        ("random", "none", 16, "path")
    np.testing.assert_allclose(blenders[..., :3], ours, rtol=1e-6, atol=1e-7)
    # Diffuse plane under a constant sky: radiance = albedo x sky in every pixel.
    expected = np.array(info["expected"])
    mean = ours.reshape(-1, 3).mean(axis=0)
    se = ours.reshape(-1, 3).std(axis=0, ddof=1) / np.sqrt(ours.shape[0] * ours.shape[1])
    assert np.all(np.abs(mean - expected) <= 4 * se + 1e-5 * expected), (mean, expected, se)
