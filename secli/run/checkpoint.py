"""Run checkpoints: an orbax `CheckpointManager` over `RUN_DIR/checkpoints/<update>/`.

Each checkpoint holds two items: `state`, the algorithm's state pytree (`StandardSave`), and
`meta`, JSON with at least `update` (updates done), `key` (the run's base PRNG key data, a list)
and `wall_s` (training wall seconds so far).  Kept: the latest `keep` checkpoints, plus update 0
(the untrained skillset) always.

    with Checkpoints(run_dir / "checkpoints", keep=3) as ckpt:
        ckpt.save(10, state, {"update": 10, "key": [0, 0], "wall_s": 1.5})
        state, meta = ckpt.restore(jax.eval_shape(algo.init, key))  # latest

Orbax writes asynchronously: leave the `with` block (or call `close()`) before the process exits,
or the last checkpoint may be lost.  Reading never writes into the directory.
"""

from __future__ import annotations

import inspect
import logging
import os
import re
import shutil
import sys
import threading
from pathlib import Path
from typing import Any

import orbax.checkpoint as ocp

from secli.errors import UserError

_ITEMS = ("state", "meta")
_STEP = re.compile(r"\d+(\.orbax-checkpoint-tmp(-\d+)?)?")  # a step folder, finished or not


def is_step_folder(name: str) -> bool:
    """Whether `name` (an entry of a checkpoints folder) is a step folder orbax writes: `<update>`
    or, while it is written (or after a kill), `<update>.orbax-checkpoint-tmp-<n>`."""
    return _STEP.fullmatch(name) is not None


def finished_steps(directory: Path) -> list[int]:
    """The updates of the finished step folders in `directory` (none if it is not a folder),
    ascending, from its listing alone: a save cut off by a kill leaves a temporary folder."""
    names = os.listdir(directory) if directory.is_dir() else []
    return sorted(int(name) for name in names if name.isdigit())


class CheckpointGone(UserError):
    """The checkpoint disappeared while it was read: a live run's retention (`train.keep`)."""


class Checkpoints:
    """Save, keep and restore the checkpoints of one run (one directory of step folders)."""

    def __init__(self, directory: str | Path, keep: int | None = None) -> None:
        """`keep=None` opens an existing directory to read; an int creates it to write."""
        self.directory = Path(directory).resolve()  # orbax needs an absolute path
        policies = ocp.checkpoint_managers
        preserve = (
            None
            if keep is None
            else policies.AnyPreservationPolicy([policies.LatestN(keep), policies.CustomSteps([0])])
        )
        options = ocp.CheckpointManagerOptions(
            create=keep is not None, preservation_policy=preserve
        )
        self._manager = ocp.CheckpointManager(self.directory, item_names=_ITEMS, options=options)

    def steps(self) -> list[int]:
        """The saved updates, ascending."""
        return sorted(self._manager.all_steps())

    def latest(self) -> int | None:
        """The latest saved update, or None if there is none."""
        return self._manager.latest_step()

    def save(self, update: int, state: Any, meta: dict[str, Any]) -> None:
        """Start saving `state` and `meta` as update `update` (a no-op if it is already saved)."""
        if update in self.steps():
            return
        args = ocp.args.Composite(state=ocp.args.StandardSave(state), meta=ocp.args.JsonSave(meta))
        if not self._manager.save(update, args=args, force=True):
            raise RuntimeError(f"orbax declined to save update {update} in {self.directory}")

    def restore(self, abstract_state: Any, update: int | None = None) -> tuple[Any, dict[str, Any]]:
        """Restore (state, meta) of `update` (default: the latest) shaped like `abstract_state`.

        `abstract_state` is a pytree of arrays or `jax.ShapeDtypeStruct`s, e.g.
        `jax.eval_shape(algo.init, key)`.  Raises `UserError` if there is no such checkpoint or it
        cannot be read.
        """
        steps = self.steps()
        if not steps:
            raise UserError(f"{self.directory}: no checkpoint; train the run first")
        update = steps[-1] if update is None else update
        if update not in steps:
            available = ", ".join(map(str, steps))
            raise UserError(
                f"{self.directory}: no checkpoint at update {update}; available: {available}"
            )
        args = ocp.args.Composite(
            state=ocp.args.StandardRestore(abstract_state), meta=ocp.args.JsonRestore()
        )
        _quiet_late_asyncio_noise()  # before: a failing read's callbacks may run during it
        try:
            restored = self._manager.restore(update, args=args)
        except Exception as e:  # orbax/tensorstore raise many types for a damaged checkpoint
            if not (self.directory / str(update)).exists():
                raise CheckpointGone(
                    f"{self.directory / str(update)}: deleted while it was read (a live run keeps"
                    " only its latest train.keep checkpoints); try again"
                ) from e
            raise UserError(
                f"{self.directory / str(update)}: cannot restore checkpoint"
                f" ({_problem(self.directory / str(update), e)})"
            ) from e
        return restored.state, dict(restored.meta)

    def set_aside_damaged(self, abstract_state: Any, set_aside: Path) -> list[str]:
        """Move every checkpoint newer than the newest one that restores into `set_aside`: kept
        for inspection, and out of orbax's way (a later save of its update would be skipped).
        Returns one line per checkpoint moved; `UserError` (moving nothing) if none restores."""
        good, failed = self._newest_good(abstract_state)
        if good is None:  # nothing moved: the run directory stays as it was
            found = "; ".join(str(e) for _, e in failed) or "none saved"
            raise UserError(
                f"{self.directory}: nothing to resume, no checkpoint can be restored ({found});"
                " start over with --force (deletes this run's files)"
            )
        notes = []
        for update, error in failed:
            set_aside.mkdir(parents=True, exist_ok=True)
            target = set_aside / str(update)
            if target.exists():
                target = set_aside / f"{update}.{len(list(set_aside.iterdir()))}"
            shutil.move(self.directory / str(update), target)
            notes.append(f"{error}; moved to {target}")
        self.reload()
        return notes

    def reload(self) -> None:
        """Re-read the saved updates from disk (another process may have changed them)."""
        self._manager.reload()

    def newest_good(self, abstract_state: Any) -> int | None:
        """The newest update whose checkpoint restores (reads only), or None."""
        return self._newest_good(abstract_state)[0]

    def _newest_good(self, abstract_state: Any) -> tuple[int | None, list[tuple[int, UserError]]]:
        """(the newest update that restores or None, the newer ones that do not, with why)."""
        failed = []
        for update in reversed(self.steps()):
            try:
                self.restore(abstract_state, update)
            except UserError as e:
                failed.append((update, e))
                continue
            return update, failed
        return None, failed

    def wait(self) -> None:
        """Block until every started save is on disk."""
        self._manager.wait_until_finished()

    def close(self) -> None:
        """Wait for pending saves and release the manager."""
        self._manager.close()

    def __enter__(self) -> Checkpoints:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _problem(step_dir: Path, error: Exception) -> str:
    """One line on why the checkpoint in `step_dir` did not restore."""
    if not (step_dir / "state" / "_METADATA").is_file():
        return "state/_METADATA is missing: the checkpoint is partial or damaged"
    problem = (str(error).strip().splitlines() or [""])[0].rstrip(":")[:200]
    if "structure" in problem:
        problem += " (saved by another version of the algorithm?)"
    return f"{type(error).__name__}: {problem}"


class _WithoutForeignThreads:
    """A stream that drops what threads Python did not start write to it: tensorstore's reads
    of a checkpoint that failed to restore finish after orbax closed its asyncio event loop, and
    their callbacks print 'RuntimeError: Event loop is closed' tracebacks from those threads."""

    def __init__(self, stream: Any) -> None:
        self._stream = stream

    def write(self, text: str) -> int:
        if threading.current_thread().name.startswith("Dummy-"):  # a thread of C++ code
            return len(text)
        return self._stream.write(text)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


class _WithoutOrbaxOrphans(logging.Filter):
    """Drops asyncio's "Task/Future exception was never retrieved" for orbax's (tensorstore's)
    reads of a checkpoint that failed to restore, logged when the orphan is collected."""

    def filter(self, record: logging.LogRecord) -> bool:
        text = record.getMessage()
        ours = "orbax" in text or "tensorstore" in text
        return not ("exception was never retrieved" in text and ours)


def _quiet_late_asyncio_noise() -> None:
    """Silence the late callbacks of the reads of a restore that fails (see
    `_WithoutForeignThreads`), the tasks and the coroutines it leaves behind."""
    if not isinstance(sys.stderr, _WithoutForeignThreads):
        sys.stderr = _WithoutForeignThreads(sys.stderr)
    asyncio_log = logging.getLogger("asyncio")
    if not any(isinstance(f, _WithoutOrbaxOrphans) for f in asyncio_log.filters):
        asyncio_log.addFilter(_WithoutOrbaxOrphans())
    previous = sys.unraisablehook
    if getattr(previous, "secli_quiet", False):
        return

    def hook(unraisable: Any) -> None:
        closed = "Event loop is closed" in str(unraisable.exc_value)
        if not (closed or inspect.iscoroutine(unraisable.object)):
            previous(unraisable)

    hook.secli_quiet = True  # type: ignore[attr-defined]
    sys.unraisablehook = hook
