"""The `eval` stage: score a checkpoint's skillset by the §4 protocol (`secli.core.evaluate`)."""

from __future__ import annotations

import contextlib
import datetime
import functools
import json
import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from secli.config import PipelineConfig
from secli.config.fields import check_product
from secli.core.evaluate import (
    NO_INFORMATION_PER_DIM,
    EvalSettings,
    evaluate,
    posterior_image,
)
from secli.core.skillset import sample_skillset
from secli.errors import DiskError, UserError
from secli.results.jsonl import read_records
from secli.run.failures import out_of_memory_named
from secli.run.files import write_whole
from secli.run.run_dir import CHECKPOINTS, EVALS, METRICS, load_skillset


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
    record goes to `show` first, before any write.  Then `export`'s .npz of rollouts (keys: see
    `secli eval --help`; `export` is FILE[.npz] or an existing folder, which gets
    `<name>_update<N>.npz`) is written whole or not at all, and the record is appended to
    `RUN/eval.jsonl` (the only write into the run directory; `"export": null` if the .npz
    failed).  The export's destination is checked before the evaluation starts.
    """
    destination = None if export is None else _export_destination(Path(export))
    if export is not None:
        check_product("--rep-skills", rep_skills, "--rep-rollouts", rep_rollouts)
    sk = load_skillset(target, step)
    cfg, run_dir, step, compiled, hp = sk.cfg, sk.run_dir, sk.update, sk.compiled, sk.cfg.method
    samples = cfg.eval.samples if samples is None else samples
    repeats = cfg.eval.repeats if repeats is None else repeats
    ckpt_dir = run_dir / CHECKPOINTS
    k_eval, k_export = jax.random.split(jax.random.PRNGKey(seed))
    settings = eval_settings(cfg, compiled.env, samples, repeats)
    with out_of_memory_named(cfg, f"eval.samples={samples}"):
        result = evaluate(k_eval, sk.skillset, settings)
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
    path = None
    if destination is not None:
        named = destination / f"{cfg.name}_update{step}.npz"
        path = named if destination.is_dir() else destination
        record["export"] = str(path)
    show(record)
    failed = None
    if path is not None:
        draw = functools.partial(sample_skillset, skillset=sk.skillset)
        try:
            _export(path, draw, k_export, samples, rep_skills, rep_rollouts, record)
        except OSError as e:
            record["export"], failed = None, f"{path}: cannot write the samples ({e.strerror or e})"
    _append(run_dir / EVALS, record)
    if failed:
        raise DiskError(
            f"{failed}; the result above is recorded in {run_dir / EVALS}, without them"
        )
    return record


def _export_destination(export: Path) -> Path:
    """Where `--export-samples` writes: an existing folder, or FILE.npz in one that exists and
    is writable (".npz" added if missing); `UserError` before any evaluation otherwise."""
    if export.is_dir():
        folder, path = export, export
    else:
        path = export if export.suffix == ".npz" else export.with_name(export.name + ".npz")
        folder = path.parent
        if not folder.is_dir():
            raise UserError(f"--export-samples {export}: no such directory {folder}")
        if path.is_dir():
            raise UserError(f"--export-samples {export}: {path} is a directory")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise DiskError(f"--export-samples {export}: {folder} is not writable")
    return path


def _append(path: Path, record: dict[str, Any]) -> None:
    """Append `record` as one JSON line to `path`; a failed write names the file and leaves it
    as it was (a file it created is removed, a partial line cut off)."""
    existed = os.path.lexists(path)
    size = path.stat().st_size if path.is_file() else None
    try:
        with path.open("a", encoding="utf-8") as out:
            out.write(json.dumps(record) + "\n")
    except OSError as e:  # raised by the write, or by close() flushing it
        with contextlib.suppress(OSError):
            if not existed:
                path.unlink(missing_ok=True)
            elif size is not None:
                os.truncate(path, size)
        why = e.strerror or e
        raise DiskError(
            f"{path}: cannot append the result ({why}); it is printed above; free some disk"
            " space or fix the folder's permissions"
        ) from None


def _export(
    path: Path,
    draw: Callable[..., Any],
    key: jax.Array,
    samples: int,
    rep_skills: int,
    rep_rollouts: int,
    record: dict[str, Any],
) -> None:
    """Write i.i.d. rollouts and repeated rollouts of a few skills to the .npz `path`, through a
    temporary file beside it: a failed write leaves no file."""
    k_iid, k_u, k_rep = jax.random.split(key, 3)
    iid = draw(k_iid, num=samples)
    d = iid.z.shape[1]
    u = jax.random.uniform(k_u, (rep_skills, d), jnp.float32, -1.0, 1.0)
    rep = draw(k_rep, num=rep_skills * rep_rollouts, u=jnp.repeat(u, rep_rollouts, axis=0))
    arrays = {
        "z": np.asarray(iid.z),
        "obs_n": np.asarray(iid.obs_n),
        "state_n": np.asarray(iid.state_n),
        "rep_z": np.asarray(rep.z[::rep_rollouts]),
        "rep_state_n": np.asarray(rep.state_n).reshape(rep_skills, rep_rollouts, -1),
        "phi": np.float32(record["phi"]),
        "mi_nats": np.float32(record["mi_nats"]),
    }

    def write(tmp: Path) -> None:
        with tmp.open("wb") as out:
            np.savez(out, **arrays)

    write_whole(path, write)
