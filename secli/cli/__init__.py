"""The `secli` command line: the Typer app (`app`), one module per group of commands, the
shared options, the printers and the failure policy.  `main` is the console-script entry point.
"""

from secli.cli import pipelines, skillsets, tables  # noqa: F401  (registers the commands)
from secli.cli.entry import main
from secli.cli.registry import app

__all__ = ["app", "main"]
