"""Interruptions that Python could not deliver, delivered later.

A signal handler that raises (Ctrl-C's KeyboardInterrupt; the CLI's ``Terminated`` on
SIGTERM) runs at the next bytecode of the main thread.  When that bytecode belongs to a
function that C code called back through ctypes -- Numba's compiler calls llvmlite's
object-cache notifier many times while it compiles a kernel -- Python cannot pass the
exception to the C caller: it reports "Exception ignored on calling ctypes callback
function" through :data:`sys.unraisablehook` and the program carries on as if the user
had not pressed Ctrl-C (a study interrupted during its first compile ran to its end).

:func:`install` hooks :data:`sys.unraisablehook` to keep such an interruption (other
unraisable exceptions go to the previous hook), and :func:`raise_pending` raises it at
the next safe point: the end of a step that defers interruptions
(:func:`tracer.experiments.common.store.interrupts_deferred`, a study's row written) and
the end of a CLI command.
"""
from __future__ import annotations

import sys

_pending: list = []          # the classes of the interruptions swallowed since the last raise_pending
_previous_hook = None


def _keep_interruptions(unraisable):
    if isinstance(unraisable.exc_value, KeyboardInterrupt):
        _pending.append(type(unraisable.exc_value))
        return
    (_previous_hook or sys.__unraisablehook__)(unraisable)


def install():
    """Keep interruptions raised where Python could not deliver them (idempotent)."""
    global _previous_hook
    if sys.unraisablehook is not _keep_interruptions:
        _previous_hook = sys.unraisablehook
        sys.unraisablehook = _keep_interruptions


def raise_pending():
    """Raise the first interruption swallowed since the last call, if any
    (KeyboardInterrupt, or its subclass for SIGTERM)."""
    if _pending:
        kind = _pending[0]
        _pending.clear()
        raise kind
