"""User-facing errors and the command line's exit codes (the table: docs/exit-codes.md)."""

from __future__ import annotations

import enum


class ExitCode(enum.IntEnum):
    """What `secli` exits with.  Every code but 0, 1 and the signals' comes with one
    `secli: error: ...` line on stderr; a signal's with one `interrupted ...` line."""

    OK = 0
    BUG = 1  # an unexpected exception: a bug in secli (a traceback); please report it
    USAGE = 2  # bad input: a pipeline file, a flag, a path, an environment variable
    DIVERGED = 3  # training met a non-finite metric or state; the bad state was not saved
    OUT_OF_MEMORY = 4  # the device or host ran out of memory
    DISK = 5  # a file could not be written: a full, read-only or failing disk, no permission
    SIGINT = 130  # Ctrl-C (128 + 2)
    SIGTERM = 143  # SIGTERM, what schedulers and `kill` send (128 + 15)


def signal_exit_code(name: str | None) -> ExitCode:
    """The exit code of a stop by the signal `name` ("SIGINT", "SIGTERM"; None: Ctrl-C)."""
    return ExitCode.SIGTERM if name == "SIGTERM" else ExitCode.SIGINT


class UserError(Exception):
    """An error caused by the user's input (a pipeline file, a flag), not by a bug in secli.

    Its message is always one line: whitespace runs, newlines included, collapse to one space.
    The CLI prints it as `secli: error: <message>` and exits with `code`, without a traceback.
    """

    code: ExitCode = ExitCode.USAGE

    def __init__(self, message: str) -> None:
        super().__init__(" ".join(str(message).split()))


class DivergedError(UserError):
    """Training produced a non-finite metric or state (exit 3)."""

    code = ExitCode.DIVERGED


class OutOfMemoryError(UserError):
    """The device or host ran out of memory (exit 4)."""

    code = ExitCode.OUT_OF_MEMORY


class DiskError(UserError):
    """A file could not be written: a full or read-only disk, no permission (exit 5)."""

    code = ExitCode.DISK


def out_of_memory(error: BaseException) -> str | None:
    """What an out-of-memory error says (its first line, at most 160 characters); None if
    `error` is not one.  A MemoryError is, and so is XLA's RESOURCE_EXHAUSTED or "Out of memory"
    (an allocation that fails while a computation is dispatched comes as INTERNAL), but not
    tensorstore's RESOURCE_EXHAUSTED of a failed write: a full disk."""
    first = (str(error).strip().splitlines() or [""])[0]
    if isinstance(error, MemoryError):
        return first[:160] or "MemoryError"
    if "writing" in first.lower() or not (
        first.startswith("RESOURCE_EXHAUSTED") or "Out of memory" in first
    ):
        return None
    return first[:160]
