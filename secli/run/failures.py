"""What turns failures into a clean stop: SIGINT and SIGTERM (what schedulers and `kill` send)
held, raised or taken as a stop request, a second signal that stops at once, out-of-memory as
one line.

What a signal does depends on where the main thread is:

- held (`held`; in a `python -m secli` process from its first line, `hold_process`): while the
  command line imports and parses, and after the command: recorded in `session.pending`, never
  raised (raised inside an import or Typer's dispatch, it printed a traceback);
- raised (`interrupts_named`: a command, a later stage of `secli run`): KeyboardInterrupt(its
  name), and at once on entering the block for one received before;
- requested (`stop_on_signal`: training and the commands around it): recorded and honoured at
  safe points (`StopRequest.check`); a second one raises KeyboardInterrupt.

Python runs a handler between bytecodes of the main thread only, never inside a long XLA
computation.  So in a `python -m secli` process a thread also reads each signal as it arrives
(`signal.set_wakeup_fd`): after a second one it gives the main thread `AT_ONCE_S` seconds to
stop, then says one line, releases this process's run locks and ends the process
(`_stop_at_once`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

from secli.errors import DiskError, OutOfMemoryError, signal_exit_code
from secli.run.run_lock import release_held

if TYPE_CHECKING:
    from secli.config import PipelineConfig

HELD = (signal.SIGINT, signal.SIGTERM)
AT_ONCE_S = 1.0  # how long a second signal leaves the main thread before the process ends


@dataclasses.dataclass
class Session:
    """What the signals of one run of the command line did; read by the entry point
    (`secli.cli.entry`) and by a stop at once."""

    pending: list[str] = dataclasses.field(default_factory=list)  # received while held
    line: str | None = None  # the `interrupted ...` line said (`say`)
    code: int = 0  # the exit code that came with it
    advice: Callable[[], str] | None = None  # how to go on after a stop at once (`advising`)
    exiting: int | None = None  # the exit code, once decided: a signal then changes nothing


session = Session()
_holding = False  # within `held`: a stop request left over at the end goes to `session.pending`
_process = False  # `hold_process` ran: signals are held for the rest of the process
_say_lock = threading.Lock()  # one `interrupted` line; a stop at once keeps it to the end


def say(line: str, code: int) -> None:
    """Print `line`, the one `interrupted ...` line of this run, with exit `code` to come (if a
    stop at once said its own, this waits for the process to end)."""
    with _say_lock:
        print(line, file=sys.stderr, flush=True)
        session.line, session.code = line, code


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


def _hold(signum: int, frame: Any) -> None:
    """A held signal: recorded, until the exit code is decided (then it changes nothing)."""
    if session.exiting is None:
        session.pending.append(signal.Signals(signum).name)


@contextlib.contextmanager
def held() -> Iterator[Session]:
    """Within the block SIGINT and SIGTERM are recorded in the session yielded (a fresh one),
    never raised; under `hold_process`, the process's session, and the hold stays after."""
    global session, _holding
    if _process:
        yield session
        return
    session, _holding = Session(), True
    try:
        with _handling(_hold, *HELD):
            yield session
    finally:
        _holding = False


def hold_process(received: list[int]) -> None:
    """Hold SIGINT and SIGTERM (`held`) for the rest of the process, with `received` (the
    numbers of those that came before, held by `secli.__main__`) pending, and start the thread
    that stops the process at once after a second one (`_watch`).  Main thread only."""
    global _holding, _process
    for s in HELD:
        signal.signal(s, _hold)
    early = [signal.Signals(s).name for s in received]  # `received` gets no more from here
    session.pending[:0] = early
    _holding = _process = True
    read_fd, write_fd = os.pipe()
    os.set_blocking(write_fd, False)
    signal.set_wakeup_fd(write_fd, warn_on_full_buffer=False)
    watcher = threading.Thread(target=_watch, args=(read_fd, early), name="secli-signals")
    watcher.daemon = True
    watcher.start()


def _watch(read_fd: int, names: list[str]) -> None:
    """Read each SIGINT and SIGTERM as it arrives (`names`: those that came before); after the
    second, give the main thread `AT_ONCE_S` to end the process, then end it."""
    while len(names) < 2:
        names += [signal.Signals(b).name for b in os.read(read_fd, 64) if b in HELD]
    time.sleep(AT_ONCE_S)
    _stop_at_once(names[0])


def _stop_at_once(name: str) -> None:
    """End the process now, with the code of the first signal `name` and one line (none if one
    was said, or once the exit code was decided: that code stands), this process's run locks
    released; what is being written stays unfinished, as after a SIGKILL."""
    _say_lock.acquire()  # never released: no other line after this one
    code = signal_exit_code(name)
    if session.exiting is not None:
        code = session.exiting
    elif session.line is not None:
        code = session.code
    else:
        advice = session.advice() if session.advice else ""
        line = "interrupted again: stopped at once" + (f"; {advice}" if advice else "")
        _flush()
        os.write(2, f"{line}\n".encode())
    release_held()
    _flush()
    os._exit(code)


def _flush() -> None:
    """Flush stdout and stderr, waiting half a second at most: the main thread may hold one of
    them, blocked on a full pipe."""

    def flush() -> None:
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):  # closed, or a broken pipe: nothing to save
                stream.flush()

    flusher = threading.Thread(target=flush, daemon=True)
    flusher.start()
    flusher.join(0.5)


@contextlib.contextmanager
def advising(advice: Callable[[], str]) -> Iterator[None]:
    """Within the block the line of a stop at once ends with `advice()` (how to go on; it is
    called from another thread and must import nothing)."""
    before, session.advice = session.advice, advice
    try:
        yield
    finally:
        session.advice = before


@contextlib.contextmanager
def interrupts_named() -> Iterator[None]:
    """Within the block SIGINT and SIGTERM raise KeyboardInterrupt(the signal's name), so SIGTERM
    stops a command as Ctrl-C does; one received before (held, or a stop requested around the
    block) raises on entry.  Main thread only."""

    def interrupt(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt(signal.Signals(signum).name)

    with _handling(interrupt, *HELD):
        waiting = _active.signal if _active is not None else None
        if waiting is None and session.pending:
            waiting = session.pending.pop(0)
        if waiting is not None:
            raise KeyboardInterrupt(waiting)
        yield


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
    KeyboardInterrupt at once.  A nested block shares the outer one's request; a request still
    unread when the outermost block ends goes to `session.pending` within `held` (the entry
    point then says it), so none is lost.  Main thread only; elsewhere the request stays
    empty."""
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
        with _handling(record, *HELD):
            yield request
        if request.signal is not None and _holding:
            session.pending.append(request.signal)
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
