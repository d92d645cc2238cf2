"""The entry point: parse, run, and turn every way a command ends into its exit code."""

from __future__ import annotations

import os
import sys

import typer

from secli.cli.registry import app
from secli.errors import ExitCode, signal_exit_code


def run_process(received: list[int]) -> None:
    """`main` as the whole process (`python -m secli`): SIGINT and SIGTERM held from here to its
    end, those in `received` (numbers) pending, and a second one stops it at once
    (`secli.run.failures.hold_process`)."""
    from secli.run import failures

    failures.hold_process(received)
    main()


def main(argv: list[str] | None = None) -> None:
    """Console-script entry point: runs `argv` (default: the process's arguments).

    A command-line error (an unknown command or option, a value out of range, a missing
    argument, an empty path) is one `secli: error: ...` line on stderr with exit code 2, like a
    `UserError`.  SIGINT and SIGTERM are held while Typer parses (`secli.run.failures.held`): the
    command stops as it starts (`secli.cli.registry.command`); one that comes after a command
    that succeeded still ends the run with its code (130, 143) and one line; after a command
    that failed its error line and code stand.  After a stop by a signal the process exits at
    once, without the interpreter's teardown, which can crash while XLA's threads still run
    (everything secli writes is closed by then).
    """
    from secli.run import failures

    with failures.held() as run:
        run.exiting = code = _run_app(argv)  # from here a signal changes nothing
        if code == ExitCode.OK and run.pending and run.line is None:
            run.exiting = code = signal_exit_code(run.pending[0])
            failures.say("interrupted as secli exited; the command had finished", code)
        if code in (ExitCode.SIGINT, ExitCode.SIGTERM):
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
