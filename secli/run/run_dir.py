"""A run directory's layout, and reading a run back: its config and its skillsets.

config.yaml     the resolved config (`secli.config.dump_yaml`); `secli eval` needs only it
metrics.jsonl   one JSON line per logged training update (see `secli.run.train`)
checkpoints/    orbax checkpoints, one folder per saved update (`secli.run.checkpoint`)
eval.jsonl      one JSON line per evaluation (see `secli.run.evaluate`)
tensorboard/    the metrics as TensorBoard events, with `train.tensorboard: true`
figures/, hier/ what `secli visualize` and `secli hier-policy` write by default
damaged-checkpoints/   checkpoints that did not restore on --resume, set aside (rarely)
.secli.lock     while `train` runs: the host and PID that own it (`secli.run.run_lock`)
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

import jax

from secli.config import PipelineConfig, load_pipeline
from secli.core.skillset import Skillset
from secli.errors import UserError
from secli.run.checkpoint import CheckpointGone, Checkpoints
from secli.run.compiled import Compiled, compile_method

CONFIG, METRICS, EVALS, CHECKPOINTS = "config.yaml", "metrics.jsonl", "eval.jsonl", "checkpoints"
# Everything a run's stages write into its directory by default: what --force replaces.
DAMAGED = "damaged-checkpoints"  # checkpoints that did not restore on --resume, set aside
TENSORBOARD = "tensorboard"
RUN_OUTPUTS = (CONFIG, METRICS, CHECKPOINTS, EVALS, DAMAGED, "figures", "hier", TENSORBOARD)
RESUMABLE_SECTIONS = ("train", "eval", "visualize", "hier_policy", "stages")
"""Config sections that do not change the training trajectory: they may change on --resume."""


def default_run_dir(cfg: PipelineConfig) -> Path:
    """`checkpoints/<name>/seed-<seed>`, relative to the working directory: two seeds of one
    pipeline never share a run directory (a directory given explicitly is used as it is)."""
    return Path("checkpoints") / cfg.name / f"seed-{cfg.seed}"


def read_run_config(run_dir: Path) -> PipelineConfig:
    """The config a run was trained with (its config.yaml), validated against today's schema."""
    if not (run_dir / CONFIG).is_file():
        raise no_config(run_dir)
    return load_pipeline(run_dir / CONFIG)


def no_config(run_dir: Path) -> UserError:
    """The error for a `run_dir` without config.yaml, with advice that never points at --force."""
    if (run_dir / CHECKPOINTS).is_dir():  # a run whose config.yaml was deleted: never --force
        return UserError(
            f"{run_dir}: its {CONFIG} is missing, so its {CHECKPOINTS}/ cannot be read; put back"
            f" the config it was trained with (`secli validate PIPELINE [--set ...] --print >"
            f" {run_dir / CONFIG}`) and try again"
        )
    return UserError(f"{run_dir}: not a run directory (no {CONFIG})")


class LoadedSkillset(NamedTuple):
    """The greedy skillset of one checkpoint, ready to roll out (see `load_skillset`)."""

    cfg: PipelineConfig
    run_dir: Path
    update: int
    compiled: Compiled
    state: Any
    phi: jax.Array  # scalar
    pi: jax.Array  # [|π|]
    policy_mean: Callable[[jax.Array, jax.Array], jax.Array]  # (obs [..., o], z [N, d]) -> actions

    @property
    def skillset(self) -> Skillset:
        """This checkpoint's greedy skillset as rollouts and evaluation take it."""
        hp = self.cfg.method
        env, params = self.compiled.env, self.compiled.env_params
        return Skillset(env, params, self.policy_mean, self.phi, hp.sigma0, hp.skill_dim)


def load_skillset(target: str | Path, step: int | None = None) -> LoadedSkillset:
    """Restore the greedy skillset of a run directory (its latest checkpoint, or `step`) or of a
    checkpoint folder `RUN/checkpoints/<update>`; `UserError` when there is none to restore."""
    run_dir, step = _locate(Path(target), step)
    cfg = read_run_config(run_dir)
    ckpt_dir = run_dir / CHECKPOINTS
    if not ckpt_dir.is_dir():
        raise UserError(f"{run_dir}: no checkpoint ({ckpt_dir} is missing); train the run first")
    compiled = compile_method(cfg)
    abstract = jax.eval_shape(compiled.init, jax.random.PRNGKey(cfg.seed))
    with Checkpoints(ckpt_dir) as ckpt:
        state, step = _restore(ckpt, abstract, step)
    phi, pi = compiled.algo.greedy(state)
    policy_mean = jax.tree_util.Partial(_GreedyPolicy(compiled.algo), pi, state.norm)
    return LoadedSkillset(cfg, run_dir, int(step), compiled, state, phi, pi, policy_mean)


def _restore(ckpt: Checkpoints, abstract: Any, step: int | None) -> tuple[Any, int]:
    """(state, update) of checkpoint `step`, or of the latest: a live run may delete that one
    while it is read (retention), and then the new latest is read."""
    for _ in range(5):
        update = ckpt.latest() if step is None else step
        try:
            return ckpt.restore(abstract, update)[0], int(update)
        except CheckpointGone:
            if step is not None:
                raise
            ckpt.reload()
        except UserError as e:
            good = ckpt.newest_good(abstract)
            advice = (
                "no checkpoint of this run restores"
                if good is None
                else (f"the newest checkpoint that restores is update {good}: pass --step {good}")
            )
            raise UserError(f"{e}; {advice}") from None
    raise UserError(f"{ckpt.directory}: the run is saving checkpoints too fast to read; try again")


@dataclasses.dataclass(frozen=True)
class _GreedyPolicy:
    """`(pi, norm, obs, z [N, d]) -> actions` of one algorithm; equal for the same algorithm, so
    `secli.core.evaluate` compiles once for every checkpoint of a run (π, norm are arguments)."""

    algo: Any

    def __call__(self, pi: jax.Array, norm: Any, obs: jax.Array, z: jax.Array) -> jax.Array:
        return self.algo.policy_mean(pi, norm, obs, z[None])


def _locate(target: Path, step: int | None) -> tuple[Path, int | None]:
    """(run directory, step) of an eval target: a run directory or `RUN/checkpoints/<update>`."""
    if not target.exists():
        raise UserError(f"{target}: no such directory")
    if (target / CONFIG).is_file():
        return target, step
    if _has_steps(target / CHECKPOINTS):  # a run directory whose config.yaml is gone
        raise no_config(target)
    run_dir = target.parent.parent
    if target.parent.name == CHECKPOINTS and target.name.isdigit():
        if not (run_dir / CONFIG).is_file():
            raise no_config(run_dir)
        if step is not None and step != int(target.name):
            raise UserError(f"{target} is the checkpoint of update {target.name}, not {step}")
        return run_dir, int(target.name)
    raise UserError(
        f"{target}: neither a run directory (no {CONFIG}) nor a checkpoint folder"
        f" RUN/{CHECKPOINTS}/<update>"
    )


def _has_steps(folder: Path) -> bool:
    """Whether `folder` is a folder of checkpoints: it holds a step folder `<update>`."""
    return folder.is_dir() and any(p.name.isdigit() and p.is_dir() for p in folder.iterdir())
