"""The CLI's own user error and the exit statuses every ``hexcot`` command returns."""

from __future__ import annotations

from hexcot.costmodel.errors import HexcotError

EXIT_OK = 0
EXIT_OTHER = 1  # I/O errors, the service failing to start, and bugs ("internal error, please report")
EXIT_USAGE = 2  # bad input: a flag, a value, a file's content
EXIT_NO_ROUTE = 3  # no route / not reachable; the message gives the planner's reason
EXIT_INTERRUPTED = 130  # Ctrl-C, as a shell reports SIGINT


class CliError(HexcotError):
    """Bad input found by the CLI itself (flags that do not go together, a file it cannot use): one line naming the
    flag, exit status 2, like every other :class:`~hexcot.costmodel.errors.HexcotError`."""
