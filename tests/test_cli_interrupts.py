"""Ctrl-C wherever it lands is an interruption (exit 130, one line), never a traceback."""
import argparse

import tracer.cli as cli
from cli_runner import run_cli


def _command_that(raises):
    def build_parser():
        p = argparse.ArgumentParser()
        p.set_defaults(func=lambda args: raises())
        return p
    return build_parser


def _ctrl_c_during_an_extension_import():
    # What CPython does when SIGINT arrives while a C extension initialises (seen with
    # OpenEXR imported lazily by write_exr): the KeyboardInterrupt becomes the cause of
    # "ImportError: initialization failed".
    try:
        raise KeyboardInterrupt
    except KeyboardInterrupt as k:
        raise ImportError("initialization failed") from k


def test_ctrl_c_during_an_import_exits_130(monkeypatch):
    monkeypatch.setattr(cli, "build_parser", _command_that(_ctrl_c_during_an_extension_import))
    rc, _, err = run_cli([])
    assert rc == 130 and err.strip() == "interrupted", (rc, err)


def test_sigterm_during_an_import_exits_143(monkeypatch):
    def terminated_import():
        try:
            raise cli.Terminated
        except cli.Terminated as t:
            raise ImportError("initialization failed") from t
    monkeypatch.setattr(cli, "build_parser", _command_that(terminated_import))
    rc, _, err = run_cli([])
    assert rc == 143 and err.strip() == "terminated", (rc, err)


def test_a_real_import_error_is_not_taken_for_an_interruption(monkeypatch):
    def broken():
        raise ImportError("No module named 'OpenEXR'")
    monkeypatch.setattr(cli, "build_parser", _command_that(broken))
    try:
        run_cli([])
    except ImportError as exc:
        assert "OpenEXR" in str(exc)
    else:
        raise AssertionError("an ImportError without an interruption behind it must propagate")
