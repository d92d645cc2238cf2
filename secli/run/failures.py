"""What turns failures into a clean stop: SIGTERM as Ctrl-C, a signal during training as a stop
between updates, out-of-memory as one line."""

from __future__ import annotations

import contextlib
import dataclasses
import signal
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

from secli.errors import DiskError, OutOfMemoryError

if TYPE_CHECKING:
    from secli.config import PipelineConfig


@contextlib.contextmanager
def _handling(handler: Any, *signals: signal.Signals) -> Iterator[None]:
    """`handler` for `signals` within the block, the previous handlers back afterwards; only the
    main thread can handle signals, elsewhere this does nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.signal(s, handler) for s in signals}
    try:
        yield
    finally:
        for s, before in previous.items():
            signal.signal(s, before)


@contextlib.contextmanager
def interrupts_named() -> Iterator[list[str]]:
    """SIGINT and SIGTERM (what schedulers and `kill` send) raise KeyboardInterrupt(its name),
    so SIGTERM stops a command as Ctrl-C does; the names received are appended to the list
    yielded, for the exit code (main thread only)."""
    received: list[str] = []

    def interrupt(signum: int, frame: Any) -> None:
        received.append(signal.Signals(signum).name)
        raise KeyboardInterrupt(received[-1])

    with _handling(interrupt, signal.SIGINT, signal.SIGTERM):
        yield received


@dataclasses.dataclass
class StopRequest:
    """The name of the first SIGINT or SIGTERM received while `stop_on_signal` was installed."""

    signal: str | None = None

    def check(self) -> None:
        """Raise KeyboardInterrupt(the signal's name) if a stop was requested."""
        if self.signal is not None:
            raise KeyboardInterrupt(self.signal)


_active: StopRequest | None = None  # the request of the outermost `stop_on_signal` block


@contextlib.contextmanager
def stop_on_signal() -> Iterator[StopRequest]:
    """Within the block the first SIGINT or SIGTERM only records a stop request, which the
    caller reads at safe points (`StopRequest.check`, between updates), so no library call (an
    import, an XLA compilation, an orbax write) is cut off midway; a second one raises
    KeyboardInterrupt at once.  A nested block shares the outer one's request.  Main thread
    only; elsewhere the request stays empty."""
    global _active
    if _active is not None:
        yield _active
        return
    request = StopRequest()

    def record(signum: int, frame: Any) -> None:
        name = signal.Signals(signum).name
        if request.signal is not None:
            raise KeyboardInterrupt(name)
        request.signal = name

    _active = request
    try:
        with _handling(record, signal.SIGINT, signal.SIGTERM):
            yield request
    finally:
        _active = None


@contextlib.contextmanager
def out_of_memory_named(
    cfg: PipelineConfig, *extra: str, writing: Path | None = None
) -> Iterator[None]:
    """An out-of-memory error becomes one line naming the config's sizes (network widths, batch,
    sample counts) and `extra` ones (`OutOfMemoryError`); a full disk, which tensorstore reports
    alike, a `DiskError` naming `writing` (the folder being written)."""
    try:
        yield
    except Exception as e:
        first = (str(e).strip().splitlines() or [""])[0]
        if not (isinstance(e, MemoryError) or first.startswith("RESOURCE_EXHAUSTED")):
            raise
        if "writing" in first.lower():  # tensorstore reports a full disk as RESOURCE_EXHAUSTED
            where = f"{writing}: " if writing is not None else ""
            raise DiskError(
                f"{where}cannot write a checkpoint (no space left on the device?): free some disk"
                " space, then continue with --resume"
            ) from None
        sizes = [
            f"method.{f.name}={_plain(getattr(cfg.method, f.name))}"
            for f in dataclasses.fields(cfg.method)
            if any(word in f.name for word in ("hidden", "batch", "samples", "maps"))
        ]
        raise OutOfMemoryError(
            f"out of memory ({first[:160] or type(e).__name__}) with"
            f" {', '.join([*sizes, *extra])}: make them smaller"
        ) from None


def _plain(value: Any) -> str:
    return f"[{', '.join(map(str, value))}]" if isinstance(value, tuple | list) else str(value)
