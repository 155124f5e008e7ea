"""`python -m tracer COMMAND ...`: the command-line interface.

Each command lives in its own module exposing ``register(subparsers)``; the
parser it adds sets ``func`` to a callable taking the parsed arguments and
returning an exit status.  User errors raise :class:`CLIError` (or
``ValueError``/``OSError``/``SceneError``) and end as one line on stderr with
exit status 2 -- never a traceback.
"""
from __future__ import annotations

import argparse
import importlib
import sys

COMMAND_MODULES = (
    ".commands.render_cmd",      # render, bench
    ".sampling.cli",             # samples, discrepancy
    ".experiments.cli",          # study, integrate, view
)


class CLIError(Exception):
    """A user error: printed as one line, exit status 2."""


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


def main(argv=None) -> int:
    from .scene_io import SceneError
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        if not getattr(args, "func", None):
            parser.print_help()
            return 2
        return int(args.func(args) or 0)
    except (CLIError, SceneError, ValueError, OSError, KeyError) as exc:
        msg = str(exc) if not isinstance(exc, KeyError) else f"unknown name {exc}"
        print(f"error: {msg}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
