"""Ctrl-C wherever it lands is an interruption (exit 130, one line), never a traceback."""
import argparse
import csv
import os
import signal
import time

import pytest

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


def _ctrl_c_inside_a_numba_dispatcher():
    # Ctrl-C while Numba unpickles a cached kernel: "SystemError: CPUDispatcher(...)
    # returned a result with an exception set", caused by the KeyboardInterrupt.
    try:
        raise KeyboardInterrupt
    except KeyboardInterrupt as k:
        try:
            raise SystemError("_numba_unpickle returned a result with an exception set") from k
        except SystemError as s:
            raise SystemError("CPUDispatcher(build_bvh) returned a result with an exception set") from s


@pytest.mark.parametrize("raises", [_ctrl_c_during_an_extension_import, _ctrl_c_inside_a_numba_dispatcher])
def test_ctrl_c_inside_an_extension_exits_130(monkeypatch, raises):
    monkeypatch.setattr(cli, "build_parser", _command_that(raises))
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


def test_interrupts_deferred_finishes_the_block_then_delivers_ctrl_c():
    from tracer.experiments.common.store import interrupts_deferred
    done = []
    with pytest.raises(KeyboardInterrupt):
        with interrupts_deferred():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)                    # the signal has arrived (and is held)
            done.append("rest of the block")
    assert done == ["rest of the block"]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def _swallowed_ctrl_c():
    """A KeyboardInterrupt raised inside a ctypes callback, as when Ctrl-C lands while
    Numba's compiler calls llvmlite's object-cache notifier: Python reports it as
    unraisable and the C caller -- and the program -- carry on."""
    import ctypes
    callback_type = ctypes.CFUNCTYPE(None)

    def callback():
        raise KeyboardInterrupt
    callback_type(callback)()


def test_a_ctrl_c_swallowed_by_a_ctypes_callback_is_raised_after_the_next_deferred_block():
    from tracer.base import interrupts
    from tracer.experiments.common.store import interrupts_deferred
    old_hook = __import__("sys").unraisablehook
    interrupts.install()
    try:
        _swallowed_ctrl_c()                     # lost without the hook: nothing is raised here
        done = []
        with pytest.raises(KeyboardInterrupt):
            with interrupts_deferred():
                done.append("block")
        assert done == ["block"]
        with interrupts_deferred():             # delivered once, not again
            done.append("next block")
        assert done == ["block", "next block"]
    finally:
        __import__("sys").unraisablehook = old_hook


def test_a_command_whose_ctrl_c_was_swallowed_exits_130(monkeypatch, capsys):
    import sys
    old_hook = sys.unraisablehook
    monkeypatch.setattr(cli, "build_parser", _command_that(_swallowed_ctrl_c))
    try:
        assert cli.main([]) == 130
    finally:
        sys.unraisablehook = old_hook
    assert capsys.readouterr().err.strip().splitlines()[-1] == "interrupted"


def test_ctrl_c_right_after_the_table_file_is_replaced_keeps_file_and_memory_equal(tmp_path, monkeypatch):
    # The window that left summary.json one row short of results.csv: SIGINT after the
    # new file is in place but before the row is recorded in memory.
    from tracer.experiments.common.store import ResultTable
    table = ResultTable(str(tmp_path / "results.csv"), ["k", "v"], key=["k"])
    table.add({"k": 1, "v": 0.5})
    write = table._write

    def write_then_ctrl_c(rows):
        write(rows)
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.05)
    monkeypatch.setattr(table, "_write", write_then_ctrl_c)
    with pytest.raises(KeyboardInterrupt):
        table.add({"k": 2, "v": 0.25})
    with open(tmp_path / "results.csv", newline="") as fh:
        on_disk = list(csv.DictReader(fh))
    assert len(on_disk) == len(table.rows) == 2
