"""Pipeline stages as functions of (config, run directory): `train`, `evaluate_run`.

`secli.pipeline` runs a pipeline's stages in order; it alone imports every stage.

The stages own all I/O; the JAX core (envs, algos, evaluate) does none.  A run directory holds:

    config.yaml     the resolved config (`secli.config.dump_yaml`); `secli eval` needs nothing else
    metrics.jsonl   one JSON line per logged training update (see `train`)
    checkpoints/    orbax checkpoints, one folder per saved update (see `secli.checkpoint`)
    eval.jsonl      one JSON line per evaluation (see `evaluate_run`)
    damaged-checkpoints/   checkpoints that did not restore on --resume, set aside (rarely)
    .secli.lock     while `train` runs: the host and PID that own the directory (`secli.run_lock`)

Randomness: update k (0-based) uses `fold_in(PRNGKey(seed), k)` and the initial state is
`init(PRNGKey(seed))`, so a run is reproducible from its seed and a resumed run repeats exactly
what the uninterrupted run would have done.
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime
import functools
import json
import math
import shutil
import signal
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from rich.console import Console

from secli import distributed
from secli.checkpoint import Checkpoints
from secli.config import PipelineConfig, config_to_dict, dump_yaml, load_pipeline
from secli.errors import UserError
from secli.evaluate import (
    NO_INFORMATION_PER_DIM,
    EvalSettings,
    evaluate,
    posterior_image,
    sample_skillset,
)
from secli.jsonl import read_records
from secli.progress import TrainProgress
from secli.run_lock import run_lock

CONFIG, METRICS, EVALS, CHECKPOINTS = "config.yaml", "metrics.jsonl", "eval.jsonl", "checkpoints"
# Everything a run's stages write into its directory by default: what --force replaces.
DAMAGED = "damaged-checkpoints"  # checkpoints that did not restore on --resume, set aside
RUN_OUTPUTS = (CONFIG, METRICS, CHECKPOINTS, EVALS, DAMAGED, "figures", "hier")
RESUMABLE_SECTIONS = ("train", "eval", "visualize", "hier_policy", "stages")
"""Config sections that do not change the training trajectory: they may change on --resume."""


class Interrupted(Exception):
    """Training was stopped by Ctrl-C at `update`; `saved` tells whether a checkpoint was saved."""

    def __init__(self, update: int, run_dir: Path, saved: bool) -> None:
        super().__init__(f"interrupted at update {update}")
        self.update, self.run_dir, self.saved = update, run_dir, saved


class TrainResult(NamedTuple):
    """Where a `train` call left its run."""

    run_dir: Path
    update: int  # updates done
    updates: int  # train.updates
    trained: int  # updates done by this call (0: the run was already finished)
    wall_s: float  # training wall seconds of the whole run (see `train`)


class _Core(NamedTuple):
    """The algorithm for one (env, method) config and its jitted functions."""

    env: Any
    env_params: Any
    algo: Any
    init: Callable[[jax.Array], Any]
    step: Callable[[Any, jax.Array, int], tuple[Any, dict[str, jax.Array]]]
    finite: Callable[[Any], jax.Array]
    placement: Any  # where the state lives: a Sharding, one device or replicated over the mesh


def resolve_devices(setting: int | str, method_id: str) -> list[Any]:
    """The devices `train.devices` names (`auto`: all, of every process; N: the first N);
    `UserError` if too many, if a multi-host run would leave a host idle, or if the method cannot
    shard."""
    from secli.algos import SHARDED

    available = jax.devices()
    count = len(available) if setting == "auto" else setting
    if count > len(available):
        raise UserError(
            f"train.devices: {count} requested, {len(available)} available"
            f" ({available[0].platform}); use auto or at most {len(available)}"
        )
    if jax.process_count() > 1 and count != len(available):
        raise UserError(
            f"train.devices: {count}; a run of {jax.process_count()} processes uses all"
            f" {len(available)} devices of all of them: set train.devices=auto"
        )
    if count > 1 and method_id not in SHARDED:
        raise UserError(
            f"train.devices: {method_id} runs on one device; only {', '.join(SHARDED)} shards"
            " its work (set train.devices=1)"
        )
    return available[:count]


@functools.lru_cache(maxsize=4)
def build_core(env_cfg: Any, method_cfg: Any, devices: int = 1) -> _Core:
    """Build (once per process and config: compiled code is reused by later stages) the core,
    its per-coordinate work sharded over the first `devices` devices."""
    from jax.sharding import NamedSharding, PartitionSpec, SingleDeviceSharding

    from secli.algos import make_algorithm

    env = env_cfg.make()
    mesh = (
        jax.make_mesh((devices,), ("p",), devices=jax.devices()[:devices]) if devices > 1 else None
    )
    algo = make_algorithm(env, env.default_params, method_cfg, mesh)
    placement = (
        NamedSharding(mesh, PartitionSpec()) if mesh else SingleDeviceSharding(jax.devices()[0])
    )

    def step(state: Any, base_key: jax.Array, update: jax.Array) -> tuple[Any, dict]:
        return algo.update(state, jax.random.fold_in(base_key, update))

    def finite(tree: Any) -> jax.Array:
        leaves = jax.tree.leaves(tree)
        checks = [jnp.all(jnp.isfinite(x)) for x in leaves if jnp.issubdtype(x.dtype, jnp.inexact)]
        return jnp.all(jnp.stack(checks)) if checks else jnp.array(True)

    return _Core(
        env,
        env.default_params,
        algo,
        jax.jit(algo.init, out_shardings=placement),
        jax.jit(step),
        jax.jit(finite),
        placement,
    )


def default_run_dir(cfg: PipelineConfig) -> Path:
    """`checkpoints/<name>`, relative to the working directory."""
    return Path("checkpoints") / cfg.name


def read_run_config(run_dir: Path) -> PipelineConfig:
    """The config a run was trained with (its config.yaml), validated against today's schema."""
    if not (run_dir / CONFIG).is_file():
        raise _no_config(run_dir)
    return load_pipeline(run_dir / CONFIG)


def _no_config(run_dir: Path) -> UserError:
    if (run_dir / CHECKPOINTS).is_dir():  # a run whose config.yaml was deleted: never --force
        return UserError(
            f"{run_dir}: its {CONFIG} is missing, so its {CHECKPOINTS}/ cannot be read; put back"
            f" the config it was trained with (`secli validate PIPELINE [--set ...] --print >"
            f" {run_dir / CONFIG}`) and try again"
        )
    return UserError(f"{run_dir}: not a run directory (no {CONFIG})")


# ------------------------------------------------------------------------------------------ train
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
    last, and on Ctrl-C or SIGTERM (then `Interrupted` is raised).  A non-finite metric or state
    stops training with a `UserError`; the bad state is not saved.  The run directory is locked
    while training (`secli.run_lock`): a second `train` on a live run is refused.

    metrics.jsonl gets a line every `train.log_every` updates and at the last: `update` (updates
    done), `wall_s`, every metric of that update as a float, and `updates_per_s` (since the
    previous line).  `wall_s` is wall-clock time in the update loop summed over the run's
    sessions: it includes compiling the first update of each session, logging and checkpoint
    saves, but not start-up (imports, init, restore); a session's time after its last
    checkpoint is lost with the session.  Only logging points and checkpoints wait for the device.

    Under `jax.distributed` (see `secli.distributed`) every process calls `train` alike; only
    process 0 writes config.yaml, metrics.jsonl and the console.
    """
    primary = distributed.is_primary()
    console = console if primary and console else Console(quiet=not primary)
    run_dir = Path(run_dir)
    if resume and force:
        raise UserError("--resume and --force exclude each other: continue the run or replace it")
    devices = resolve_devices(cfg.train.devices, cfg.method.id)
    with contextlib.ExitStack() as held:
        held.enter_context(_terminate_as_interrupt())
        held.enter_context(_out_of_memory_named(cfg))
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
    core = build_core(cfg.env, cfg.method, len(devices))
    total = cfg.train.updates
    with Checkpoints(run_dir / CHECKPOINTS, keep=cfg.train.keep) as ckpt:
        if ckpt.latest() is None:
            base_key = jax.random.PRNGKey(cfg.seed)
            state = core.init(base_key)  # placed as a restored state is: one compiled update
            start, wall = 0, 0.0
            ckpt.save(0, state, _meta(0, base_key, 0.0))
        else:
            abstract = jax.eval_shape(core.init, jax.random.PRNGKey(cfg.seed))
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
        _say(console, f"devices: {names}   |π| = {core.algo.num_params} parameters")
        budget = f" or {minutes:g} minutes of training" if minutes else ""
        _say(
            console, f"training {cfg.name}: updates {start} -> {total}{budget}   run dir: {run_dir}"
        )
        done, wall = _loop(cfg, core, ckpt, state, base_key, start, wall, run_dir, console)
    return TrainResult(run_dir, done, total, done - start, wall)


def _say(console: Console, line: str) -> None:
    """Print `line` as it is: no rich markup or highlighting, not wrapped (paths stay whole)."""
    console.print(line, markup=False, highlight=False, soft_wrap=True)


def _loop(
    cfg: PipelineConfig,
    core: _Core,
    ckpt: Checkpoints,
    state: Any,
    base_key: jax.Array,
    start: int,
    wall0: float,
    run_dir: Path,
    console: Console,
) -> tuple[int, float]:
    """The update loop from `start` to `train.updates` (or `train.minutes`); returns (updates
    done, the run's wall seconds)."""
    total, log_every, every = cfg.train.updates, cfg.train.log_every, cfg.train.checkpoint_every
    budget_s = 60 * cfg.train.minutes if cfg.train.minutes else math.inf
    out_of_time = False
    t0 = time.perf_counter()
    last_done, last_t = start, t0
    carry = (state, start, {})  # replaced in ONE assignment, so Ctrl-C never splits it
    metrics_file = (
        (run_dir / METRICS).open("a") if distributed.is_primary() else contextlib.nullcontext()
    )
    try:
        with TrainProgress(console, total, start) as progress, metrics_file as out:
            while carry[1] < total:
                carry = _advance(core.step, base_key, carry)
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
                    if out is not None:
                        out.write(json.dumps(record) + "\n")
                        out.flush()
                    progress.log(record)
                    last_done, last_t = done, now
                    if budget_s < math.inf:  # checked after the host sync: the device is done
                        out_of_time = distributed.agree(wall0 + now - t0 >= budget_s)
                if done % every == 0 or done == total or out_of_time:
                    if not bool(core.finite(state)):
                        raise _diverged(done, "state", ckpt)
                    ckpt.save(done, state, _meta(done, base_key, wall0 + time.perf_counter() - t0))
                if out_of_time:
                    break
    except KeyboardInterrupt:
        state, done, _ = carry
        ckpt.wait()
        saved = bool(core.finite(state))
        if saved:
            ckpt.save(done, state, _meta(done, base_key, wall0 + time.perf_counter() - t0))
            ckpt.wait()
        raise Interrupted(done, run_dir, saved) from None
    return carry[1], wall0 + time.perf_counter() - t0


@contextlib.contextmanager
def _terminate_as_interrupt() -> Iterator[None]:
    """SIGTERM (what schedulers and `kill` send) raises KeyboardInterrupt, so it saves and exits
    like Ctrl-C; only the main thread can handle signals, elsewhere this does nothing."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt(signal.Signals(signum).name)

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextlib.contextmanager
def _out_of_memory_named(cfg: PipelineConfig, *extra: str) -> Iterator[None]:
    """An out-of-memory error becomes one line naming the config's sizes (network widths, batch,
    sample counts) and `extra` ones; a full disk, which tensorstore reports alike, says so."""
    try:
        yield
    except Exception as e:
        first = (str(e).strip().splitlines() or [""])[0][:160]
        if not (isinstance(e, MemoryError) or first.startswith("RESOURCE_EXHAUSTED")):
            raise
        if "writing" in first.lower():  # tensorstore reports a full disk as RESOURCE_EXHAUSTED
            raise UserError(
                f"cannot write ({first}): free some disk space, then continue with --resume"
            ) from None
        sizes = [
            f"method.{f.name}={_plain(getattr(cfg.method, f.name))}"
            for f in dataclasses.fields(cfg.method)
            if any(word in f.name for word in ("hidden", "batch", "samples", "maps"))
        ]
        raise UserError(
            f"out of memory ({first or type(e).__name__}) with {', '.join([*sizes, *extra])}:"
            " make them smaller"
        ) from None


def _plain(value: Any) -> str:
    return f"[{', '.join(map(str, value))}]" if isinstance(value, tuple | list) else str(value)


def _advance(step: Callable, base_key: jax.Array, carry: tuple) -> tuple[Any, int, dict]:
    """One update: (state, done, metrics) -> (new state, done + 1, its metrics); no host sync."""
    state, done, _ = carry
    state, metrics = step(state, base_key, done)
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
        raise _no_config(run_dir)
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


# ------------------------------------------------------------------------------------------- eval
def eval_settings(cfg: PipelineConfig, env: Any, samples: int, repeats: int) -> EvalSettings:
    """The protocol settings of a run: its `eval` section with `samples` and `repeats`."""
    image = posterior_image(env, cfg.eval.posterior_net, cfg.eval.keypoint_maps)
    return EvalSettings(samples=samples, repeats=repeats, image=image)


def evaluate_run(
    target: str | Path,
    *,
    step: int | None = None,
    samples: int | None = None,
    repeats: int | None = None,
    seed: int = 0,
    export: str | Path | None = None,
    rep_skills: int = 64,
    rep_rollouts: int = 32,
    show: Callable[[dict[str, Any]], None] = lambda record: None,
) -> dict[str, Any]:
    """Evaluate a checkpoint by the §4 protocol; returns the result record (see `secli eval`).

    `target` is a run directory (its latest checkpoint, or `step`) or a checkpoint folder
    `RUN/checkpoints/<update>`.  `samples`/`repeats` default to the run's `eval` section.  The
    record goes to `show` first, then is appended to `RUN/eval.jsonl` (the only write into the
    run directory), so a write that fails loses no result; `export` writes an .npz of rollouts
    (keys: see `secli eval --help`).
    """
    sk = load_skillset(target, step)
    cfg, run_dir, step, core, hp = sk.cfg, sk.run_dir, sk.update, sk.core, sk.cfg.method
    samples = cfg.eval.samples if samples is None else samples
    repeats = cfg.eval.repeats if repeats is None else repeats
    phi, policy_mean = sk.phi, sk.policy_mean
    ckpt_dir = run_dir / CHECKPOINTS
    k_eval, k_export = jax.random.split(jax.random.PRNGKey(seed))
    settings = eval_settings(cfg, core.env, samples, repeats)
    with _out_of_memory_named(cfg, f"eval.samples={samples}"):
        result = evaluate(
            k_eval, core.env, core.env_params, policy_mean, phi, hp.sigma0, hp.skill_dim, settings
        )
    bound = [r for r in read_records(run_dir / METRICS) if r["update"] <= step and "mi_train" in r]
    record = {
        "name": cfg.name,
        "env": cfg.env.id,
        "method": cfg.method.id,
        "update": step,
        "mi_nats": result.mi_nats,
        "mi_stderr": result.mi_stderr,
        "mi_underlying_nats": result.mi_underlying_nats,
        "mi_underlying_stderr": result.mi_underlying_stderr,
        "posterior_net": "mlp" if settings.image is None else "keypoint",
        "per_repeat": result.per_repeat,
        "skills_approx": math.exp(result.mi_nats),
        "phi": result.phi,
        "skill_dim": hp.skill_dim,
        "h_z_nats": result.h_z_nats,
        "train_bound_nats": bound[-1]["mi_train"] if bound else None,
        "train_bound_update": bound[-1]["update"] if bound else None,
        "no_information_nats": NO_INFORMATION_PER_DIM * hp.skill_dim,
        "samples": samples,
        "repeats": repeats,
        "seed": seed,
        "checkpoint": str(ckpt_dir / str(step)),
        "export": None,
        "time": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
    }
    if export is not None:
        draw = functools.partial(
            sample_skillset,
            env=core.env,
            env_params=core.env_params,
            policy_mean=policy_mean,
            phi=phi,
            sigma0=hp.sigma0,
            skill_dim=hp.skill_dim,
        )
        record["export"] = str(
            _export(Path(export), draw, k_export, samples, rep_skills, rep_rollouts, record)
        )
    show(record)
    with (run_dir / EVALS).open("a", encoding="utf-8") as out:
        out.write(json.dumps(record) + "\n")
    return record


class Skillset(NamedTuple):
    """The greedy skillset of one checkpoint, ready to roll out (see `load_skillset`)."""

    cfg: PipelineConfig
    run_dir: Path
    update: int
    core: _Core
    state: Any
    phi: jax.Array  # scalar
    pi: jax.Array  # [|π|]
    policy_mean: Callable[[jax.Array, jax.Array], jax.Array]  # (obs [..., o], z [N, d]) -> actions


def load_skillset(target: str | Path, step: int | None = None) -> Skillset:
    """Restore the greedy skillset of a run directory (its latest checkpoint, or `step`) or of a
    checkpoint folder `RUN/checkpoints/<update>`; `UserError` when there is none to restore."""
    run_dir, step = _locate(Path(target), step)
    cfg = read_run_config(run_dir)
    ckpt_dir = run_dir / CHECKPOINTS
    if not ckpt_dir.is_dir():
        raise UserError(f"{run_dir}: no checkpoint ({ckpt_dir} is missing); train the run first")
    core = build_core(cfg.env, cfg.method)
    abstract = jax.eval_shape(core.init, jax.random.PRNGKey(cfg.seed))
    with Checkpoints(ckpt_dir) as ckpt:
        step = ckpt.latest() if step is None else step
        try:
            state, _ = ckpt.restore(abstract, step)
        except UserError as e:
            good = ckpt.newest_good(abstract)
            advice = (
                "no checkpoint of this run restores"
                if good is None
                else (f"the newest checkpoint that restores is update {good}: pass --step {good}")
            )
            raise UserError(f"{e}; {advice}") from None
    algo = core.algo
    phi, pi = algo.greedy(state)

    def policy_mean(obs: jax.Array, z: jax.Array) -> jax.Array:
        return algo.policy_mean(pi, state.norm, obs, z[None])

    return Skillset(cfg, run_dir, int(step), core, state, phi, pi, policy_mean)


def _locate(target: Path, step: int | None) -> tuple[Path, int | None]:
    """(run directory, step) of an eval target: a run directory or `RUN/checkpoints/<update>`."""
    if not target.exists():
        raise UserError(f"{target}: no such directory")
    if (target / CONFIG).is_file():
        return target, step
    run_dir = target.parent.parent
    if target.parent.name == CHECKPOINTS and target.name.isdigit() and (run_dir / CONFIG).is_file():
        if step is not None and step != int(target.name):
            raise UserError(f"{target} is the checkpoint of update {target.name}, not {step}")
        return run_dir, int(target.name)
    raise UserError(
        f"{target}: neither a run directory (no {CONFIG}) nor a checkpoint folder"
        f" RUN/{CHECKPOINTS}/<update>"
    )


def _export(
    path: Path,
    draw: Callable[..., Any],
    key: jax.Array,
    samples: int,
    rep_skills: int,
    rep_rollouts: int,
    record: dict[str, Any],
) -> Path:
    """Write i.i.d. rollouts and repeated rollouts of a few skills to an .npz; returns its path."""
    if path.suffix != ".npz":
        path = path.with_name(path.name + ".npz")
    if not path.parent.is_dir():
        raise UserError(f"--export-samples {path}: no such directory {path.parent}")
    k_iid, k_u, k_rep = jax.random.split(key, 3)
    iid = draw(k_iid, num=samples)
    d = iid.z.shape[1]
    u = jax.random.uniform(k_u, (rep_skills, d), jnp.float32, -1.0, 1.0)
    rep = draw(k_rep, num=rep_skills * rep_rollouts, u=jnp.repeat(u, rep_rollouts, axis=0))
    np.savez(
        path,
        z=np.asarray(iid.z),
        obs_n=np.asarray(iid.obs_n),
        state_n=np.asarray(iid.state_n),
        rep_z=np.asarray(rep.z[::rep_rollouts]),
        rep_state_n=np.asarray(rep.state_n).reshape(rep_skills, rep_rollouts, -1),
        phi=np.float32(record["phi"]),
        mi_nats=np.float32(record["mi_nats"]),
    )
    return path
