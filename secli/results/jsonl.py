"""Reading the run directory's JSON-lines logs (metrics.jsonl, eval.jsonl); no JAX."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any


def read_records(path: Path) -> list[dict[str, Any]]:
    """The well-formed lines of a JSONL file: objects with an integer `update` (none if missing).

    Malformed lines (e.g. one cut short by a crash) are skipped.
    """
    if not path.is_file():
        return []
    records = []
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(record, dict) and isinstance(record.get("update"), int):
            records.append(record)
    return records
