"""Training progress: a rich progress bar on a terminal, plain periodic log lines otherwise.

    with TrainProgress(console, total=1000, start=0) as progress:
        progress.log({"update": 100, "mi_train": 1.23, "phi": 0.01, "updates_per_s": 12.3})

Off a terminal each `log` prints `update 100/1000  mi 1.2300  phi 0.0100  12.3 upd/s`.
"""

from __future__ import annotations

import math
from typing import Any

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)


def format_line(record: dict[str, Any], total: int) -> str:
    """One plain log line for a metrics record (keys update, mi_train, phi, updates_per_s)."""
    mi, phi = record.get("mi_train", math.nan), record.get("phi", math.nan)
    return (
        f"update {record['update']}/{total}  mi {mi:.4f}  phi {phi:.4f}"
        f"  {record['updates_per_s']:.1f} upd/s"
    )


class TrainProgress:
    """Reports logged updates: a live bar (update, ETA, MI, φ) on a TTY, else one line per log."""

    def __init__(self, console: Console, total: int, start: int) -> None:
        self.console, self.total = console, total
        self._bar: Progress | None = None
        if console.is_terminal:
            self._bar = Progress(
                TextColumn("update"),
                BarColumn(),
                MofNCompleteColumn(),
                TimeElapsedColumn(),
                TextColumn("ETA"),
                TimeRemainingColumn(),
                TextColumn("{task.fields[info]}"),
                console=console,
            )
            self._task = self._bar.add_task("train", total=total, completed=start, info="")

    def log(self, record: dict[str, Any]) -> None:
        """Show one logged update."""
        if self._bar is None:
            self.console.print(format_line(record, self.total), highlight=False, soft_wrap=True)
            return
        mi, phi = record.get("mi_train", math.nan), record.get("phi", math.nan)
        info = f"mi {mi:.3f}  φ {phi:.3f}  {record['updates_per_s']:.1f} upd/s"
        self._bar.update(self._task, completed=record["update"], info=info)

    def __enter__(self) -> TrainProgress:
        if self._bar is not None:
            self._bar.start()
        return self

    def __exit__(self, *exc: object) -> None:
        if self._bar is not None:
            self._bar.stop()
