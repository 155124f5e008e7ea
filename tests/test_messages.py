"""The messages of issue 26, item 10: a cold compile says so at once, a .blend given to `render`
says what `render` reads and how to export one, `view --scene cornell` works, a length mismatch
of --a and --dims is named, `view --dims` beyond a sampler's dimensions names the range, and the
blue-noise samplers beyond their tiles' spp warn that the blue-noise property ends there."""
from __future__ import annotations

import json
import os
import pathlib
import re
import shlex
import subprocess
import sys

import numpy as np

from cli_runner import run_cli
from session_kernels import seed_keyed_folder
from tracer_scenes import REPO


def _clean_env(**extra):
    """This environment without a Numba cache of the session's (the tracer picks its keyed folder)."""
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "SAMPLING_LAB_NUMBA_SOURCES")}
    env.update(PYTHONPATH=str(REPO), **extra)
    return env


def _cache_without_the_render_kernel(base):
    """``base/<fingerprint>``: a copy of this session's kernels (filed by package, so a copy
    serves: tracer/base/cache_locator.py) without the render kernel's files, so that a run
    compiles the render kernel alone (seconds) and its callees load."""
    from numba.core import config

    from tracer.kernel.integrator import render_rows
    keyed = pathlib.Path(seed_keyed_folder(base))
    folder = keyed / os.path.relpath(render_rows._cache._cache_path, config.CACHE_DIR)
    for f in folder.glob(render_rows._cache._impl.filename_base + ".*"):
        f.unlink()
    return keyed


def test_first_run_in_a_new_cache_announces_the_compile_at_once(tmp_path, monkeypatch):
    argv = [sys.executable, "-m", "tracer", "render", "--resolution", "8", "--spp", "1", "-q",
            "-o", str(tmp_path / "x.exr")]
    notice = (r"compiling the renderer's kernels \(first run with this version; about (\d+)-(\d+) "
              r"(s|minutes) on this machine, once\)\n")
    # An empty cache: the line comes at once, before any kernel compiles (then stop the compile,
    # minutes on 2 cores, which the next run does with a cache lacking only the render kernel).
    p = subprocess.Popen(argv, cwd=tmp_path, env=_clean_env(SAMPLING_LAB_CACHE_DIR=str(tmp_path / "empty")),
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    first = p.stderr.readline()          # read while the compile runs: the line comes before it, not after
    alive = p.poll() is None
    p.kill()
    p.communicate(timeout=60)
    assert alive, "the process had ended before the first stderr line was read"
    m = re.fullmatch(notice, first)
    assert m and int(m.group(1)) < int(m.group(2)), first
    # The render kernel not cached: announced, compiled, said how long, recorded
    cache = tmp_path / "cache"
    keyed = _cache_without_the_render_kernel(cache)
    env = _clean_env(SAMPLING_LAB_CACHE_DIR=str(cache))
    p = subprocess.Popen(argv, cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    first = p.stderr.readline()
    alive = p.poll() is None
    stdout, rest = p.communicate(timeout=1500)
    assert p.returncode == 0, first + rest
    assert alive, "the process had ended before the first stderr line was read"
    assert re.fullmatch(notice, first), first
    done = re.search(r"^compiled the renderer's kernels in (\d+(\.\d)?) (s|minutes) \(later runs load them "
                     r"from the cache\)$", rest, re.M)
    assert done, rest
    # the compile's own time is recorded next to the keyed folder and is the next estimate
    recorded = json.loads((cache / "compile-seconds.json").read_text())["seconds"]
    assert recorded > 0.05
    from tracer.base import compile_notice
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(keyed))
    assert compile_notice.estimate().endswith("on this machine, as its last compile took")
    # a second run loads the kernels: no notice
    again = subprocess.run(argv, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0 and "compiling" not in again.stderr, again.stderr


def test_render_of_a_blend_file_says_what_render_reads_and_how_to_export(tmp_path):
    blend = os.path.relpath(REPO / "sample_scenes" / "cornell.blend")
    rc, _, err = run_cli(["render", blend, "-o", str(tmp_path / "x.exr")])
    assert rc == 2 and err.count("\n") == 1, err
    assert "is a Blender file: `render` reads exported scene files (.json with its .npz)" in err
    assert "addon/run.py" in err and "sampling_lab.export_scene" in err and "Export Sampling Lab Scene" in err
    assert "UTF-8" not in err
    # the export command the line names works as written (bpy module), and its scene renders
    command = re.search(r"export one with `(python [^`]+)`", err).group(1)
    args = shlex.split(command)
    args[0] = sys.executable
    out = tmp_path / args[args.index("--export") + 1]
    args[args.index("--export") + 1] = str(out)
    p = subprocess.run(args, cwd=os.getcwd(), capture_output=True, text=True, timeout=600, env=_clean_env())
    assert p.returncode == 0 and out.exists(), p.stderr
    rc, stdout, err = run_cli(["render", str(out), "--resolution", "8", "--spp", "1", "-q", "-o", str(tmp_path / "y.exr")])
    assert rc == 0, err
    # a Blender file under another name is recognised by its first bytes (zstd-compressed here)
    disguised = tmp_path / "scene.json"
    disguised.write_bytes((REPO / "sample_scenes" / "cornell.blend").read_bytes())
    rc, _, err = run_cli(["render", str(disguised), "-o", str(tmp_path / "x.exr")])
    assert rc == 2 and "is a Blender file" in err


def test_view_scene_takes_the_scene_names_study_takes(tmp_path):
    png = tmp_path / "v.png"
    rc, stdout, err = run_cli(["view", "sobol:owen", "--scene", "cornell", "--pixel", "128,200", "-n", "8",
                               "--backend", "raster", "-o", str(png)])
    assert rc == 0, err
    assert png.stat().st_size > 100 and stdout.startswith(f"wrote {png}")
    rc, _, err = run_cli(["view", "sobol:owen", "--scene", "cornell", "--pixel", "300,2", "-n", "8",
                          "-o", str(png)])
    assert rc == 2 and err == "error: --pixel 300,2 is outside the 256x256 image of cornell\n"


def test_integrate_names_a_length_mismatch_of_a_and_dims(tmp_path):
    out = tmp_path / "int"
    rc, _, err = run_cli(["integrate", "--integrand", "genz-gaussian", "--dims", "2", "--a", "1,2,3",
                          "--samplers", "random", "--n", "16", "--randomizations", "2", "-o", str(out)])
    assert rc == 2
    assert err == ("error: --a gives 3 values but --dims is 2: give one value (used in every dimension) or 2, "
                   "one per dimension\n")
    assert not out.exists()
    rc, _, err = run_cli(["integrate", "--integrand", "genz-gaussian", "--dims", "3", "--u", "0.1,0.2",
                          "--samplers", "random", "--n", "16", "--randomizations", "2", "-o", str(out)])
    assert rc == 2 and "--u gives 2 values but --dims is 3" in err
    # one value or S values still work
    rc, _, err = run_cli(["integrate", "--integrand", "genz-gaussian", "--dims", "2", "--a", "1,2", "--u", "0.3",
                          "--samplers", "random", "--n", "16", "--randomizations", "2", "--no-plots", "-q",
                          "-o", str(out)])
    assert rc == 0, err
    assert json.loads((out / "summary.json").read_text())["run"]["params"]["a"] == [1.0, 2.0]


def test_view_dims_beyond_the_sampler_name_its_range(tmp_path):
    png = str(tmp_path / "v.png")
    rc, _, err = run_cli(["view", "halton", "--dims", "0,2000", "-n", "16", "-o", png])
    assert rc == 2 and err == "error: --dims 0,2000: halton has at most 1000 dimensions (0..999)\n"
    rc, _, err = run_cli(["view", "halton", "--dims", "0,1000", "-n", "16", "-o", png])
    assert rc == 2 and "(0..999)" in err
    rc, _, err = run_cli(["view", "halton:none", "--dims", "998,999", "-n", "16", "--backend", "raster", "-o", png])
    assert rc == 0, err                                  # the last two dimensions are there
    rc, _, err = run_cli(["spectrum", "sobol", "--dims", "3,1024", "-n", "16", "-o", str(tmp_path / "s")])
    assert rc == 2 and err == "error: --dims 3,1024: sobol has at most 1024 dimensions (0..1023)\n"


BLUE_NOTE = ("warning: {name} at {n} samples per pixel: its blue-noise tiles were optimized for at most 16, so the "
             "blue-noise property of the error ends there")


def test_bluenoise_samplers_beyond_their_tiles_warn(tmp_path):
    for name in ("sobol-bluenoise", "pmj02-bluenoise"):
        rc, _, err = run_cli(["samples", name, "-n", "32", "-o", str(tmp_path / "p.npy")])
        assert rc == 0 and err.count("\n") == 1 and err.startswith(BLUE_NOTE.format(name=name, n=32)), err
        rc, _, err = run_cli(["samples", name, "-n", "16", "-o", str(tmp_path / "p.npy")])
        assert rc == 0 and err == "", err                  # the tiles' own spp: no warning
    rc, _, err = run_cli(["render", "--sampler", "pmj02-bluenoise", "--spp", "64", "--resolution", "8", "-q",
                          "-o", str(tmp_path / "b.exr")])
    assert rc == 0 and BLUE_NOTE.format(name="pmj02-bluenoise", n=64) in err, err
    rc, _, err = run_cli(["render", "--sampler", "sobol-bluenoise", "--spp", "8", "--resolution", "8", "-q",
                          "-o", str(tmp_path / "b.exr")])
    assert rc == 0 and "warning" not in err, err


def test_study_warm_up_announces_itself_in_the_progress_line(tmp_path):
    import tracer
    from tracer.experiments.studies import study as st
    from tracer.experiments.common.specs import parse_sampler_specs
    texts = []
    scene = st.small_scene(tracer.cornell_box(), 8)
    st.run_study(scene, parse_sampler_specs("random,sobol:owen"), [1, 2], 1, str(tmp_path), reference_spp=4,
                 plots=False, progress=lambda done, total, text: texts.append(text))
    warm = [t for t in texts if t.startswith("warming up")]
    assert warm == ["warming up sampler random:none (compiling on first use)",
                    "warming up sampler sobol:owen (compiling on first use)"]
    renders = [i for i, t in enumerate(texts) if "spp=" in t]
    assert texts.index(warm[-1]) < renders[0]             # said before the renders, while it warms up
    assert np.isfinite(json.loads((tmp_path / "summary.json").read_text())["random:none"]["per_spp"][0]["rmse"])
