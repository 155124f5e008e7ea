"""`python -m tracer COMMAND ...`: the command-line interface.

Each command lives in its own module exposing ``register(subparsers)``; the
parser it adds sets ``func`` to a callable taking the parsed arguments and
returning an exit status.  User errors raise :class:`CLIError` (or
``ValueError``/``OSError``/``SceneError``) and end as one line on stderr with
exit status 2 -- never a traceback.

Modules: this one (the parser, ``main``, the flags several commands share;
it re-exports ``CLIError`` and the render limits of :mod:`tracer.render_limits`),
``render_cmd`` (render, bench), ``bench_cornell``, ``samples_cmd`` (samples,
discrepancy), ``generate_cmd`` (generate: optimized point-set banks), ``experiments_cmd`` (study, integrate, view) and ``analysis_cmd``
(spectrum, stats, dimensions, quality).  The top layer of ``tracer/``: it may import every other
folder, and none imports it (docs/architecture.md).
"""
from __future__ import annotations

import argparse
import contextlib
import importlib
import signal
import sys
import threading

from ..base.errors import CLIError  # noqa: F401  (re-exported: tracer.cli.CLIError)
from ..render_limits import MAX_SIDE, available_memory, check_render_memory, fit_resolution, parse_resolution

COMMAND_MODULES = (
    ".render_cmd",               # render, bench
    ".samples_cmd",              # samples, discrepancy
    ".generate_cmd",             # generate (issue 28, item 5)
    ".experiments_cmd",          # study, integrate, view
    ".analysis_cmd",             # spectrum, dimensions (issue 14), stats, variance (issue 30), quality (issue 28)
)


@contextlib.contextmanager
def cancel_on_signals(signums=(signal.SIGINT, signal.SIGTERM)):
    """While the block runs, the first SIGINT/SIGTERM sets the yielded event (a
    render stops after its current block and keeps the finished passes); a second
    one raises KeyboardInterrupt.  ``event.signum`` records the first signal."""
    event = threading.Event()
    event.signum = None
    if threading.current_thread() is not threading.main_thread():
        yield event
        return

    def handler(signum, frame):
        if event.is_set():
            raise KeyboardInterrupt
        event.signum = signum
        event.set()
        print("stopping after the current block (keeping the finished passes); again to abort",
              file=sys.stderr, flush=True)
    old = {s: signal.signal(s, handler) for s in signums}
    try:
        yield event
    finally:
        for s, h in old.items():
            signal.signal(s, h)


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        # argparse prints usage + message; keep it to one line on stderr.
        raise CLIError(f"{self.prog}: {message}")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="python -m tracer", description="Sampling Lab path tracer and sampler library")
    sub = parser.add_subparsers(dest="command", parser_class=_Parser, metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name, __package__).register(sub)
    return parser


class Terminated(KeyboardInterrupt):
    """SIGTERM: unwinds like Ctrl-C (``finally`` blocks run, temporary files go), exit status 143."""


def _raise_terminated(signum, frame):
    raise Terminated


@contextlib.contextmanager
def _sigterm_unwinds():
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def _interruption(exc):
    """The KeyboardInterrupt (or Terminated) behind ``exc``, if any: Ctrl-C during the
    initialisation of a C extension (e.g. OpenEXR imported lazily) surfaces as
    ``ImportError: initialization failed``, and inside a Numba dispatcher (unpickling a
    cached kernel) as ``SystemError``, each caused by the KeyboardInterrupt."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return exc
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return None


SAMPLER_MODULE_FLAG = "--sampler-module"


def add_sampler_module_argument(p):
    """``--sampler-module FILE`` on a command that takes samplers (read by :func:`main`
    before parsing, so it works with every such command)."""
    p.add_argument(SAMPLER_MODULE_FLAG, action="append", default=None, metavar="FILE",
                   help="register a plug-in sampler module (docs/samplers-api.md) before running; repeatable")


def _split_sampler_modules(argv):
    """(the ``--sampler-module`` paths, the other arguments)."""
    paths, rest = [], []
    it = iter(argv)
    for a in it:
        if a == SAMPLER_MODULE_FLAG:
            value = next(it, None)
            if value is None or value.startswith("--"):
                raise CLIError(f"{SAMPLER_MODULE_FLAG}: expected a file name")
            paths.append(value)
        elif a.startswith(SAMPLER_MODULE_FLAG + "="):
            paths.append(a.split("=", 1)[1])
        else:
            rest.append(a)
    return paths, rest


def register_sampler_modules(paths):
    """Register plug-in sampler files, announcing a first compile on stderr."""
    if not paths:
        return
    from ..sampling import entries
    from ..sampling.plugins import register_files
    entries.announce = lambda msg: print(msg, file=sys.stderr, flush=True)
    for name, path in zip(register_files(paths), paths):
        print(f"sampler module {path}: registered sampler {name!r}", file=sys.stderr)


def _ignore_further_signals(as_program):
    """The run has been interrupted and its files are on disk: another Ctrl-C (or SIGTERM)
    while the process ends must not turn exit status 130 into a death by signal.  Only when
    :func:`main` is the program (``python -m tracer``); a caller in the same process keeps
    its handlers."""
    if as_program and threading.current_thread() is threading.main_thread():
        for s in (signal.SIGINT, signal.SIGTERM):
            signal.signal(s, signal.SIG_IGN)


def _say(line):
    print(line, file=sys.stderr, flush=True)


def main(argv=None) -> int:
    from ..base import compile_notice, interrupts
    from ..scene.scene_io import SceneError
    compile_notice.announce = _say       # a cold compile of the kernels says so at once, and how long
    interrupts.install()                 # a Ctrl-C during a compile is not lost (tracer.base.interrupts)
    as_program = argv is None
    try:
        try:
            with _sigterm_unwinds():
                modules, argv = _split_sampler_modules(sys.argv[1:] if argv is None else list(argv))
                register_sampler_modules(modules)
                parser = build_parser()
                args = parser.parse_args(argv)
                if not getattr(args, "func", None):
                    parser.print_help()
                    return 2
                rc = int(args.func(args) or 0)
                interrupts.raise_pending()
                return rc
        except Exception as exc:        # noqa: BLE001 -- re-raised unless an interruption is behind it
            interrupt = _interruption(exc)
            if interrupt is None:
                raise
            raise interrupt from None
    except (CLIError, SceneError, ValueError, OSError, KeyError) as exc:
        msg = str(exc) if not isinstance(exc, KeyError) else f"unknown name {exc}"
        print(f"error: {msg}", file=sys.stderr)
        return 2
    except Terminated:
        _ignore_further_signals(as_program)
        print("terminated", file=sys.stderr)
        return 128 + signal.SIGTERM
    except KeyboardInterrupt:
        _ignore_further_signals(as_program)
        print("interrupted", file=sys.stderr)
        return 130
