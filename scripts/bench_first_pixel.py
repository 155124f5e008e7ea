"""Benchmark of issue 31's goals, from a fresh clone with empty caches (not a test: it prints numbers).

Measures, on this machine, what a newcomer meets:

1. the README's set-up command: ``pip install -e ".[test]"`` into a new virtual environment;
2. the first image: ``python -m tracer render`` (default scene and sampler) with an empty
   kernel cache, then again with the cache it filled;
3. the first F12: ``python addon/run.py sample_scenes/cornell.blend -E SAMPLING_LAB -f 1`` (the
   bpy module, as ``blender -b`` would run it) with an empty Blender user folder, then again;
4. the first row of a ``study`` of two bundled samplers, with an empty cache;
5. a ``study --cluster`` on fresh ``dask worker`` processes with empty caches, from a client
   that has rendered once: each worker's warm-up seconds and whether it compiled the render
   kernel or loaded the client's (``summary.json`` ``run.cluster.warm_up``);
6. the README's test command, with per-file times (``--junitxml``), the slowest files first.

Each step runs with its own empty ``SAMPLING_LAB_CACHE_DIR`` (and ``XDG_CACHE_HOME``), never
the user's caches.  The load average before and after each step is printed beside it, since a
busy machine makes every number larger.

Usage::

    python scripts/bench_first_pixel.py [--repo .] [--skip install,f12,study,cluster,suite] [--keep]
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from collections import defaultdict
from pathlib import Path



def _load():
    return "load %.1f" % os.getloadavg()[0]


def _report(step, seconds, detail=""):
    print(f"{step:24s} {seconds:8.1f} s   {detail}", flush=True)


class Clone:
    """A fresh clone of the repository with its own virtual environment and empty caches."""

    def __init__(self, repo, root, python):
        self.root = Path(root)
        self.dir = self.root / "clone"
        subprocess.run(["git", "clone", "-q", str(repo), str(self.dir)], check=True)
        self.python = python
        self._caches = 0

    def env(self, **extra):
        """An environment with a new empty kernel cache (and no NUMBA_CACHE_DIR of the caller's)."""
        self._caches += 1
        cache = self.root / f"cache{self._caches}"
        env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "SAMPLING_LAB_NUMBA_SOURCES")}
        env.update(SAMPLING_LAB_CACHE_DIR=str(cache / "numba"), XDG_CACHE_HOME=str(cache / "xdg"), **extra)
        return env

    def run(self, args, env, timeout=3600):
        t = time.perf_counter()
        p = subprocess.run(args, cwd=self.dir, env=env, capture_output=True, text=True, timeout=timeout)
        if p.returncode != 0:
            raise SystemExit(f"{' '.join(map(str, args))}: exit {p.returncode}\n{p.stderr[-2000:]}")
        return time.perf_counter() - t, p


def install(clone):
    venv = clone.dir / ".venv"
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    subprocess.run([str(venv / "bin" / "pip"), "install", "-q", "-e", ".[test]"], cwd=clone.dir, check=True)
    clone.python = str(venv / "bin" / "python")
    _report("pip install -e .[test]", time.perf_counter() - t, _load())


def render(clone):
    env = clone.env()
    for label in ("render, empty cache", "render, warm cache"):
        before = _load()
        secs, p = clone.run([clone.python, "-m", "tracer", "render", "-o", "out/first.exr"], env)
        lines = (p.stdout + p.stderr).strip().splitlines()
        tail = next((ln for ln in lines if "with start-up" in ln), lines[-1] if lines else "")
        _report(label, secs, f"{before} -> {_load()} | {tail}")


def f12(clone):
    env = clone.env(BLENDER_USER_RESOURCES=str(clone.root / "blender_user"))
    args = [clone.python, "addon/run.py", "sample_scenes/cornell.blend", "-E", "SAMPLING_LAB",
            "-o", str(clone.root / "f12_"), "-F", "OPEN_EXR", "-f", "1"]
    for label in ("first F12, empty cache", "F12, warm cache"):
        before = _load()
        secs, _ = clone.run(args, env)
        _report(label, secs, f"{before} -> {_load()}")


def _study_args(clone, out, *extra):
    return [clone.python, "-m", "tracer", "study", "cornell", "--samplers", "random,sobol:owen", "--spp", "1,2",
            "--seeds", "1", "--resolution", "32x32", "--reference-spp", "16", "--no-plots", "-o", str(out), *extra]


def study(clone):
    out = clone.root / "study"
    before = _load()
    t = time.perf_counter()
    p = subprocess.Popen(_study_args(clone, out), cwd=clone.dir, env=clone.env(), stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, text=True)
    first = None
    while p.poll() is None:
        csv = out / "results.csv"
        if first is None and csv.exists() and len(csv.read_text().splitlines()) > 1:
            first = time.perf_counter() - t
        time.sleep(0.2)
    err = p.stderr.read()
    if p.returncode != 0:
        raise SystemExit(f"study: exit {p.returncode}\n{err[-2000:]}")
    total = time.perf_counter() - t
    _report("study, first row", first if first is not None else total, f"{before} -> {_load()} | all rows {total:.1f} s")


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def cluster(clone, workers=2):
    address = f"tcp://127.0.0.1:{_free_port()}"
    procs = []

    def start(args, env):
        procs.append(subprocess.Popen([clone.python, "-m", "dask", *args, "--dashboard-address", "127.0.0.1:0"],
                                      cwd=clone.root, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                      start_new_session=True))
    try:
        start(["scheduler", "--host", "127.0.0.1", "--port", address.rsplit(":", 1)[1]], clone.env())
        for k in range(workers):
            start(["worker", address, "--name", f"w{k}", "--nthreads", "1", "--no-nanny", "--host", "127.0.0.1"],
                  clone.env(PYTHONPATH=str(clone.dir)))
        # The client has rendered before (its own cache holds the kernels, which it sends to
        # the workers); each worker has an empty cache of its own.
        client_env = clone.env()
        clone.run([clone.python, "-m", "tracer", "render", "--resolution", "16", "--spp", "1", "-q",
                   "-o", str(clone.root / "client-warm.exr")], client_env)
        time.sleep(5)
        before = _load()
        out = clone.root / "cluster"
        secs, _ = clone.run(_study_args(clone, out, "--cluster", address), client_env)
        warm = json.loads((out / "summary.json").read_text())["run"]["cluster"]["warm_up"]
        per_worker = ", ".join(f"{w['seconds']:.1f} s ({w.get('kernel_files_received', 0)} kernel files received, "
                               f"render kernel {'compiled' if w.get('render_kernel_compiled') else 'loaded'})"
                               for w in warm) or "no warm-up tasks"
        _report("cluster workers", max((w["seconds"] for w in warm), default=secs),
                f"{before} -> {_load()} | warm-up per worker: {per_worker} | study {secs:.1f} s")
    finally:
        for p in procs:
            p.kill()


def suite(clone):
    xml = clone.root / "suite.xml"
    before = _load()
    secs, p = clone.run([clone.python, "-m", "pytest", "-q", "-n", "2", "--dist", "loadfile", f"--junitxml={xml}"],
                        clone.env(CI="true"),
                        timeout=3 * 3600)
    per_file = defaultdict(float)
    for case in ET.parse(xml).getroot().iter("testcase"):
        per_file[case.get("classname", "").rsplit(".", 1)[0].replace(".", "/") + ".py"] += float(case.get("time", 0))
    summary = p.stdout.strip().splitlines()[-1] if p.stdout.strip() else ""
    _report("test suite", secs, f"{before} -> {_load()} | {summary}")
    for name, t in sorted(per_file.items(), key=lambda kv: -kv[1]):
        print(f"    {t:8.1f} s  {name}")


STEPS = {"install": install, "render": render, "f12": f12, "study": study, "cluster": cluster, "suite": suite}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repo", default=str(Path(__file__).resolve().parents[1]), help="the repository to clone")
    ap.add_argument("--skip", default="", help=f"comma list of steps to leave out: {','.join(STEPS)}")
    ap.add_argument("--keep", action="store_true", help="keep the clone and its caches (the path is printed)")
    args = ap.parse_args(argv)
    skip = {s for s in args.skip.split(",") if s}
    if skip - set(STEPS):
        ap.error(f"--skip: unknown steps {', '.join(sorted(skip - set(STEPS)))} (steps: {', '.join(STEPS)})")
    # SIGTERM unwinds like Ctrl-C, so that the finally clauses stop the Dask processes and remove the clone.
    signal.signal(signal.SIGTERM, lambda signum, frame: sys.exit(128 + signum))
    root = tempfile.mkdtemp(prefix="bench-first-pixel-")
    print(f"fresh clone in {root}; {os.cpu_count()} cores; {_load()}", flush=True)
    try:
        clone = Clone(args.repo, root, sys.executable)
        for name, step in STEPS.items():
            if name not in skip:
                step(clone)
    finally:
        if args.keep:
            print(f"kept {root}")
        else:
            shutil.rmtree(root, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
