"""`python -m tracer render` as a user runs it."""
import os
import subprocess
import sys

import numpy as np
import pytest

import tracer
from tracer_scenes import REPO


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "tracer", *args], cwd=REPO, capture_output=True, text=True,
                          timeout=600)


def test_render_default_cornell_box(tmp_path):
    out = tmp_path / "box.exr"
    png = tmp_path / "box.png"
    p = run_cli("render", "-o", str(out), "--png", str(png), "--spp", "2", "--resolution", "16x16",
                "--sampler", "random", "--seed", "3")
    assert p.returncode == 0, p.stderr
    img, header = tracer.read_exr(out)
    assert img.shape == (16, 16, 3) and img.dtype == np.float32
    assert header["sampler"] == "random" and header["spp"] == 2 and header["seed"] == 3
    assert header["integrator"] == "nee"  # the bundled box's own default (no --integrator given)
    assert header["tracer_version"] == tracer.__version__
    assert float(header["seconds"]) > 0
    assert png.stat().st_size > 100
    assert p.stdout.startswith(f"{out}: 2 spp · random:none · ")      # the sampler:randomize label
    # The same render through the API is bit-identical.
    ref = tracer.render(tracer.cornell_box(16, 16), sampler="random", spp=2, seed=3, integrator="nee").image
    np.testing.assert_array_equal(img, ref)


def _minimal_env():
    # No user settings, but this session's kernel cache (building the parser loads kernels).
    env = {"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin"}
    env.update({k: os.environ[k] for k in ("NUMBA_CACHE_DIR", "SAMPLING_LAB_NUMBA_SOURCES") if k in os.environ})
    return env


@pytest.mark.parametrize("args,message", [
    (["render"], "the following arguments are required: -o/--output"),
    (["render", "missing.json", "-o", "x.exr"], "missing.json: cannot read scene file"),
    (["render", "-o", "x.exr", "--spp", "0"], "spp must be in [1, 16777216], got 0"),
    (["render", "-o", "x.exr", "--integrator", "mlt"], "invalid choice: 'mlt'"),
    (["render", "-o", "x.exr", "--resolution", "big"], "--resolution: expected WxH"),
    (["render", "-o", "x.exr", "--rr-start-depth", "0"], "give max_depth"),
    (["frobnicate"], "invalid choice: 'frobnicate'"),
])
def test_bad_arguments_exit_2_with_one_line(tmp_path, args, message):
    p = subprocess.run([sys.executable, "-m", "tracer", *args], cwd=tmp_path, capture_output=True, text=True,
                       env=_minimal_env(), timeout=600)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1, p.stderr
    assert message in lines[0]
    assert "Traceback" not in p.stderr
