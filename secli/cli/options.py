"""The options several commands share, and how they read."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

PipelineArg = Annotated[
    Path,
    typer.Argument(
        metavar="PIPELINE",
        help="Pipeline: a YAML file, or the name of a shipped pipeline (`secli pipelines`).",
        show_default=False,
    ),
]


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


RunDirOpt = Annotated[
    Path | None,
    typer.Option(
        help=r"Run directory (what --resume continues) \[default: checkpoints/<name>/seed-<S>/].",
        show_default=False,
    ),
]


SeedOpt = Annotated[
    int | None,
    typer.Option(
        min=0,
        help=r"Master random seed, the same as --set seed=S (not both) \[default: the file's].",
        show_default=False,
    ),
]


JsonOpt = Annotated[
    bool, typer.Option("--json", help="Print the result as JSON on stdout instead of a table.")
]


OutFilesOpt = Annotated[
    list[Path] | None,
    typer.Option(
        "--out",
        metavar="FILE",
        help="Also write the result to FILE: JSON if it ends in .json, else markdown. Repeatable.",
        show_default=False,
    ),
]


ResumeOpt = Annotated[
    bool,
    typer.Option(
        "--resume",
        help="Continue the run in the run directory from its latest checkpoint (same seed, env"
        " and method; train, eval, visualize, hier_policy and stages may change).",
    ),
]


RecordOpt = Annotated[
    Path | None,
    typer.Option(
        metavar="FILE",
        help="Also append the result as one JSON line to this records file"
        " (secli.results.result_records; checked before anything runs).",
        show_default=False,
    ),
]


ForceOpt = Annotated[
    bool,
    typer.Option(
        "--force",
        help="Start over: delete what a secli run wrote there first (its config.yaml,"
        " metrics.jsonl, eval.jsonl, checkpoints, figures and hier results); refuses, naming"
        " the file, if anything else is there.",
    ),
]


def is_json(path: Path) -> bool:
    """Whether an --out FILE is written as JSON (FILE.json) rather than markdown."""
    return path.suffix.lower() == ".json"


def listed(values: list[str] | None) -> list[str] | None:
    """A repeatable option whose values may also be comma lists: "a,b" "c" -> [a, b, c]."""
    items = [v.strip() for value in values or [] for v in value.split(",") if v.strip()]
    return items or None
