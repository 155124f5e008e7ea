"""What an experiment's outputs say about where they were made: the tracer's version and
commit, the libraries, the machine and its load, and the command line that reproduces it.

Written into ``summary.json`` (``run.provenance``) and the EXR headers of a study, so a
figure taken from a paper can be traced back to the code and the settings that drew it.
"""
from __future__ import annotations

import os
import platform
import shlex
import subprocess
import sys


def _package_root():
    return os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def git_commit(root=None):
    """(commit, dirty) of the git checkout holding the tracer, or (None, None) outside one."""
    root = root or os.path.dirname(_package_root())
    try:
        head = subprocess.run(["git", "-C", root, "rev-parse", "HEAD"], capture_output=True, text=True,
                              timeout=5)
        if head.returncode != 0:
            return None, None
        status = subprocess.run(["git", "-C", root, "status", "--porcelain", "--untracked-files=no"],
                                capture_output=True, text=True, timeout=5)
        return head.stdout.strip(), bool(status.stdout.strip()) if status.returncode == 0 else None
    except (OSError, subprocess.SubprocessError):
        return None, None


def cpu_model():
    """The CPU's model name (Linux /proc/cpuinfo; else platform.processor())."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as fh:
            for line in fh:
                if line.lower().startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def load_average():
    """The 1, 5 and 15 minute load averages, or None where the OS has none."""
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except (AttributeError, OSError):
        return None


def machine():
    """CPU model, cores and the load average now."""
    return {"cpu": cpu_model(), "cores": os.cpu_count(), "platform": platform.platform(),
            "host": platform.node(), "load_average": load_average()}


def _version(module):
    try:
        return __import__(module).__version__
    except Exception:  # noqa: BLE001 - a version we cannot read is reported as unknown
        return None


def provenance():
    """The tracer version and commit, Python and the numerical libraries, the machine."""
    from ...base.version import __version__
    commit, dirty = git_commit()
    return {"tracer_version": __version__, "git_commit": commit, "git_dirty": dirty,
            "python": sys.version.split()[0], "numpy": _version("numpy"), "numba": _version("numba"),
            "scipy": _version("scipy"), "machine": machine()}


def command_line(command, positional, options):
    """``python -m tracer COMMAND POSITIONAL --flag value ...`` as one shell line (flags whose
    value is None are left out; True gives a bare flag, False none)."""
    argv = ["python", "-m", "tracer", command] + [str(p) for p in positional]
    for flag, value in options:
        if value is None or value is False:
            continue
        argv.append(flag)
        if value is not True:
            argv.append(str(value))
    return shlex.join(argv)
