"""User-facing errors."""

from __future__ import annotations


class UserError(Exception):
    """An error caused by the user's input (a pipeline file, a flag), not by a bug in secli.

    Its message is always one line: whitespace runs, newlines included, collapse to one space.
    The CLI prints it as `secli: error: <message>` and exits with code 2, without a traceback.
    """

    def __init__(self, message: str) -> None:
        super().__init__(" ".join(str(message).split()))
