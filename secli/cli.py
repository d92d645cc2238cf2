"""The `secli` command line.

Heavy libraries (JAX, orbax, matplotlib, and the env modules that import them) are imported inside
commands only, so `secli --help` stays fast.  To add a command, write a function decorated with
`@command`: its docstring is the help (end it with an example), a `UserError` it raises becomes
one `secli: error: ...` line on stderr with exit code 2.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any

import typer

from secli.errors import UserError

app = typer.Typer(
    name="secli",
    help="Skillset Empowerment research toolkit: validate, train and evaluate pipelines.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

PipelineArg = Annotated[Path, typer.Argument(help="Pipeline YAML file.", show_default=False)]
SetOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        "-s",
        metavar="KEY=VALUE",
        help="Override a config key (dotted path; VALUE is YAML). Repeatable.",
        show_default=False,
    ),
]


def command(fn: Callable[..., Any]) -> Callable[..., Any]:
    """Register `fn` as a command; a `UserError` from it becomes one line on stderr, exit 2."""

    @functools.wraps(fn)
    def run(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except UserError as e:
            typer.echo(f"secli: error: {e}", err=True)
            raise typer.Exit(2) from None

    return app.command()(run)


@command
def envs() -> None:
    """List the environments: sizes, action type, default skill horizon n, and what is random.

    Example: secli envs
    """
    from rich.console import Console
    from rich.table import Table

    from secli.envs import env_class, list_envs

    table = Table(title="secli environments")
    for column in ("id", "obs size", "actions", "underlying", "n", "stochastic"):
        table.add_column(column, no_wrap=column == "id")
    for env_id in list_envs():
        env = env_class(env_id)()
        kind = "discrete" if env.discrete_actions else "continuous"
        table.add_row(
            env_id,
            str(env.observation_size),
            f"{env.action_size} {kind}",
            str(env.underlying_size),
            str(env.horizon),
            env.stochastic,
        )
    Console().print(table)


@command
def validate(
    pipeline: PipelineArg,
    overrides: SetOpt = None,
    print_config: Annotated[
        bool, typer.Option("--print", help="Print the fully resolved config as YAML to stdout.")
    ] = False,
) -> None:
    """Load and validate a pipeline (with any --set overrides); report OK or the first error.

    With --print, stdout is only the resolved YAML (a valid pipeline itself) and OK goes to stderr.

    Example: secli validate pipelines/four_rooms_nav.yaml --set train.updates=10 --print
    """
    from secli.config import dump_yaml, load_pipeline

    cfg = load_pipeline(pipeline, overrides or [])
    ok = f"OK {pipeline}: name={cfg.name} env={cfg.env.id} method={cfg.method.id}"
    if print_config:
        typer.echo(dump_yaml(cfg), nl=False)
    typer.echo(ok, err=print_config)


def main() -> None:
    """Console-script entry point."""
    app(prog_name="secli")
