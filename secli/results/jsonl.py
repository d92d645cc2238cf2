"""Reading the run directory's JSON-lines logs (metrics.jsonl, eval.jsonl); no JAX."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from secli.errors import UserError


def text_lines(path: Path) -> list[str]:
    """The lines of the JSON-lines file `path` (none if it does not exist), decoded as UTF-8.

    A line that is not UTF-8 is a `UserError` naming the file, the line and the fix, except the
    last line of a file that does not end in a newline: a crash cut it short, and it is dropped.
    """
    if not path.is_file():
        return []
    data = path.read_bytes()
    raw = data.splitlines()
    lines = []
    for i, line in enumerate(raw, 1):
        try:
            lines.append(line.decode("utf-8"))
        except UnicodeDecodeError as e:
            if i == len(raw) and not data.endswith(b"\n"):
                break
            raise UserError(
                f"{path}:{i}: not UTF-8 text (byte 0x{line[e.start]:02x} at column {e.start + 1});"
                " secli writes this file as UTF-8 JSON, one object a line: delete or repair"
                " that line"
            ) from None
    return lines


def numbered_records(path: Path) -> list[tuple[int, dict[str, Any]]]:
    """(line number, record) of each well-formed line of a JSONL file: an object with an
    integer `update` (none if the file is missing).

    Malformed lines (e.g. one cut short by a crash) are skipped; a line that is not UTF-8 is a
    `UserError` (`text_lines`).
    """
    records = []
    for i, line in enumerate(text_lines(path), 1):
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(record, dict) and isinstance(record.get("update"), int):
            records.append((i, record))
    return records


def read_records(path: Path) -> list[dict[str, Any]]:
    """The well-formed records of a JSONL file, in order (`numbered_records`)."""
    return [record for _, record in numbered_records(path)]
