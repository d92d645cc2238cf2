"""Declaring a config field: `param(default, doc, **constraints)`, read by the validator; and the
caps of the fields that size arrays."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

from secli.errors import UserError

REQUIRED: Any = dataclasses.MISSING
"""The `param` default of a key the YAML must give."""

MAX_WIDTH = 1 << 22
"""The widest hidden layer of any network (4194304)."""
MAX_SKILL_DIM = 1024
"""The largest skill dimension d."""
MAX_MAPS = 1024
"""The most feature maps of a keypoint network."""
MAX_BATCH = 1 << 20
"""The most skills, episodes or candidates processed side by side (1048576)."""
MAX_SAMPLES = 1 << 24
"""The most samples, rollouts or episodes of one estimate or plot (16777216)."""
SIZE_CAP = (
    "sizes are capped so that the arrays they shape fit XLA's 32-bit sizes and a machine's"
    " memory; the caps: docs/pipeline-keys.md"
)
"""Why a size field has an upper bound: said with a value above it."""


def param(
    default: Any,
    doc: str,
    *,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    choices: Sequence[Any] | None = None,
    pattern: str | None = None,
    cap: int | None = None,
    performance: bool = False,
) -> Any:
    """Declare a config field: its default (or `REQUIRED`), a one-line doc and its constraints.

    `gt/ge/lt/le` bound a number, `choices` lists the allowed values and `pattern` is a regex a
    string must fully match; on a tuple field they apply to each element, and on a number-or-
    string field (`int | str`) each applies to the values of its kind.  `cap` is the `le` of a
    field that sizes arrays (one of the `MAX_*` above): a value beyond it is refused with
    `SIZE_CAP`, the reason.  `performance` marks a setting that changes only memory use and
    speed, never a result (documented apart).
    """
    le = le if cap is None else cap
    rules = {"gt": gt, "ge": ge, "lt": lt, "le": le, "choices": choices, "pattern": pattern}
    meta = {"doc": doc, "performance": performance, "why": "" if cap is None else SIZE_CAP}
    return dataclasses.field(default=default, metadata={**meta, **rules})


def check_product(name_a: str, a: int, name_b: str, b: int) -> None:
    """A `UserError` naming both sizes if `a` x `b` rollouts (e.g. skills x rollouts of each)
    exceed `MAX_SAMPLES`, the cap of every sample count."""
    if a * b > MAX_SAMPLES:
        raise UserError(
            f"{name_a} {a} x {name_b} {b} = {a * b} rollouts: above {MAX_SAMPLES}, the most one"
            " call rolls out; lower one of them"
        )
