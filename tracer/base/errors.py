"""The one exception type of a user error that is not a ValueError: printed by the
command line as one line, exit status 2 (``tracer.cli`` re-exports it)."""


class CLIError(Exception):
    """A user error: printed as one line, exit status 2."""
