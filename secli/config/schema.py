"""The pipeline schema: one frozen dataclass per YAML section (no JAX, no validation logic).

Every field is declared with `param(default, doc, **constraints)` (`secli.config.fields`) and
`secli.config.validate` walks the dataclass fields, so adding a setting is one line in the right
dataclass.  The `method:` section is one of the method dataclasses of `secli.config.methods`; the
`env:` section is an environment id plus any of that environment's `Params` fields (schema:
`secli.envs.param_defaults`, ranges: the env class's `param_rules`).
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

from secli.config.fields import MAX_BATCH, MAX_MAPS, MAX_SAMPLES, MAX_WIDTH, REQUIRED, param
from secli.config.methods import METHODS, MethodConfig

if TYPE_CHECKING:
    from secli.envs import Env

STAGES: tuple[str, ...] = ("train", "eval", "visualize", "hier_policy")
"""The stage names a pipeline may list in `stages`."""


@dataclasses.dataclass(frozen=True, kw_only=True)
class EnvConfig:
    """The `env:` section: an environment id and all its `Params` fields (defaults filled in)."""

    id: str = param(REQUIRED, "Environment id; `secli envs` lists them.")
    params: dict[str, Any] = param(
        REQUIRED, "Params field -> value; in YAML these are the keys beside `id`."
    )

    def __hash__(self) -> int:  # params is a dict; hashing its items keeps configs hashable
        return hash((self.id, tuple(self.params.items())))

    def make(self) -> Env:
        """Build the environment (imports JAX)."""
        from secli.envs import make

        return make(self.id, **self.params)


@dataclasses.dataclass(frozen=True, kw_only=True)
class TrainConfig:
    """The `train:` section."""

    updates: int = param(1000, "Number of training updates.", ge=0)
    checkpoint_every: int = param(100, "Save a checkpoint every this many updates.", ge=1)
    keep: int = param(3, "Number of most recent checkpoints kept.", ge=1)
    log_every: int = param(10, "Log metrics every this many updates.", ge=1)
    minutes: float = param(
        0.0,
        "Also stop, with a checkpoint, at the first log line once the run has trained this many"
        " minutes (its wall_s, summed over a run and its resumptions); 0: no time limit.",
        ge=0,
    )
    tensorboard: bool = param(
        False,
        "Also write the logged metrics as TensorBoard events in RUN_DIR/tensorboard (extra"
        " `tensorboard`); metrics.jsonl stays the record.",
    )
    devices: int | str = param(
        1,
        "Devices to shard the per-coordinate work over: a count, or auto (all).",
        ge=1,
        pattern="auto",
    )


@dataclasses.dataclass(frozen=True, kw_only=True)
class EvalConfig:
    """The `eval:` section."""

    samples: int = param(
        8192, "Monte Carlo samples per empowerment estimate.", ge=16, cap=MAX_SAMPLES
    )
    repeats: int = param(5, "Independent repeats of the estimate (for its spread).", ge=1)
    posterior_net: str = param(
        "auto",
        "Network of the fresh evaluation posterior: keypoint on envs that declare an"
        " image_shape (auto), else mlp; the same for every method.",
        choices=("auto", "mlp", "keypoint"),
    )
    keypoint_maps: int = param(
        8,
        "Feature maps of a keypoint evaluation posterior (8: one per RGB-cube corner).",
        ge=1,
        cap=MAX_MAPS,
    )


@dataclasses.dataclass(frozen=True, kw_only=True)
class VisualizeConfig:
    """The `visualize:` section."""

    skills: int = param(1000, "Number of skills drawn in the plots.", ge=1, cap=MAX_SAMPLES)


@dataclasses.dataclass(frozen=True, kw_only=True)
class HierPolicyConfig:
    """The `hier_policy:` section: a PPO agent that acts by choosing learned skills (appendix E).

    The trained skillset, the untrained one (update 0) and a flat PPO agent on primitive actions
    are trained on the same task for the same number of primitive steps: `iterations` x
    `num_envs` x `rollout_skills` x n.
    """

    task: str = param(
        "auto",
        "Downstream task: TASK, ENV:TASK, or auto (the domain's first task); see secli.core.tasks.",
        pattern=r"auto|([a-z0-9_]+:)?[a-z0-9_]+",
    )
    iterations: int = param(80, "PPO iterations (one rollout and update each) per agent.", ge=1)
    skills_per_episode: int = param(
        4,
        "Episode length in skills (the flat agent gets as many times n primitive steps), for"
        " tasks that do not fix their own (the sparse tasks do; secli.core.tasks).",
        ge=1,
    )
    num_envs: int = param(64, "Parallel episodes PPO collects from.", ge=1, cap=MAX_BATCH)
    rollout_skills: int = param(
        8,
        "Skills per episode slot per iteration (flat agent: n times as many actions).",
        ge=1,
        cap=MAX_BATCH,
    )
    learning_rate: float = param(1e-3, "PPO Adam learning rate.", gt=0)
    epochs: int = param(4, "PPO epochs over each rollout.", ge=1)
    minibatches: int = param(4, "PPO minibatches per epoch.", ge=1)
    hidden: tuple[int, ...] = param(
        (64, 64), "Hidden widths of the PPO policy and value MLPs.", ge=1, cap=MAX_WIDTH
    )
    net: str = param(
        "auto",
        "The PPO policies' network: keypoint (the run's keypoint design over the image, with the"
        " goal and elapsed time fed to its head; the value stays an MLP), mlp, or auto (keypoint"
        " where the env declares an image_shape).",
        choices=("auto", "mlp", "keypoint"),
    )
    entropy_coef: float = param(0.0, "PPO entropy bonus coefficient.", ge=0)
    init_log_std: float = param(-1.0, "Initial log-std of the PPO Gaussian policies.")
    eval_episodes: int = param(
        1000, "Episodes of the final deterministic-policy evaluation.", ge=1, cap=MAX_SAMPLES
    )


@dataclasses.dataclass(frozen=True, kw_only=True)
class PipelineConfig:
    """A whole pipeline file."""

    name: str = param(
        REQUIRED,
        "Run name, used as the run directory name (letters, digits, '_', '-', '.').",
        pattern=r"[A-Za-z0-9_-][A-Za-z0-9_.-]*",
    )
    seed: int = param(0, "Master random seed.", ge=0, lt=2**32)
    env: EnvConfig = param(REQUIRED, "The environment: `id` plus any of its Params fields.")
    method: MethodConfig = param(REQUIRED, f"The method: `id` ({', '.join(METHODS)}) plus fields.")
    train: TrainConfig = param(TrainConfig(), "Training settings.")
    eval: EvalConfig = param(EvalConfig(), "Evaluation settings.")
    visualize: VisualizeConfig = param(VisualizeConfig(), "Plot settings.")
    hier_policy: HierPolicyConfig = param(HierPolicyConfig(), "Hierarchical-policy settings.")
    stages: tuple[str, ...] = param(("train", "eval"), "Stages to run, in order.", choices=STAGES)

    @property
    def run_method(self) -> MethodConfig:
        """The method section as the algorithm takes it when its update is called without
        traced arguments (tests, probes): `MethodConfig.for_run` of `train.updates`.  A run's
        compiled update gets the run's length from `secli.run.compiled` instead."""
        return self.method.for_run(self.train.updates)
