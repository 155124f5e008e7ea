"""Blender-side helpers for the study, run in a subprocess (the tracer never imports bpy).

``--reference cycles`` renders the reference with Cycles on the same .blend,
and a ``.blend`` SCENE is exported to the tracer's scene format first; both go
through ``addon/experiments/cycles_reference.py`` run by this Python (which
must have the ``bpy`` module, e.g. ``pip install bpy==5.0.1``).  Timed Cycles
renders (``bench``, ``bench time-to-error``, the study's Cycles curve) go to
the same script in its ``--serve`` mode through :class:`PeerServer`.
"""
from __future__ import annotations

import importlib.util
import json
import os
import pathlib
import queue
import subprocess
import sys
import threading

SCRIPT = pathlib.Path(__file__).resolve().parents[3] / "addon" / "experiments" / "cycles_reference.py"


def _run(args, what):
    if importlib.util.find_spec("bpy") is None:
        raise ValueError(f"{what} needs the bpy module in this Python (pip install bpy==5.0.1)")
    if not SCRIPT.exists():
        raise ValueError(f"{what} needs {SCRIPT} (the Sampling Lab add-on next to the tracer)")
    proc = subprocess.run([sys.executable, str(SCRIPT)] + [str(a) for a in args], capture_output=True, text=True)
    if proc.returncode != 0:
        lines = (proc.stderr or proc.stdout).strip().splitlines()
        raise ValueError(f"{what} failed: {lines[-1] if lines else 'exit status %d' % proc.returncode}")
    return proc


def export_blend_scene(blend, folder):
    """Export ``blend`` (its active scene) to ``folder/scene.json``; returns that path."""
    if not os.path.exists(blend):
        raise ValueError(f"{blend}: no such file")
    os.makedirs(folder, exist_ok=True)
    out = os.path.join(folder, "scene.json")
    _run([blend, "--export", out], f"exporting {blend}")
    return out


def render_cycles_reference(blend, exr, *, spp, max_depth=None, width=None, seed=0):
    """Render ``blend`` with Cycles (CPU, box filter 1 px, no clamping/denoising, Standard view) to ``exr``."""
    args = [blend, "--spp", spp, "--exr", exr, "--seed", seed]
    if max_depth is not None:
        args += ["--max-depth", max_depth]
    if width:
        args += ["--width", width]
    _run(args, f"--reference cycles on {blend}")
    return exr


PROTOCOL_PREFIX = "@@sampling-lab "


class PeerServer:
    """A renderer in a subprocess that answers one render per JSON line (the ``--serve``
    mode of ``cycles_reference.py`` and of :mod:`.mitsuba_peer`): started, warmed up
    and kept running, so that only render calls are timed.

    ``render(spp, seed, exr)`` returns the reply dict (``seconds``: the render call's
    wall time in the server); a server that dies raises ValueError with its last
    stderr line.  Use as a context manager (``close`` stops it).
    """

    def __init__(self, argv, what, env=None):
        import tempfile
        self.what = what
        self._err = tempfile.TemporaryFile(mode="w+")
        self.proc = subprocess.Popen([str(a) for a in argv], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=self._err, text=True, env=env)
        self._replies = queue.Queue()
        # stdout is drained all the time (a renderer's log lines could otherwise fill the pipe and block it)
        threading.Thread(target=self._drain, daemon=True).start()
        try:
            self.info = self._reply()
        except BaseException:
            self.close()
            raise

    def _drain(self):
        for line in self.proc.stdout:
            # anywhere in the line: a renderer's coloured log line ends with an escape code that
            # lands before the next line (Mitsuba's warnings do)
            at = line.find(PROTOCOL_PREFIX)
            if at >= 0:
                self._replies.put(json.loads(line[at + len(PROTOCOL_PREFIX):]))
        self._replies.put(None)

    def _reply(self):
        reply = self._replies.get()
        if reply is None:
            self.proc.wait()
            raise ValueError(f"{self.what} failed: {self._last_error()}")
        return reply

    def _last_error(self):
        self._err.seek(0)
        lines = [ln.strip() for ln in self._err.read().splitlines() if ln.strip()]
        errors = [ln for ln in lines if ln.lower().startswith(("error", "llvm error"))]
        pick = errors or lines
        return pick[-1] if pick else f"exit status {self.proc.returncode}"

    def render(self, spp, seed, exr, **extra):
        job = dict(extra, spp=int(spp), seed=int(seed), exr=str(exr))
        try:
            self.proc.stdin.write(json.dumps(job) + "\n")
            self.proc.stdin.flush()
        except (BrokenPipeError, OSError):
            self.proc.wait()
            raise ValueError(f"{self.what} failed: {self._last_error()}") from None
        return self._reply()

    def close(self):
        if self._err.closed:
            return
        if self.proc.poll() is None:
            try:
                self.proc.stdin.write("\n")
                self.proc.stdin.close()
                self.proc.wait(timeout=30)
            except (OSError, subprocess.TimeoutExpired):
                self.proc.kill()
                self.proc.wait()
        self._err.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def cycles_server(blend, *, width, height, bounces, threads=None, pattern=None):
    """A warmed-up Cycles :class:`PeerServer` on ``blend`` at ``width`` x ``height``."""
    if importlib.util.find_spec("bpy") is None:
        raise ValueError("Cycles needs the bpy module in this Python (pip install bpy==5.0.1)")
    if not os.path.exists(blend):
        raise ValueError(f"{blend}: no such file")
    argv = [sys.executable, SCRIPT, os.path.abspath(blend), "--serve", "--width", width, "--height", height,
            "--bounces", bounces]
    if threads:
        argv += ["--threads", threads]
    if pattern:
        argv += ["--pattern", pattern]
    return PeerServer(argv, f"Cycles on {blend}")
