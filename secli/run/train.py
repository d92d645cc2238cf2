"""The `train` stage: a run's update loop, with checkpoints, resume and a clean stop.

Randomness: update k (0-based) uses `fold_in(PRNGKey(seed), k)` and the initial state is
`init(PRNGKey(seed))`, so a run is reproducible from its seed and a resumed run repeats exactly
what the uninterrupted run would have done.  Run directory layout: `secli.run.run_dir`.
"""

from __future__ import annotations

import contextlib
import json
import math
import shutil
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from rich.console import Console

from secli.config import PipelineConfig, config_to_dict, dump_yaml
from secli.errors import DiskError, DivergedError, UserError
from secli.results.jsonl import read_records
from secli.run import distributed
from secli.run.checkpoint import Checkpoints, finished_steps, is_step_folder
from secli.run.compiled import Compiled, compile_method, resolve_devices
from secli.run.failures import StopRequest, out_of_memory_named, stop_on_signal
from secli.run.files import write_whole
from secli.run.metrics_log import MetricsLog
from secli.run.progress import TrainProgress
from secli.run.run_dir import (
    CHECKPOINTS,
    CONFIG,
    DAMAGED,
    EVALS,
    METRICS,
    RESUMABLE_SECTIONS,
    RUN_OUTPUTS,
    TENSORBOARD,
    no_config,
    read_run_config,
)
from secli.run.run_lock import run_lock


class Interrupted(Exception):
    """Training was stopped by Ctrl-C (or SIGTERM) at `update`; `saved` tells whether its
    checkpoint was saved, `why_not` why it was not, `signal` which one ("SIGINT", "SIGTERM")."""

    def __init__(
        self, update: int, run_dir: Path, saved: bool, why_not: str = "", signal: str = "SIGINT"
    ) -> None:
        super().__init__(f"interrupted at update {update}")
        self.update, self.run_dir, self.saved, self.why_not = update, run_dir, saved, why_not
        self.signal = signal


class TrainResult(NamedTuple):
    """Where a `train` call left its run."""

    run_dir: Path
    update: int  # updates done
    updates: int  # train.updates
    trained: int  # updates done by this call (0: the run was already finished)
    wall_s: float  # training wall seconds of the whole run (see `train`)


def train(
    cfg: PipelineConfig,
    run_dir: str | Path,
    *,
    resume: bool = False,
    force: bool = False,
    console: Console | None = None,
) -> TrainResult:
    """Train `cfg.method` for `cfg.train.updates` updates in `run_dir`, or until the run has
    trained `cfg.train.minutes` (checked at log lines; then a checkpoint of that update).

    A fresh run refuses a directory that already holds one (a saved checkpoint, metrics or
    evaluations; a config.yaml alone, of a run that saved nothing, only if it is another
    pipeline's) unless `force`, which deletes only secli's files there (`RUN_OUTPUTS`) and
    refuses if checkpoints/ holds anything but step folders.  `resume` continues from the latest
    checkpoint that restores (newer damaged ones are then set aside) and refuses if none does;
    the pipeline may differ from the run's config.yaml only in `RESUMABLE_SECTIONS`.  Nothing on
    disk changes before the restore has succeeded, and nothing at all if the run is already
    trained that far; else config.yaml is rewritten with the new values.  Checkpoints: update 0,
    every `train.checkpoint_every`, the last, and on Ctrl-C or SIGTERM (then `Interrupted` is
    raised, also for one that came with the last update or its save, once that is whole).  From
    the start the first signal only requests a stop, honoured at a safe point (a stop before
    update 0 is saved leaves no config.yaml or checkpoints/ behind and raises
    KeyboardInterrupt; in the update loop, between two updates); a second one interrupts at
    once.  A non-finite metric or state stops training with a `DivergedError`; the bad state is
    not saved.  The run directory is locked while training (`secli.run.run_lock`): a second
    `train` on a live run is refused.

    metrics.jsonl gets a line every `train.log_every` updates and at the last: `update` (updates
    done), `wall_s`, every metric of that update as a float, and `updates_per_s` (since the
    previous line).  `wall_s` is wall-clock time in the update loop summed over the run's
    sessions: it includes compiling the first update of each session, logging and checkpoint
    saves, but not start-up (imports, init, restore); a session's time after its last
    checkpoint is lost with the session.  Only logging points and checkpoints wait for the device.

    Under `jax.distributed` (see `secli.run.distributed`) every process calls `train` alike; only
    process 0 writes config.yaml, metrics.jsonl and the console.
    """
    primary = distributed.is_primary()
    console = console if primary and console else Console(quiet=not primary)
    run_dir = Path(run_dir)
    if resume and force:
        raise UserError("--resume and --force exclude each other: continue the run or replace it")
    with contextlib.ExitStack() as held:
        stop = held.enter_context(stop_on_signal())  # from here a signal stops at a safe point
        held.enter_context(out_of_memory_named(cfg, writing=run_dir / CHECKPOINTS))
        devices = resolve_devices(cfg.train.devices, cfg.method.id)
        if primary:
            held.enter_context(run_lock(run_dir))  # one writer: refuse a live run's directory
        stop.check()
        try:
            result = _train(cfg, run_dir, devices, resume, force, console, stop)
        except OSError as e:
            if e.filename:  # the command line names it
                raise
            raise DiskError(  # a write without a name (metrics.jsonl, a checkpoint's file)
                f"{run_dir}: cannot write ({e.strerror or e}); free some disk space or fix its"
                " permissions, then continue with --resume"
            ) from None
        if stop.signal:  # it came with the last update or its save, which is whole by now
            raise Interrupted(result.update, run_dir, True, signal=stop.signal)
        return result


def _train(
    cfg: PipelineConfig,
    run_dir: Path,
    devices: list[Any],
    resume: bool,
    force: bool,
    console: Console,
    stop: StopRequest,
) -> TrainResult:
    primary = distributed.is_primary()
    _check_run_dir(cfg, run_dir, resume, force)
    distributed.barrier("secli-run-dir-checked")  # every process has read it before it changes
    compiled = compile_method(cfg, len(devices))
    stop.check()
    if resume:
        return _resume(cfg, run_dir, devices, compiled, console, stop)
    if primary:
        _claim_run_dir(cfg, run_dir, force)
    distributed.barrier("secli-run-dir-claimed")
    saved = False
    try:
        with Checkpoints(run_dir / CHECKPOINTS, keep=cfg.train.keep) as ckpt:
            base_key = jax.random.PRNGKey(cfg.seed)
            state = compiled.init(base_key)  # placed as a restored state is: one compiled update
            stop.check()
            ckpt.save(0, state, _meta(0, base_key, 0.0))
            ckpt.wait()
            saved = True  # from here the directory holds a run
            return _run(
                cfg, run_dir, devices, compiled, ckpt, state, base_key, 0, 0.0, console, stop
            )
    except KeyboardInterrupt:
        if primary and not saved:  # nothing trained: leave no half-claimed run directory
            _unclaim_run_dir(run_dir)
        raise


def _resume(
    cfg: PipelineConfig,
    run_dir: Path,
    devices: list[Any],
    compiled: Compiled,
    console: Console,
    stop: StopRequest,
) -> TrainResult:
    """Continue the run in `run_dir` from its newest checkpoint that restores; nothing on disk
    changes before that restore has succeeded, and nothing at all if the run is already done."""
    primary = distributed.is_primary()
    ckpt_dir = run_dir / CHECKPOINTS
    if not finished_steps(ckpt_dir):
        raise UserError(_nothing_to_resume(run_dir))
    with Checkpoints(ckpt_dir, keep=cfg.train.keep) as ckpt:
        abstract = jax.eval_shape(compiled.init, jax.random.PRNGKey(cfg.seed))
        good = ckpt.newest_good(abstract)
        if good is None:
            ckpt.set_aside_damaged(abstract, run_dir / DAMAGED)  # raises, moving nothing
        state, meta = ckpt.restore(abstract, good)
        start, wall = int(meta["update"]), float(meta["wall_s"])
        base_key = jnp.asarray(meta["key"], jnp.uint32)
        stop.check()
        minutes = cfg.train.minutes
        if start >= cfg.train.updates or distributed.agree(0 < minutes <= wall / 60):
            limit = (
                f"train.updates = {cfg.train.updates}"
                if start >= cfg.train.updates
                else f"train.minutes = {minutes}"
            )
            _say(console, f"{run_dir}: already trained to update {start} ({limit}); unchanged")
            return TrainResult(run_dir, start, cfg.train.updates, 0, wall)
        if primary:  # the restore succeeded: now the run directory may change
            for note in ckpt.set_aside_damaged(abstract, run_dir / DAMAGED):
                _say(console, f"warning: {note}")
            _write_config(run_dir, cfg)
            _truncate_metrics(run_dir / METRICS, start)
        distributed.barrier("secli-checkpoints-checked")
        ckpt.reload()
        return _run(
            cfg, run_dir, devices, compiled, ckpt, state, base_key, start, wall, console, stop
        )


def _nothing_to_resume(run_dir: Path) -> str:
    """Why `run_dir` has no checkpoint to resume from, and how to start over."""
    ckpt_dir, damaged, metrics = run_dir / CHECKPOINTS, run_dir / DAMAGED, run_dir / METRICS
    if ckpt_dir.exists() and not ckpt_dir.is_dir():
        found = f"{ckpt_dir} is a file, not a folder of checkpoints"
    elif not ckpt_dir.exists():
        found = f"{ckpt_dir} is missing"
    else:
        found = f"{ckpt_dir} holds no saved checkpoint"
    if damaged.is_dir() and any(damaged.iterdir()):
        found += f" ({damaged} holds the ones that did not restore)"
    if metrics.is_file() and metrics.stat().st_size > 0 or damaged.is_dir():
        advice = "start over with --force (deletes this run's files)"
    else:  # a run that never saved: a plain start accepts this directory
        advice = "start the run without --resume"
    if ckpt_dir.exists() and not ckpt_dir.is_dir():  # not secli's: --force does not delete it
        advice = f"move {ckpt_dir} away (--force does not delete a file there), then {advice}"
    return f"{run_dir}: nothing to resume: {found}; {advice}"


def _run(
    cfg: PipelineConfig,
    run_dir: Path,
    devices: list[Any],
    compiled: Compiled,
    ckpt: Checkpoints,
    state: Any,
    base_key: jax.Array,
    start: int,
    wall: float,
    console: Console,
    stop: StopRequest,
) -> TrainResult:
    """Train from `start` (its `state` restored or initial) and say where it ended."""
    total, minutes = cfg.train.updates, cfg.train.minutes
    names = ", ".join(str(d) for d in devices)
    _say(console, f"devices: {names}   |π| = {compiled.algo.num_params} parameters")
    budget = f" or {minutes:g} minutes of training" if minutes else ""
    _say(console, f"training {cfg.name}: updates {start} -> {total}{budget}   run dir: {run_dir}")
    done, wall = _loop(cfg, compiled, ckpt, state, base_key, start, wall, run_dir, console, stop)
    return TrainResult(run_dir, done, total, done - start, wall)


def _say(console: Console, line: str) -> None:
    """Print `line` as it is: no rich markup or highlighting, not wrapped (paths stay whole)."""
    console.print(line, markup=False, highlight=False, soft_wrap=True)


def _loop(
    cfg: PipelineConfig,
    compiled: Compiled,
    ckpt: Checkpoints,
    state: Any,
    base_key: jax.Array,
    start: int,
    wall0: float,
    run_dir: Path,
    console: Console,
    stop: StopRequest,
) -> tuple[int, float]:
    """The update loop from `start` to `train.updates` (or `train.minutes`), until `stop` is
    requested; returns (updates done, the run's wall seconds)."""
    total, log_every, every = cfg.train.updates, cfg.train.log_every, cfg.train.checkpoint_every
    budget_s = 60 * cfg.train.minutes if cfg.train.minutes else math.inf
    out_of_time = False
    t0 = time.perf_counter()
    last_done, last_t = start, t0
    carry = (state, start, {})  # replaced in ONE assignment, so Ctrl-C never splits it
    log = MetricsLog(
        run_dir, start, tensorboard=cfg.train.tensorboard, enabled=distributed.is_primary()
    )
    try:
        with TrainProgress(console, total, start) as progress, log:
            while carry[1] < total:
                if _stop_requested(stop, carry[1], log_every):
                    raise KeyboardInterrupt(stop.signal)  # saved below, as a Ctrl-C is
                carry = _advance(compiled.update_at, base_key, carry)
                state, done, metrics = carry
                if done % log_every == 0 or done == total:
                    values = {k: float(v) for k, v in jax.device_get(metrics).items()}
                    now = time.perf_counter()  # after the host sync: the update has finished
                    bad = [f"{k}={v}" for k, v in values.items() if not math.isfinite(v)]
                    if bad:
                        raise _diverged(done, ", ".join(bad), ckpt)
                    rate = (done - last_done) / max(now - last_t, 1e-9)
                    record = {"update": done, "wall_s": wall0 + now - t0, **values}
                    record["updates_per_s"] = rate
                    log.write(record)
                    progress.log(record)
                    last_done, last_t = done, now
                    if budget_s < math.inf:  # checked after the host sync: the device is done
                        out_of_time = distributed.agree(wall0 + now - t0 >= budget_s)
                if done % every == 0 or done == total or out_of_time:
                    if not bool(compiled.finite(state)):
                        raise _diverged(done, "state", ckpt)
                    ckpt.save(done, state, _meta(done, base_key, wall0 + time.perf_counter() - t0))
                if out_of_time:
                    break
    except KeyboardInterrupt as e:
        state, done, _ = carry
        name = stop.signal or (str(e.args[0]) if e.args else "SIGINT")
        try:
            ckpt.wait()  # a write in flight completes first
            if not bool(compiled.finite(state)):
                why = "state non-finite, NOT saved"
                raise Interrupted(done, run_dir, False, why, name) from None
            ckpt.save(done, state, _meta(done, base_key, wall0 + time.perf_counter() - t0))
            ckpt.wait()
        except KeyboardInterrupt:  # a second Ctrl-C while saving: what is on disk is unknown
            why = "interrupted again while saving it: resume continues from the newest good one"
            raise Interrupted(done, run_dir, False, why, name) from None
        raise Interrupted(done, run_dir, True, signal=name) from None
    return carry[1], wall0 + time.perf_counter() - t0


def _stop_requested(stop: StopRequest, done: int, log_every: int) -> bool:
    """Whether to stop before the next update: alone, as soon as a signal came; with several
    processes, at log points and as process 0 says, so all stop at the same update."""
    if jax.process_count() == 1:
        return stop.signal is not None
    return done % log_every == 0 and distributed.agree(stop.signal is not None)


def _advance(update_at: Callable, base_key: jax.Array, carry: tuple) -> tuple[Any, int, dict]:
    """One update: (state, done, metrics) -> (new state, done + 1, its metrics); no host sync."""
    state, done, _ = carry
    state, metrics = update_at(state, base_key, done)
    return state, done + 1, metrics


def _diverged(update: int, what: str, ckpt: Checkpoints) -> DivergedError:
    return DivergedError(
        f"training diverged at update {update}: non-finite {what}; the bad state was not saved;"
        f" last good checkpoint: update {ckpt.latest()} in {ckpt.directory}"
    )


def _meta(update: int, base_key: jax.Array, wall_s: float) -> dict[str, Any]:
    return {
        "update": update,
        "key": np.asarray(jax.random.key_data(base_key)).tolist(),
        "wall_s": wall_s,
    }


def _check_run_dir(cfg: PipelineConfig, run_dir: Path, resume: bool, force: bool) -> None:
    """`UserError` unless `cfg` may train in `run_dir`: resume a run of the same trajectory, or
    start one where none is (or `force`).  Reads only."""
    if resume:
        changed = _trajectory_changes(read_run_config(run_dir), cfg)
        if changed:
            raise UserError(
                f"{run_dir}: cannot resume: the pipeline differs from the run's {CONFIG} in"
                f" {', '.join(changed)}; only {', '.join(RESUMABLE_SECTIONS)} may change on resume"
                " (use --force to start over)"
            )
        return
    foreign = _not_written_by_secli(run_dir, force)
    if foreign:
        more = f" (and {len(foreign) - 1} more)" if len(foreign) > 1 else ""
        what = "--force deletes only what secli wrote for a run, and" if force else "but"
        raise UserError(
            f"{run_dir} is to hold this run's outputs, {what} {foreign[0]}{more} is not one of"
            " them; choose another --run-dir or move that away"
        )
    if force:
        found = [name for name in RUN_OUTPUTS if (run_dir / name).exists()]
        if found and not _is_secli_run(run_dir):
            raise UserError(
                f"{run_dir}: --force deletes only a secli run's files, and {', '.join(found)}"
                f" here {'is' if len(found) == 1 else 'are'} not one (no valid secli {CONFIG});"
                " choose another --run-dir or move them away"
            )
        return
    saved = finished_steps(run_dir / CHECKPOINTS)
    if saved and not (run_dir / CONFIG).is_file():
        raise no_config(run_dir)
    if saved or _nonempty(run_dir / METRICS) or (run_dir / EVALS).exists():
        raise UserError(
            f"{run_dir} already holds a run; pass --resume to continue it"
            " or --force to delete it and start over"
        )
    if (run_dir / CONFIG).exists():  # a run that saved nothing: the same pipeline may start it
        config = run_dir / CONFIG
        try:
            same = not _trajectory_changes(read_run_config(run_dir), cfg)
        except UserError:
            raise UserError(
                f"{config} is not a secli run's config; choose another --run-dir or move it away"
            ) from None
        if not same:
            raise UserError(
                f"{config} is another pipeline's config (its run saved no checkpoint); pass"
                " --force to replace it, or choose another --run-dir"
            )


def _not_written_by_secli(run_dir: Path, force: bool) -> list[str]:
    """What is in `run_dir`'s checkpoints/ (and damaged-checkpoints/) but not a step folder; with
    `force`, also what is in figures/, hier/ and tensorboard/ but not a file secli writes there."""
    found = []
    for name, ours in _OURS.items():
        folder = run_dir / name
        if not force and name not in (CHECKPOINTS, DAMAGED):
            continue
        if folder.exists() and not folder.is_dir():
            found.append(str(folder))
        elif folder.is_dir():
            found += sorted(str(p) for p in folder.iterdir() if not ours(p))
    return found


def _is_hier_output(path: Path) -> bool:
    """A `secli hier-policy` output folder: `hier/<task>/` with its summary, figure, policies."""
    return path.is_dir() and {p.name for p in path.iterdir()} <= {
        "summary.json",
        "curves.png",
        "policies",
    }


_OURS: dict[str, Callable[[Path], bool]] = {  # what secli writes in each folder of a run
    CHECKPOINTS: lambda p: p.is_dir() and is_step_folder(p.name),
    DAMAGED: lambda p: p.is_dir() and is_step_folder(p.name.split(".")[0]),  # `<update>.<n>`
    "figures": lambda p: p.is_file() and p.suffix == ".png",
    "hier": _is_hier_output,
    TENSORBOARD: lambda p: p.is_file() and p.name.startswith("events.out.tfevents"),
}


def _nonempty(path: Path) -> bool:
    return path.is_file() and path.stat().st_size > 0


def _is_secli_run(run_dir: Path) -> bool:
    """Whether `run_dir` holds a config.yaml that secli wrote (it loads as a pipeline)."""
    try:
        read_run_config(run_dir)
    except UserError:
        return False
    return True


def _claim_run_dir(cfg: PipelineConfig, run_dir: Path, force: bool) -> None:
    """Clear the run directory (`force`: secli's outputs only, checked by `_check_run_dir`;
    else the half-written folder of a killed first save); write the resolved config.yaml."""
    if force:
        for path in (run_dir / name for name in RUN_OUTPUTS):
            if path.is_dir():
                shutil.rmtree(path)
            elif path.exists():
                path.unlink()
    elif (run_dir / CHECKPOINTS).is_dir():
        for path in (run_dir / CHECKPOINTS).iterdir():  # no finished step: checked
            shutil.rmtree(path)
    run_dir.mkdir(parents=True, exist_ok=True)
    _write_config(run_dir, cfg)


def _write_config(run_dir: Path, cfg: PipelineConfig) -> None:
    """config.yaml, written whole: a process killed meanwhile leaves the earlier one or none."""
    write_whole(run_dir / CONFIG, lambda tmp: tmp.write_text(dump_yaml(cfg), encoding="utf-8"))


def _unclaim_run_dir(run_dir: Path) -> None:
    """Undo `_claim_run_dir` of a run stopped before it saved update 0 (best effort): no
    checkpoints/ and no config.yaml, so the directory is as a plain `secli train` accepts."""
    folder = run_dir / CHECKPOINTS
    with contextlib.suppress(OSError):
        if folder.is_dir():
            for path in folder.iterdir():
                if not path.name.isdigit():  # the unfinished write of update 0
                    shutil.rmtree(path)
            folder.rmdir()
        (run_dir / CONFIG).unlink()


def _trajectory_changes(old: PipelineConfig, new: PipelineConfig) -> list[str]:
    """Dotted keys outside `RESUMABLE_SECTIONS` whose values differ between two configs."""
    a, b = dict(_flatten(config_to_dict(old))), dict(_flatten(config_to_dict(new)))
    keys = sorted(k for k in a.keys() | b.keys() if k.split(".")[0] not in RESUMABLE_SECTIONS)
    return [k for k in keys if a.get(k) != b.get(k)]


def _flatten(data: dict[str, Any], prefix: str = "") -> Iterator[tuple[str, Any]]:
    for key, value in data.items():
        if isinstance(value, dict):
            yield from _flatten(value, f"{prefix}{key}.")
        else:
            yield f"{prefix}{key}", value


def _truncate_metrics(path: Path, upto: int) -> None:
    """Keep only the well-formed lines of updates <= `upto` (a kill leaves lines past a save)."""
    if not path.exists():
        return
    kept = [json.dumps(r) + "\n" for r in read_records(path) if r["update"] <= upto]
    write_whole(path, lambda tmp: tmp.write_text("".join(kept), encoding="utf-8"))
