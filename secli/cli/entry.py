"""The entry point: parse, run, and turn every way a command ends into its exit code."""

from __future__ import annotations

import os
import sys

import typer

import secli.cli.policy as policy
from secli.cli.registry import app
from secli.errors import ExitCode, signal_exit_code


def main(argv: list[str] | None = None) -> None:
    """Console-script entry point: runs `argv` (default: the process's arguments).

    A command-line error (an unknown command or option, a value out of range, a missing
    argument, an empty path) is one `secli: error: ...` line on stderr with exit code 2, like a
    `UserError`.  SIGTERM stops a command as Ctrl-C does (exit 143 instead of 130); after either,
    the process exits at once, without the interpreter's teardown, which can crash while XLA's
    threads still run (everything secli writes is closed by then).
    """
    from secli.run.failures import interrupts_named

    with interrupts_named() as received:
        code = _run_app(argv)
    if code in (ExitCode.SIGINT, ExitCode.SIGTERM):
        if not policy.interrupt_said:  # stopped while Typer parsed: it exits 130 and says nothing
            typer.echo("interrupted while starting; nothing done", err=True)
            code = signal_exit_code(received[-1] if received else None)
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    raise SystemExit(code)


def _run_app(argv: list[str] | None) -> int:
    """Run the Typer app on `argv`; its exit code."""
    args = sys.argv[1:] if argv is None else argv
    try:
        empty = _empty_argument(args)
        if empty is not None:
            typer.echo(f"secli: error: {empty}: empty value; give a path or value", err=True)
            return ExitCode.USAGE
        code = app(args=args, prog_name="secli", standalone_mode=False)
    except typer.TyperException as e:  # the usage errors of Typer's parser
        if type(e).__name__ != "NoArgsIsHelpError":  # bare `secli` has printed the help
            message = " ".join(e.format_message().split())
            where = getattr(getattr(e, "ctx", None), "command_path", "secli")
            typer.echo(f"secli: error: {message} (see: {where} --help)", err=True)
        code = ExitCode.USAGE
    return int(code or 0)


def _empty_argument(args: list[str]) -> str | None:
    """The option (or "argument") given an empty value, e.g. `--run-dir ""`, which would mean
    the working directory; None if there is none."""
    for i, arg in enumerate(args):
        if arg == "":
            before = args[i - 1] if i and args[i - 1].startswith("--") else "an argument"
            return before
        if arg.startswith("--") and arg.endswith("=") and "=" not in arg[:-1]:
            return arg[:-1]
    return None
