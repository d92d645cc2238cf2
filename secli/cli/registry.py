"""The Typer app and `command`, which registers a command under the exit-code policy.

Heavy libraries (JAX, orbax, matplotlib, and the env modules that import them) are imported inside
commands only, so `secli --help` stays fast.  To add a command, write a function decorated with
`@command` in the module of its group: its docstring is the help (end it with an example), a
`UserError` it raises becomes one `secli: error: ...` line on stderr with exit code 2, and so
does an `OSError` (a full or read-only disk): work finished before it (checkpoints, printed
results) is kept.  Within a command SIGINT and SIGTERM raise KeyboardInterrupt, one line and
exit 130 or 143 (`secli.run.failures.interrupts_named`), unless the command takes them as a
stop request (`stop_on_signal`).
"""

from __future__ import annotations

import functools
import logging
import warnings
from collections.abc import Callable
from typing import Annotated, Any

import typer
import typer.core

import secli.cli.policy as policy
from secli.errors import ExitCode, UserError, out_of_memory
from secli.run import failures

app = typer.Typer(
    name="secli",
    help="Skillset Empowerment research toolkit: validate, train and evaluate pipelines.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
)


# Typer 0.29's rich help prints `<bool>` beside a flag, which takes no value: show none.
_display_type_rich = typer.core.TyperOption.display_type_rich


typer.core.TyperOption.display_type_rich = lambda self, ctx: (  # type: ignore[method-assign]
    None if self.is_flag and self.metavar is None else _display_type_rich(self, ctx)
)


def _version(show: bool) -> None:
    """Print secli's version and JAX's (from the installed metadata: no import) and exit."""
    if not show:
        return
    from importlib.metadata import PackageNotFoundError, version

    def installed(dist: str) -> str:
        try:
            return version(dist)
        except PackageNotFoundError:
            return "not installed"

    typer.echo(f"secli {installed('secli')} (jax {installed('jax')})")
    raise typer.Exit()


@app.callback()
def _main(
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_version, is_eager=True, help="Print the version and exit."
        ),
    ] = False,
) -> None:
    """Skillset Empowerment research toolkit: validate, train and evaluate pipelines."""


def command(fn: Callable[..., Any] | None = None, *, name: str | None = None) -> Any:
    """Register `fn` as a command (named `name`, default the function's name); a `UserError` from
    it becomes one line on stderr and its exit code (`secli.errors.ExitCode`), and so do an
    `OSError`, an out-of-memory error (exit 4, naming the call's size options) and a JAX backend
    that cannot start.  Use as `@command` or `@command(name="eval")`."""
    if fn is None:
        return functools.partial(command, name=name)
    app_name = name or fn.__name__

    @functools.wraps(fn)
    def run(*args: Any, **kwargs: Any) -> Any:
        # Library log lines (orbax's, via absl) would precede secli's own one-line messages, and
        # an orbax save cut short (by an out-of-memory error) warns of its coroutines after them.
        logging.getLogger("absl").setLevel(logging.CRITICAL)
        warnings.filterwarnings("ignore", r"coroutine .* was never awaited", RuntimeWarning)
        started = False
        try:
            with failures.interrupts_named():  # raises at once for a signal held until now
                started = True
                policy.check_jax_environment()
                return fn(*args, **kwargs)
        except UserError as e:
            typer.echo(f"secli: error: {e}", err=True)
            raise typer.Exit(e.code) from None
        except KeyboardInterrupt as e:  # train, run and reproduce say more (`policy.on_interrupt`)
            line = "interrupted" if started else "interrupted while starting; nothing done"
            raise policy.say_interrupted(line, policy.interrupt_signal(e)) from None
        except OSError as e:  # a full or read-only disk, a file where a folder should be
            where = f"{e.filename}: " if e.filename else ""
            typer.echo(f"secli: error: {where}{e.strerror or e}", err=True)
            raise typer.Exit(policy.os_error_code(e)) from None
        except Exception as e:
            memory = out_of_memory(e)  # where the command has not named its own sizes
            if memory is not None:
                sizes = _size_options(kwargs)
                message = f"out of memory ({memory}) in secli {app_name}"
                message += f" with {sizes}: make them smaller" if sizes else ": use smaller sizes"
                typer.echo(f"secli: error: {message}", err=True)
                raise typer.Exit(ExitCode.OUT_OF_MEMORY) from None
            if not policy.from_jax_backend_start(e):
                raise
            problem = (str(e).strip().splitlines() or [type(e).__name__])[0][:200]
            message = f"JAX cannot start a backend ({problem}); {policy.jax_env()}"
            typer.echo(f"secli: error: {message}", err=True)
            raise typer.Exit(ExitCode.USAGE) from None

    return app.command(name=name)(run)


_NOT_SIZES = frozenset({"seed", "step", "repeats", "iterations", "num_processes", "process_id"})


def _size_options(kwargs: dict[str, Any]) -> str:
    """The options of a command call that size its arrays, as typed: its integer options but
    the counts of repetitions and ids above, and its --set overrides (`--samples 64, --set
    method.batch=16`)."""
    words = []
    for key, value in kwargs.items():
        values = value if isinstance(value, list) else [value]
        if key == "overrides":
            words += [f"--set {v}" for v in values if v is not None]
        elif key not in _NOT_SIZES and values and all(type(v) is int for v in values):
            words += [f"--{key.replace('_', '-')} {v}" for v in values]
    return ", ".join(words)
