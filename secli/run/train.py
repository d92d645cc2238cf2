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
from secli.errors import UserError
from secli.run import distributed
from secli.run.checkpoint import Checkpoints
from secli.run.compiled import Compiled, compile_method, resolve_devices
from secli.run.failures import (
    StopRequest,
    out_of_memory_named,
    stop_on_signal,
    terminate_as_interrupt,
)
from secli.run.jsonl import read_records
from secli.run.metrics_log import MetricsLog
from secli.run.progress import TrainProgress
from secli.run.run_dir import (
    CHECKPOINTS,
    CONFIG,
    DAMAGED,
    METRICS,
    RESUMABLE_SECTIONS,
    RUN_OUTPUTS,
    no_config,
    read_run_config,
)
from secli.run.run_lock import run_lock


class Interrupted(Exception):
    """Training was stopped by Ctrl-C (or SIGTERM) at `update`; `saved` tells whether its
    checkpoint was saved, and `why_not` why it was not."""

    def __init__(self, update: int, run_dir: Path, saved: bool, why_not: str = "") -> None:
        super().__init__(f"interrupted at update {update}")
        self.update, self.run_dir, self.saved, self.why_not = update, run_dir, saved, why_not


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

    A fresh run refuses a directory that already holds one unless `force` (which deletes only
    secli's files there: `RUN_OUTPUTS`).  `resume` continues from the latest checkpoint that
    restores (from update 0 if none was saved; newer damaged ones are set aside); the pipeline
    may differ from the run's config.yaml only in `RESUMABLE_SECTIONS`, and config.yaml is
    rewritten with the new values.  Checkpoints: update 0, every `train.checkpoint_every`, the
    last, and on Ctrl-C or SIGTERM (then `Interrupted` is raised): in the update loop the first
    signal stops training between two updates, a second one interrupts at once.  A non-finite
    metric or state stops training with a `UserError`; the bad state is not saved.  The run
    directory is locked while training (`secli.run.run_lock`): a second `train` on a live run is
    refused.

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
    devices = resolve_devices(cfg.train.devices, cfg.method.id)
    with contextlib.ExitStack() as held:
        held.enter_context(terminate_as_interrupt())
        held.enter_context(out_of_memory_named(cfg))
        if primary:
            held.enter_context(run_lock(run_dir))  # one writer: refuse a live run's directory
        return _train(cfg, run_dir, devices, resume, force, console)


def _train(
    cfg: PipelineConfig,
    run_dir: Path,
    devices: list[Any],
    resume: bool,
    force: bool,
    console: Console,
) -> TrainResult:
    primary = distributed.is_primary()
    _check_run_dir(cfg, run_dir, resume, force)
    distributed.barrier("secli-run-dir-checked")  # every process has read it before it changes
    if primary:
        _claim_run_dir(cfg, run_dir, force)
    distributed.barrier("secli-run-dir-claimed")
    compiled = compile_method(cfg, len(devices))
    total = cfg.train.updates
    with Checkpoints(run_dir / CHECKPOINTS, keep=cfg.train.keep) as ckpt:
        if ckpt.latest() is None:
            base_key = jax.random.PRNGKey(cfg.seed)
            state = compiled.init(base_key)  # placed as a restored state is: one compiled update
            start, wall = 0, 0.0
            ckpt.save(0, state, _meta(0, base_key, 0.0))
        else:
            abstract = jax.eval_shape(compiled.init, jax.random.PRNGKey(cfg.seed))
            if primary:
                for note in ckpt.set_aside_damaged(abstract, run_dir / DAMAGED):
                    _say(console, f"warning: {note}")
            distributed.barrier("secli-checkpoints-checked")
            ckpt.reload()
            state, meta = ckpt.restore(abstract)
            start, wall = int(meta["update"]), float(meta["wall_s"])
            base_key = jnp.asarray(meta["key"], jnp.uint32)
        if primary:
            _truncate_metrics(run_dir / METRICS, start)
        minutes = cfg.train.minutes
        if start >= total or distributed.agree(0 < minutes <= wall / 60):
            limit = f"train.updates = {total}" if start >= total else f"train.minutes = {minutes}"
            _say(console, f"{run_dir}: already trained to update {start} ({limit})")
            return TrainResult(run_dir, start, total, 0, wall)
        names = ", ".join(str(d) for d in devices)
        _say(console, f"devices: {names}   |π| = {compiled.algo.num_params} parameters")
        budget = f" or {minutes:g} minutes of training" if minutes else ""
        _say(
            console, f"training {cfg.name}: updates {start} -> {total}{budget}   run dir: {run_dir}"
        )
        with stop_on_signal() as stop:  # from here a signal stops training between updates
            done, wall = _loop(
                cfg, compiled, ckpt, state, base_key, start, wall, run_dir, console, stop
            )
        if stop.signal:  # it came with the last update: the run is whole, but what follows stops
            raise Interrupted(done, run_dir, True)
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
    except KeyboardInterrupt:
        state, done, _ = carry
        try:
            ckpt.wait()  # a write in flight completes first
            if not bool(compiled.finite(state)):
                raise Interrupted(done, run_dir, False, "state non-finite, NOT saved") from None
            ckpt.save(done, state, _meta(done, base_key, wall0 + time.perf_counter() - t0))
            ckpt.wait()
        except KeyboardInterrupt:  # a second Ctrl-C while saving: what is on disk is unknown
            why = "interrupted again while saving it: resume continues from the newest good one"
            raise Interrupted(done, run_dir, False, why) from None
        raise Interrupted(done, run_dir, True) from None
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


def _diverged(update: int, what: str, ckpt: Checkpoints) -> UserError:
    return UserError(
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
        saved = read_run_config(run_dir)
        changed = _trajectory_changes(saved, cfg)
        if changed:
            raise UserError(
                f"{run_dir}: cannot resume: the pipeline differs from the run's {CONFIG} in"
                f" {', '.join(changed)}; only {', '.join(RESUMABLE_SECTIONS)} may change on resume"
                " (use --force to start over)"
            )
    elif not force and (run_dir / CHECKPOINTS).is_dir() and not (run_dir / CONFIG).is_file():
        raise no_config(run_dir)
    elif not force and any((run_dir / name).exists() for name in (CONFIG, METRICS, CHECKPOINTS)):
        raise UserError(
            f"{run_dir} already holds a run; pass --resume to continue it"
            " or --force to delete it and start over"
        )
    elif force:
        found = [name for name in RUN_OUTPUTS if (run_dir / name).exists()]
        if found and not _is_secli_run(run_dir):
            raise UserError(
                f"{run_dir}: --force deletes only a secli run's files, and {', '.join(found)}"
                f" here {'is' if len(found) == 1 else 'are'} not one (no valid secli {CONFIG});"
                " choose another --run-dir or move them away"
            )


def _is_secli_run(run_dir: Path) -> bool:
    """Whether `run_dir` holds a config.yaml that secli wrote (it loads as a pipeline)."""
    try:
        read_run_config(run_dir)
    except UserError:
        return False
    return True


def _claim_run_dir(cfg: PipelineConfig, run_dir: Path, force: bool) -> None:
    """Clear the run directory (`force`: secli's outputs only, checked by `_check_run_dir`);
    write the resolved config.yaml."""
    if force:
        for path in (run_dir / name for name in RUN_OUTPUTS):
            if path.is_dir():
                shutil.rmtree(path)
            elif path.exists():
                path.unlink()
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / CONFIG).write_text(dump_yaml(cfg), encoding="utf-8")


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
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text("".join(kept), encoding="utf-8")
    tmp.replace(path)
