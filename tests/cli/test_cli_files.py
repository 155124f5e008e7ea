"""Output files of ``python -m tracer render`` and of write_exr/write_png: never half-written.

Writers race and are interrupted in real subprocesses with real signals; the
final file is checked by reading it back, the folder for left-over temporary
files.  A Ctrl-C during a render keeps the passes finished (as Esc in Blender):
the kept image must equal, bit for bit, an API render of that many samples.
"""
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import tracer
from tracer_scenes import REPO

PY = sys.executable


def _env(**extra):
    env = dict(os.environ, PYTHONPATH=str(REPO))
    env.update(extra)
    return env


def _cli(*args, timeout=120, cwd=REPO):
    return subprocess.run([PY, "-m", "tracer", *args], cwd=cwd, capture_output=True, text=True, env=_env(),
                          timeout=timeout)


def _one_line_error(p):
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2, (p.returncode, p.stderr)
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in p.stderr, p.stderr
    return lines[0]


_WRITER = r"""
import sys, numpy as np, tracer
value = float(sys.argv[2])
img = np.full((768, 768, 3), value, np.float32)
img[::7, ::5, 1] = value * 2.0           # not a constant image: ZIP has work to do
tracer.write_exr(sys.argv[1], img, {"writer": sys.argv[2]})
"""


def test_concurrent_writers_leave_one_whole_file(tmp_path):
    """Two processes write the same EXR path at the same time, 6 rounds: before this fix
    they shared one temporary name (19 of 40 writers failed, 12 of 20 final files unreadable)."""
    for k in range(6):
        out = tmp_path / f"race{k}.exr"
        procs = [subprocess.Popen([PY, "-c", _WRITER, str(out), str(v)], cwd=REPO, env=_env(),
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for v in (1, 2)]
        results = [(p.wait(timeout=120), p.stderr.read()) for p in procs]
        for p in procs:
            p.stdout.close()
            p.stderr.close()
        for rc, err in results:      # each writer succeeds, or fails cleanly (one line, no traceback)
            assert rc == 0 or (len(err.strip().splitlines()) == 1 and "Traceback" not in err), err
        assert any(rc == 0 for rc, _ in results)
        img, header = tracer.read_exr(out)
        value = float(header["writer"])
        expect = np.full((768, 768, 3), value, np.float32)
        expect[::7, ::5, 1] = value * 2.0
        np.testing.assert_array_equal(img, expect)           # one writer's image, whole
    assert sorted(os.listdir(tmp_path)) == [f"race{k}.exr" for k in range(6)]   # no temporary files


_BIG_WRITER = r"""
import sys, numpy as np, tracer
img = np.random.default_rng(1).random((3072, 3072, 3), dtype=np.float32)
print("writing", flush=True)
tracer.write_exr(sys.argv[1], img, {"big": 1})
print("done", flush=True)
"""


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_during_write_leaves_the_old_file_and_no_temporary(tmp_path, sig):
    """A real signal half a second into a write of a 108 MB image (ZIP takes seconds):
    before, ``big.exr.tmp.exr`` was left behind (5 of 5 runs, both signals)."""
    out = tmp_path / "big.exr"
    tracer.write_exr(out, np.full((4, 4, 3), 0.5, np.float32), {"old": 1})
    p = subprocess.Popen([PY, "-c", _BIG_WRITER, str(out)], cwd=REPO, env=_env(), stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "writing"
    time.sleep(0.5)
    p.send_signal(sig)
    rest, _ = p.communicate(timeout=120)
    assert "done" not in rest, "the write finished before the signal: the test did not interrupt it"
    assert p.returncode == -sig                       # the signal's own exit, after the clean-up
    assert os.listdir(tmp_path) == ["big.exr"]
    img, header = tracer.read_exr(out)                # the earlier file, untouched
    assert header["old"] == 1 and img.shape == (4, 4, 3)


def test_png_bytes_and_modes(tmp_path):
    img = np.linspace(0, 1, 4 * 5 * 3, dtype=np.float32).reshape(4, 5, 3)
    png = tracer.write_png(tmp_path / "p.png", img)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    exr = tracer.write_exr(tmp_path / "p.exr", img)
    mask = os.umask(0)
    os.umask(mask)
    for f in (png, exr):                               # the mode of a new file, not mkstemp's 0600
        assert (f.stat().st_mode & 0o777) == 0o666 & ~mask
    for name, call in (("p.jpg", lambda p: tracer.write_png(p, img)), ("p.png", lambda p: tracer.write_exr(p, img)),
                       ("p", lambda p: tracer.write_exr(p, img))):
        with pytest.raises(ValueError, match="must end in"):
            call(tmp_path / name)
    assert sorted(os.listdir(tmp_path)) == ["p.exr", "p.png"]


def test_bad_output_refused_before_rendering(tmp_path):
    """16.7 M spp of a 2048x2048 image would run for days: every bad name is refused at once
    (before: -o x.png and -o x wrote EXR bytes, -o /proc/x.exr a traceback after the render)."""
    (tmp_path / "afile").write_text("x")
    (tmp_path / "afolder.exr").mkdir()
    long = ["--spp", "16777216", "--resolution", "2048x2048", "--sampler", "random"]
    cases = [
        (["-o", "x.png"], "-o x.png: the file name must end in .exr"),
        (["-o", "x"], "-o x: the file name must end in .exr"),
        (["-o", "x.exr", "--png", "x.jpg"], "--png x.jpg: the file name must end in .png"),
        (["-o", "x.exr", "--png", "x.exr"], "--png x.exr: the file name must end in .png"),
        (["-o", str(tmp_path / "afile" / "x.exr")], "cannot write in folder"),
        (["-o", str(tmp_path / "afolder.exr")], "is a folder"),
    ]
    if os.path.isdir("/proc/self"):                  # Linux: a folder no one can create files in
        cases.append((["-o", "/proc/x.exr"], "-o /proc/x.exr: cannot write in folder '/proc'"))
    for args, message in cases:
        p = _cli("render", *args, *long, cwd=tmp_path, timeout=120)
        assert message in _one_line_error(p), (args, p.stderr)
    assert sorted(os.listdir(tmp_path)) == ["afile", "afolder.exr"]


def test_render_writes_the_exr_and_png_it_names(tmp_path):
    out, png = tmp_path / "sub" / "r.EXR", tmp_path / "r.png"
    p = _cli("render", "-o", str(out), "--png", str(png), "--spp", "1", "--resolution", "8x6",
             "--sampler", "random", "--quiet")
    assert p.returncode == 0, p.stderr
    img, header = tracer.read_exr(out)
    assert img.shape == (6, 8, 3) and header["spp"] == 1
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(os.listdir(tmp_path / "sub")) == ["r.EXR"]


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_interrupted_render_keeps_the_finished_passes(tmp_path, sig):
    """Ctrl-C (or SIGTERM) after the first pass was reported: the EXR of the passes finished
    is written and says so; exit 130 (143).  Before: exit 130 and no file at all."""
    out = tmp_path / "long.exr"
    p = subprocess.Popen([PY, "-m", "tracer", "render", "-o", str(out), "--spp", "100000", "--resolution", "24x16",
                          "--sampler", "random", "--seed", "5", "--integrator", "path"], cwd=tmp_path, env=_env(),
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    first = p.stderr.readline()
    while first.startswith("compiling") or first.startswith("compiled"):     # a cold cache says so first
        first = p.stderr.readline()
    assert first.startswith("render: 1/100000 spp done"), first
    time.sleep(0.3)
    p.send_signal(sig)
    stdout, stderr = p.communicate(timeout=120)
    assert p.returncode == 128 + sig, (p.returncode, stderr)
    img, header = tracer.read_exr(out)
    kept = header["spp"]
    assert header["cancelled"] == "true" and header["requested_spp"] == 100000 and 1 <= kept < 100000
    assert f"kept the {kept} of 100000 spp finished in {out}" in stderr
    assert os.listdir(tmp_path) == ["long.exr"]
    # The kept image is exactly the mean of the first `kept` samples: an API render of that many.
    ref = tracer.render(tracer.cornell_box(24, 16), sampler="random", spp=kept, seed=5, integrator="path")
    np.testing.assert_array_equal(img, ref.image)


def _file_size_limit(nbytes):
    """preexec_fn: a file-size limit (RLIMIT_FSIZE) standing in for a full disk -- write() fails
    with an OSError (EFBIG) just as it does with ENOSPC."""
    import resource

    def limit():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)        # EFBIG from write() instead of a signal
        resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, nbytes))
    return limit


def test_an_exr_that_cannot_be_written_is_one_line_naming_it(tmp_path):
    """A write that fails half-way ends in one line naming the file, exit 2, and no temporary
    left behind (before: OpenEXR's RuntimeError 'No space left on device' as a traceback)."""
    exr = tmp_path / "big.exr"
    argv = [PY, "-m", "tracer", "render", "-o", str(exr), "--spp", "1", "--resolution", "96", "--sampler", "random",
            "-q"]
    warm = subprocess.run(argv, capture_output=True, text=True, env=_env(), timeout=600)    # kernels cached
    assert warm.returncode == 0 and exr.stat().st_size > 4096, warm.stderr
    os.unlink(exr)
    p = subprocess.run(argv, capture_output=True, text=True, env=_env(), timeout=300, preexec_fn=_file_size_limit(4096))
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1, p.stderr
    assert lines[0].startswith(f"error: {exr}: cannot write: ") and "Traceback" not in p.stderr, p.stderr
    assert os.listdir(tmp_path) == []


def test_a_png_that_cannot_be_written_names_the_file(tmp_path):
    """The same for the PNG writer (before: '[Errno 28] No space left on device' without the path)."""
    png = tmp_path / "noise.png"
    code = ("import numpy as np, tracer\n"
            "img = np.random.default_rng(1).random((128, 128, 3))\n"
            "try:\n    tracer.write_png(%r, img)\nexcept OSError as e:\n    print(e)\n" % str(png))
    p = subprocess.run([PY, "-c", code], capture_output=True, text=True, env=_env(), timeout=300,
                       preexec_fn=_file_size_limit(4096))
    assert p.returncode == 0 and p.stdout.startswith(f"{png}: cannot write: "), (p.stdout, p.stderr)
    assert os.listdir(tmp_path) == []
