"""Run tracer's command line in-process (for tests of the CLI's output and exit status)."""
import io
from contextlib import redirect_stderr, redirect_stdout


def run_cli(argv):
    """``python -m tracer ARGV`` in this process: (exit status, stdout, stderr)."""
    from tracer.cli import main
    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        rc = main(argv)
    return rc, out.getvalue(), err.getvalue()
