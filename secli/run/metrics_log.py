"""Where training metrics go: metrics.jsonl (the source of truth) and, with
`train.tensorboard: true`, TensorBoard event files in `RUN_DIR/tensorboard/` to watch live."""

from __future__ import annotations

import json
import os
from pathlib import Path
from types import TracebackType
from typing import Any

from secli.run.run_dir import METRICS, TENSORBOARD


class MetricsLog:
    """Appends one record per logged update; `write(record)` (a dict with `update`).

    `enabled` False (processes other than the primary) writes nothing.  TensorBoard events of
    updates after `start` (left by a killed session) are purged, as metrics.jsonl is truncated.
    """

    def __init__(self, run_dir: Path, start: int, *, tensorboard: bool, enabled: bool) -> None:
        self.path, self.start = run_dir / METRICS, start
        self.tensorboard_dir = run_dir / TENSORBOARD if tensorboard and enabled else None
        self.enabled = enabled
        self._file: Any = None
        self._board: Any = None

    def __enter__(self) -> MetricsLog:
        if self.enabled:
            self._file = self.path.open("a", encoding="utf-8")
        if self.tensorboard_dir is not None:  # installed: checked when the config was validated
            from tensorboardX import SummaryWriter

            # tensorboardX names a file by the second it opens and truncates one of that name: a
            # session's own suffix keeps a quick resume from overwriting the previous session.
            self._board = SummaryWriter(
                str(self.tensorboard_dir),
                purge_step=self.start + 1,
                filename_suffix=f".from{self.start}.pid{os.getpid()}",
            )
        return self

    def write(self, record: dict[str, Any]) -> None:
        if self._file is not None:
            self._file.write(json.dumps(record) + "\n")
            self._file.flush()
        if self._board is not None:
            for name, value in record.items():
                if name != "update":
                    self._board.add_scalar(name, value, record["update"])
            self._board.flush()

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if self._board is not None:
            self._board.close()
        if self._file is not None:
            self._file.close()
