"""Write docs/cli.md, the CLI reference, from the Typer app itself.

    python docs/_gen_cli.py            # rewrite docs/cli.md
    python docs/_gen_cli.py --check    # exit 1 if docs/cli.md differs from what the app gives

tests/test_docs.py runs `render()` and fails when docs/cli.md is stale, so a changed option or
help text needs this script run once.
"""

from __future__ import annotations

import inspect
import sys
from pathlib import Path
from typing import Any

import typer

CLI_MD = Path(__file__).resolve().parent / "cli.md"

HEADER = """\
# Command-line reference

Every command of `secli`, its arguments and options, as `secli COMMAND --help` prints them.
This page is generated from the program (`python docs/_gen_cli.py`); a test fails when it is out
of date. Errors are one `secli: error: ...` line on stderr; the exit codes are in
[exit-codes.md](exit-codes.md).
"""


def _clean(text: str | None) -> str:
    """Help text as plain Markdown: Typer's escaped brackets unescaped, `\\b` markers dropped."""
    if not text:
        return ""
    text = inspect.cleandoc(text).replace("\\[", "[").replace("\b", "")
    return "\n".join(line.rstrip() for line in text.splitlines()).strip()


def _cell(text: str) -> str:
    """One Markdown table cell: one line, pipes escaped."""
    return " ".join(text.split()).replace("|", "\\|")


def _rows(ctx: Any, params: list[Any], head: str) -> list[str]:
    """A `| head | help |` table of `params` as `--help` lists them (names, metavar, default)."""
    rows = [f"| {head} | help |", "| --- | --- |"]
    for p in params:
        record = p.get_help_record(ctx)
        if record is None:
            continue
        names, help_ = record
        rows.append(f"| `{names}` | {_cell(_clean(help_))} |")
    return [*rows, ""]


def _command_section(group: Any, name: str) -> str:
    """The Markdown section of one command: usage, help, arguments, options."""
    cmd = group.commands[name]
    ctx = cmd.context_class(cmd, info_name=f"secli {name}")
    usage = " ".join(cmd.collect_usage_pieces(ctx))
    lines = [f"## `secli {name}`", "", "```text", f"secli {name} {usage}".rstrip(), "```", ""]
    lines += [_clean(cmd.help), ""]
    args = [p for p in cmd.params if p.param_type_name == "argument"]
    opts = [p for p in cmd.params if p.param_type_name == "option" and not p.hidden]
    if args:
        lines += _rows(ctx, args, "argument")
    if opts:
        lines += _rows(ctx, opts, "option")
    return "\n".join(lines)


def render() -> str:
    """docs/cli.md as the current `secli.cli.app` defines it."""
    from secli.cli import app

    group = typer.main.get_command(app)
    ctx = group.context_class(group, info_name="secli")
    top = [HEADER, "```text", "secli " + " ".join(group.collect_usage_pieces(ctx)), "```", ""]
    top += [_clean(group.help), ""]
    gopts = [p for p in group.params if p.param_type_name == "option" and not p.hidden]
    if gopts:
        top += _rows(ctx, gopts, "option")
    top += ["| command | what it does |", "| --- | --- |"]
    for name in group.commands:
        first = _clean(group.commands[name].help).split("\n\n")[0]
        top.append(f"| [`{name}`](#secli-{name}) | {_cell(first)} |")
    top.append("")
    sections = [_command_section(group, name) for name in group.commands]
    return "\n".join(top) + "\n" + "\n".join(sections).rstrip() + "\n"


def main(argv: list[str]) -> int:
    text = render()
    if "--check" in argv:
        if CLI_MD.read_text() != text:
            print("docs/cli.md is out of date: run python docs/_gen_cli.py", file=sys.stderr)
            return 1
        return 0
    CLI_MD.write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
