"""The Typer app and `command`, which registers a command under the exit-code policy.

Heavy libraries (JAX, orbax, matplotlib, and the env modules that import them) are imported inside
commands only, so `secli --help` stays fast.  To add a command, write a function decorated with
`@command` in the module of its group: its docstring is the help (end it with an example), a
`UserError` it raises becomes one `secli: error: ...` line on stderr with exit code 2, and so
does an `OSError` (a full or read-only disk): work finished before it (checkpoints, printed
results) is kept.
"""

from __future__ import annotations

import functools
import logging
from collections.abc import Callable
from typing import Annotated, Any

import typer
import typer.core

import secli.cli.policy as policy
from secli.errors import ExitCode, UserError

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
    `OSError` and a JAX backend that cannot start.  Use as `@command` or `@command(name="eval")`."""
    if fn is None:
        return functools.partial(command, name=name)

    @functools.wraps(fn)
    def run(*args: Any, **kwargs: Any) -> Any:
        # Library log lines (orbax's, via absl) would precede secli's own one-line messages.
        logging.getLogger("absl").setLevel(logging.CRITICAL)
        try:
            policy.check_jax_environment()
            return fn(*args, **kwargs)
        except UserError as e:
            typer.echo(f"secli: error: {e}", err=True)
            raise typer.Exit(e.code) from None
        except KeyboardInterrupt as e:  # train and run say more (`policy.on_interrupt`)
            name = e.args[0] if e.args and isinstance(e.args[0], str) else None
            raise policy.say_interrupted("interrupted", name) from None
        except OSError as e:  # a full or read-only disk, a file where a folder should be
            where = f"{e.filename}: " if e.filename else ""
            typer.echo(f"secli: error: {where}{e.strerror or e}", err=True)
            raise typer.Exit(policy.os_error_code(e)) from None
        except Exception as e:
            if not policy.from_jax_backend_start(e):
                raise
            problem = (str(e).strip().splitlines() or [type(e).__name__])[0][:200]
            message = f"JAX cannot start a backend ({problem}); {policy.jax_env()}"
            typer.echo(f"secli: error: {message}", err=True)
            raise typer.Exit(ExitCode.USAGE) from None

    return app.command(name=name)(run)
