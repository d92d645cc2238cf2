"""One writer per run directory: `RUN_DIR/.secli.lock` names the host and PID that train there.

A second `secli train` (fresh, `--resume` or `--force`) on a live run, or a second `secli
reproduce` on a run another one trains or scores, is refused with one line instead of writing or
deleting files under it.  The lock is released on any exit the process survives (return,
exception, Ctrl-C, SIGTERM, a second signal that stops it at once: `release_held`); a lock left
by a killed process is stale, which is detected by its PID on the same host and taken over.
"""

from __future__ import annotations

import contextlib
import os
import socket
import time
from collections.abc import Iterator
from pathlib import Path

from secli.errors import UserError

LOCK = ".secli.lock"
_held: dict[Path, str] = {}  # the locks this process holds: path -> what it wrote there


@contextlib.contextmanager
def run_lock(run_dir: Path) -> Iterator[None]:
    """Hold the lock of `run_dir` (created if missing; removed again if it stays empty); a block
    nested in one that holds it already holds it."""
    created = not run_dir.exists()
    run_dir.mkdir(parents=True, exist_ok=True)
    path = run_dir / LOCK
    key = path.resolve()
    if key in _held:
        yield
        return
    mine = f"{socket.gethostname()} {os.getpid()}"
    _acquire(path, mine)
    _held[key] = mine
    try:
        yield
    finally:
        del _held[key]
        _release(path, mine)
        if created:
            with contextlib.suppress(OSError):
                run_dir.rmdir()  # only if nothing was written: a refused start leaves no folder


def release_held() -> None:
    """Release every lock this process holds, for a process about to end at once (another
    thread may call it while the main thread is inside `run_lock`)."""
    for path, mine in dict(_held).items():
        _release(path, mine)


def _release(path: Path, mine: str) -> None:
    with contextlib.suppress(OSError):
        if path.read_text(encoding="utf-8").strip() == mine:
            path.unlink()


def _acquire(path: Path, mine: str) -> None:
    for _ in range(2):
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            owner = _live_owner(path)
            if owner is not None and owner.startswith("PID") and "host" not in owner:
                command = _command_of(int(owner.split()[1]))
                if command is not None and "secli" not in command:  # the PID was reused
                    raise UserError(
                        f"{path}: its process ({owner}) is alive but is not secli ({command[:80]});"
                        " the lock is probably left by a run that was killed: delete it if no"
                        " secli run is live in this directory"
                    ) from None
            if owner is not None:
                raise UserError(
                    f"{path.parent}: another secli process ({owner}) is training or scoring the"
                    " run in this directory; wait for it to finish or stop it (Ctrl-C or SIGTERM)"
                    " first"
                ) from None
            path.unlink(missing_ok=True)  # stale: the process that held it is gone
            continue
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(mine + "\n")
        return
    raise UserError(f"{path}: cannot take the run directory's lock; delete it if no run is live")


def _live_owner(path: Path) -> str | None:
    """Who holds the lock if it may still run ('PID p', and the host if not this one), else
    None: the lock is stale."""
    try:
        text = path.read_text(encoding="utf-8")
        age_s = time.time() - path.stat().st_mtime
    except OSError:
        return None
    try:
        host, pid = text.split()
        pid_number = int(pid)
    except ValueError:  # half-written: its writer is starting, or died between open and write
        return "a process that is starting" if age_s < 10 else None
    if host != socket.gethostname():
        return f"PID {pid} on host {host}; if it is gone, delete {path}"
    try:
        os.kill(pid_number, 0)
    except ProcessLookupError:
        return None
    except PermissionError:
        pass  # alive, owned by another user
    return f"PID {pid}"


def _command_of(pid: int) -> str | None:
    """The command line of process `pid` (Linux /proc), or None where it cannot be read."""
    try:
        raw = Path(f"/proc/{pid}/cmdline").read_bytes()
    except OSError:
        return None
    return raw.replace(b"\0", b" ").decode(errors="replace").strip() or None
