"""The pipelines that ship inside the package (`secli/pipelines/*.yaml`), found by name.

A pipeline argument is a file path, or the name of a shipped pipeline (`four_rooms_nav_quick`,
with or without `.yaml`) where no such file exists: `secli run four_rooms_nav_quick` runs the
packaged file from any folder, installed or from a clone.
"""

from __future__ import annotations

import difflib
from importlib import resources
from pathlib import Path

from secli.errors import UserError

PACKAGE = "secli"
FOLDER = "pipelines"


def shipped() -> dict[str, Path]:
    """Name -> path of every shipped pipeline, sorted by name."""
    folder = Path(str(resources.files(PACKAGE) / FOLDER))
    return {p.stem: p for p in sorted(folder.glob("*.yaml"))}


def resolve(pipeline: str | Path) -> Path:
    """The file a pipeline argument names: the path itself if it exists, else the shipped
    pipeline of that name; a `UserError` naming it (and the nearest names) if neither is."""
    path = Path(pipeline)
    if path.exists():
        return path
    name = path.name.removesuffix(".yaml")
    found = shipped()
    if len(path.parts) == 1 and name in found:
        return found[name]
    close = difflib.get_close_matches(name, list(found), n=3)
    hint = f"; did you mean {', '.join(close)}?" if close else ""
    raise UserError(
        f"{pipeline}: no such file, nor a shipped pipeline of that name{hint}"
        " (`secli pipelines` lists them)"
    )
