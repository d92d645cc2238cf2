"""Declaring a config field: `param(default, doc, **constraints)`, read by the validator."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

REQUIRED: Any = dataclasses.MISSING
"""The `param` default of a key the YAML must give."""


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
    performance: bool = False,
) -> Any:
    """Declare a config field: its default (or `REQUIRED`), a one-line doc and its constraints.

    `gt/ge/lt/le` bound a number, `choices` lists the allowed values and `pattern` is a regex a
    string must fully match; on a tuple field they apply to each element, and on a number-or-
    string field (`int | str`) each applies to the values of its kind.  `performance` marks a
    setting that changes only memory use and speed, never a result (documented apart).
    """
    rules = {"gt": gt, "ge": ge, "lt": lt, "le": le, "choices": choices, "pattern": pattern}
    meta = {"doc": doc, "performance": performance, **rules}
    return dataclasses.field(default=default, metadata=meta)
