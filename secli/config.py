"""Pipeline configuration: the schema, YAML loading, validation and `--set` overrides.

A pipeline is one YAML file whose schema is the frozen dataclasses below.  Every field is declared
with `param(default, doc, **constraints)` and the validator walks the dataclass fields, so adding a
setting is one line in the right dataclass, and adding a method is one dataclass plus an entry in
`METHODS`.  The `env:` section is an environment id plus any of that environment's `Params` fields
(schema: `secli.envs.param_defaults`, ranges: the env class's `param_rules`).

    cfg = load_pipeline("pipelines/four_rooms_nav.yaml", ["train.updates=10"])
    text = dump_yaml(cfg)  # fully resolved: every default filled in
    assert config_from_dict(yaml.safe_load(text)) == cfg

Every problem with the user's input raises `secli.errors.UserError` with one line naming the
source, the dotted key path, the bad value and what is allowed.
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import functools
import importlib.util
import math
import operator
import re
import reprlib
import typing
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from secli.errors import UserError

if TYPE_CHECKING:
    from secli.envs import Env

STAGES: tuple[str, ...] = ("train", "eval", "visualize", "hier_policy")
"""The stage names a pipeline may list in `stages`."""

REQUIRED: Any = dataclasses.MISSING
"""The `param` default of a key the YAML must give."""

_BOUNDS = {
    "gt": (operator.gt, ">"),
    "ge": (operator.ge, ">="),
    "lt": (operator.lt, "<"),
    "le": (operator.le, "<="),
}
_SWITCHABLE = ("env", "method")  # sections whose `id` picks the schema of their other keys
_SCIENTIFIC = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+")  # YAML 1.1 reads 1e-3 as a str


def param(
    default: Any,
    doc: str,
    *,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    choices: Sequence[Any] | None = None,
    pattern: str | None = None,
) -> Any:
    """Declare a config field: its default (or `REQUIRED`), a one-line doc and its constraints.

    `gt/ge/lt/le` bound a number, `choices` lists the allowed values and `pattern` is a regex a
    string must fully match; on a tuple field they apply to each element, and on a number-or-
    string field (`int | str`) each applies to the values of its kind.
    """
    rules = {"gt": gt, "ge": ge, "lt": lt, "le": le, "choices": choices, "pattern": pattern}
    return dataclasses.field(default=default, metadata={"doc": doc, **rules})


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
class MethodConfig:
    """Base of the `method:` section dataclasses; each subclass is registered in `METHODS`."""

    @property
    def id(self) -> str:
        """The id this method's dataclass is registered under in `METHODS`."""
        return next(key for key, cls in METHODS.items() if cls is type(self))


@dataclasses.dataclass(frozen=True, kw_only=True)
class _SkillsetForm(MethodConfig):
    """The skillset every method learns: d-dim skills, the policy MLP f_pi, its action noise."""

    skill_dim: int = param(2, "Dimension d of a skill vector z.", ge=1)
    policy_hidden: tuple[int, ...] = param((32,), "Hidden widths of the policy MLP f_pi.", ge=1)
    policy_init_scale: float = param(
        1.0, "Scale of the initial policy's output-layer weights.", gt=0
    )
    policy_skill_gain: float = param(
        1.0,
        "Scale of the initial policy's first-layer weights on its skill (or goal) inputs: weight"
        " those few inputs against many observation inputs.",
        gt=0,
    )
    sigma0: float = param(0.1, "Std of the policy's Gaussian action noise (fixed).", gt=0)
    net: str = param(
        "mlp",
        "Network of the policy and posteriors: an MLP over the observation, or (envs that"
        " declare an image_shape) a 1x1 convolution, spatial soft-argmax keypoints and an MLP.",
        choices=("mlp", "keypoint"),
    )
    keypoint_maps: int = param(2, "Feature maps (= keypoints) of a keypoint network.", ge=1)
    keypoint_sharpness: float = param(
        10.0, "Inverse temperature of a keypoint network's spatial softmax.", gt=0
    )
    posterior_keypoint_maps: int = param(
        8,
        "Feature maps of keypoint posteriors (net: keypoint; 8: one per RGB-cube corner).",
        ge=1,
    )


@dataclasses.dataclass(frozen=True, kw_only=True)
class SkillsetEmpowermentConfig(_SkillsetForm):
    """Skillset Empowerment: learn a large skillset that maximizes empowerment."""

    posterior: str = param(
        "candidate",
        "Posterior trained per candidate skillset (the paper) or once on the current one (eq. 7).",
        choices=("candidate", "current"),
    )
    posterior_hidden: tuple[int, ...] = param(
        (64, 64), "Hidden widths of each posterior MLP q_psi.", ge=1
    )
    posterior_lr: float = param(1e-3, "Adam learning rate of the posteriors.", gt=0)
    posterior_steps: int = param(2, "Base-posterior Adam steps per update (greedy rollouts).", ge=1)
    candidate_steps: int = param(
        2, "Gradient steps fitting each candidate's posterior from the base posterior.", ge=0
    )
    candidate_fit: str = param(
        "head",
        "What each candidate's posterior refits from the base: its output layer, or all weights.",
        choices=("head", "full"),
    )
    candidate_lr: float = param(
        1e-2, "Length of each candidate-posterior gradient step (parameter space).", gt=0
    )
    warm_start_samples: int = param(
        4096, "Rollouts of the initial skillset used to warm-start every posterior.", ge=16
    )
    batch: int = param(64, "Skills rolled out per candidate skillset per update (B).", ge=2)
    perturb_std: float = param(0.05, "Perturbation sigma_p of one policy parameter.", gt=0)
    phi_perturb_std: float = param(0.1, "Perturbation sigma_phi of phi.", gt=0)
    phi_init: float = param(0.0, "Initial phi (log half-side of the skill cube).")
    phi_bound: float = param(2.0, "phi is squashed into (-phi_bound, phi_bound).", gt=0)
    actor_hidden: tuple[int, ...] = param(
        (32,), "Hidden widths of the actors f_mu, f_lambda.", ge=1
    )
    actor_lr: float = param(1e-4, "Adam learning rate of the pi actor f_lambda.", ge=0)
    phi_actor_lr: float = param(1e-4, "Adam learning rate of the phi actor f_mu.", ge=0)
    actor_lr_decay: int = param(
        0,
        "Updates over which both actors' learning rates decay (cosine) to actor_lr_floor times"
        " their value, then stay there; 0 keeps them constant.",
        ge=0,
    )
    actor_lr_floor: float = param(
        0.1, "Final fraction of the actors' learning rates when actor_lr_decay > 0.", gt=0, le=1
    )
    critic: str = param(
        "linear",
        "Critic form: local-linear per coordinate, or the paper's small MLP.",
        choices=("linear", "mlp"),
    )
    critic_rate: float = param(0.2, "Moving-average rate of the linear critic.", gt=0, le=1)
    critic_hidden: tuple[int, ...] = param((16,), "Hidden widths of each MLP critic.", ge=1)
    critic_lr: float = param(1e-2, "Adam learning rate of the MLP critics.", gt=0)
    critic_steps: int = param(5, "MLP critic Adam steps per update.", ge=1)
    candidate_chunk: int = param(
        256, "Candidate skillsets rolled out together (memory/cache trade-off; same results).", ge=1
    )
    normalizer_samples: int = param(
        1024, "Random-action rollouts used to fit the observation normaliser.", ge=16
    )

    def problems(self) -> Iterator[tuple[str, str]]:
        """(field, message) for each rule that ties fields together."""
        if abs(self.phi_init) >= self.phi_bound:
            yield (
                "phi_init",
                f"must lie strictly inside (-phi_bound, phi_bound) = "
                f"({-self.phi_bound}, {self.phi_bound}), got {self.phi_init};"
                " change phi_init or raise phi_bound",
            )


@dataclasses.dataclass(frozen=True, kw_only=True)
class _PPOSkillsConfig(_SkillsetForm):
    """Fields every PPO-trained baseline shares (`secli.algos.ppo_skills`)."""

    batch: int = param(64, "Skills rolled out per update (B).", ge=2)
    policy_lr: float = param(3e-4, "PPO Adam learning rate of the policy and value MLPs.", gt=0)
    ppo_epochs: int = param(4, "PPO epochs per update.", ge=1)
    ppo_minibatches: int = param(4, "PPO minibatches per epoch.", ge=1)
    ppo_clip: float = param(0.2, "PPO ratio clip.", gt=0)
    gae_lambda: float = param(0.95, "GAE lambda (the skill's n steps, undiscounted).", ge=0, le=1)
    value_hidden: tuple[int, ...] = param(
        (64, 64), "Hidden widths of the value MLP V(s_t, c(z), t/n).", ge=1
    )
    normalizer_samples: int = param(
        1024, "Random-action rollouts used to fit the observation normaliser.", ge=16
    )


@dataclasses.dataclass(frozen=True, kw_only=True)
class VICConfig(_PPOSkillsConfig):
    """VIC (Gregor et al. 2016): π trained by PPO on log q(z|s_n) - log φ(z), q on the current π."""

    phi: float = param(0.0, "Fixed phi (log half-side of the skill cube).")
    posterior_hidden: tuple[int, ...] = param(
        (64, 64), "Hidden widths of the posterior MLP q_psi.", ge=1
    )
    posterior_lr: float = param(1e-3, "Adam learning rate of the posterior.", gt=0)
    posterior_steps: int = param(2, "Posterior Adam steps per update (on its rollouts).", ge=1)


@dataclasses.dataclass(frozen=True, kw_only=True)
class GCRLConfig(_PPOSkillsConfig):
    """GCRL: π(s, g) trained by PPO on log N(g; s_n, goal_std²) with reachable goals g."""

    goal_std: float = param(0.5, "Std sigma_g of the fixed posterior N(g; s_n, sigma_g^2).", gt=0)


@dataclasses.dataclass(frozen=True, kw_only=True)
class RIGConfig(_PPOSkillsConfig):
    """RIG: a VAE on reachable observations, then GCRL towards latent goals from its prior."""

    skill_dim: int = param(4, "Latent (goal) dimension d of the VAE.", ge=1)
    goal_std: float = param(
        0.2, "Std sigma_g of the fixed latent posterior N(z_g; mu_enc(s_n), sigma_g^2).", gt=0
    )
    vae_hidden: tuple[int, ...] = param(
        (64,), "Hidden widths of the VAE encoder and decoder.", ge=1
    )
    vae_obs_std: float = param(0.1, "Std of the VAE's Gaussian pixel likelihood.", gt=0)
    vae_samples: int = param(20000, "Reachable observations in the VAE's dataset.", ge=16)
    vae_steps: int = param(5000, "VAE Adam steps at init.", ge=1)
    vae_batch: int = param(256, "VAE minibatch size.", ge=1)
    vae_lr: float = param(1e-3, "VAE Adam learning rate.", gt=0)


METHODS: dict[str, type[MethodConfig]] = {
    "skillset_empowerment": SkillsetEmpowermentConfig,
    "vic": VICConfig,
    "gcrl": GCRLConfig,
    "rig": RIGConfig,
}
"""Method id -> its config dataclass (the `method:` section is `id` plus that class's fields)."""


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
        " minutes (its wall_s, all sessions); 0: no time limit.",
        ge=0,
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

    samples: int = param(8192, "Monte Carlo samples per empowerment estimate.", ge=16)
    repeats: int = param(5, "Independent repeats of the estimate (for its spread).", ge=1)
    posterior_net: str = param(
        "auto",
        "Network of the fresh evaluation posterior: keypoint on envs that declare an"
        " image_shape (auto), else mlp; the same for every method.",
        choices=("auto", "mlp", "keypoint"),
    )
    keypoint_maps: int = param(
        8, "Feature maps of a keypoint evaluation posterior (8: one per RGB-cube corner).", ge=1
    )


@dataclasses.dataclass(frozen=True, kw_only=True)
class VisualizeConfig:
    """The `visualize:` section."""

    skills: int = param(1000, "Number of skills drawn in the plots.", ge=1)


@dataclasses.dataclass(frozen=True, kw_only=True)
class HierPolicyConfig:
    """The `hier_policy:` section: a PPO agent that acts by choosing learned skills (appendix E).

    The trained skillset, the untrained one (update 0) and a flat PPO agent on primitive actions
    are trained on the same task for the same number of primitive steps: `iterations` x
    `num_envs` x `rollout_skills` x n.
    """

    task: str = param(
        "auto",
        "Downstream task: TASK, ENV:TASK, or auto (the domain's first task); see secli.tasks.",
        pattern=r"auto|([a-z0-9_]+:)?[a-z0-9_]+",
    )
    iterations: int = param(80, "PPO iterations (one rollout and update each) per agent.", ge=1)
    skills_per_episode: int = param(
        4, "Episode length in skills (the flat agent gets as many times n primitive steps).", ge=1
    )
    num_envs: int = param(64, "Parallel episodes PPO collects from.", ge=1)
    rollout_skills: int = param(
        8, "Skills per episode slot per iteration (flat agent: n times as many actions).", ge=1
    )
    learning_rate: float = param(1e-3, "PPO Adam learning rate.", gt=0)
    epochs: int = param(4, "PPO epochs over each rollout.", ge=1)
    minibatches: int = param(4, "PPO minibatches per epoch.", ge=1)
    hidden: tuple[int, ...] = param(
        (64, 64), "Hidden widths of the PPO policy and value MLPs.", ge=1
    )
    entropy_coef: float = param(0.0, "PPO entropy bonus coefficient.", ge=0)
    init_log_std: float = param(-1.0, "Initial log-std of the PPO Gaussian policies.")
    eval_episodes: int = param(1000, "Episodes of the final deterministic-policy evaluation.", ge=1)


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

    def problems(self) -> Iterator[tuple[str, str]]:
        """(field, message) for each rule that ties sections together."""
        from secli.envs import env_class
        from secli.tasks import resolve_task, tasks_of

        for extra in env_class(self.env.id).extras:
            if importlib.util.find_spec(extra) is None:
                yield (
                    "env.id",
                    f"{self.env.id} needs the optional {extra} extra: pip install -e '.[{extra}]'",
                )
        if env_class(self.env.id).image_shape is None:
            for path, value in (
                ("method.net", getattr(self.method, "net", "mlp")),
                ("eval.posterior_net", self.eval.posterior_net),
            ):
                if value == "keypoint":
                    yield (
                        path,
                        f"keypoint networks read images; {self.env.id} declares no image_shape"
                        " (use mlp)",
                    )
        if self.method.id == "rig" and self.env.id not in ("qr_nav", "qr_pnp"):
            yield (
                "method.id",
                (
                    f"rig needs the environment's reachable observations; qr_nav and qr_pnp have"
                    f" them, {self.env.id} does not (use gcrl on four rooms)"
                ),
            )
        if self.method.id == "gcrl":
            goal_dims = {"four_rooms_nav": 2, "four_rooms_pnp": 4}
            if self.env.id not in goal_dims:
                yield (
                    "method.id",
                    (
                        f"gcrl needs a reachable-goal map; it has one for {', '.join(goal_dims)},"
                        f" not {self.env.id} (the paper uses RIG, method.id: rig, on QR)"
                    ),
                )
            elif self.method.skill_dim != goal_dims[self.env.id]:
                yield (
                    "method.skill_dim",
                    (
                        f"gcrl's skills are goal states of {self.env.id}: skill_dim must be"
                        f" {goal_dims[self.env.id]}"
                    ),
                )
        if (
            "hier_policy" in self.stages
            and resolve_task(self.env.id, self.hier_policy.task) is None
        ):
            known = ", ".join(tasks_of(self.env.id)) or "none yet"
            yield (
                "hier_policy.task",
                f"no task {self.hier_policy.task!r} for env {self.env.id}; its tasks: {known}",
            )


def load_pipeline(path: str | Path, overrides: Iterable[str] = ()) -> PipelineConfig:
    """Read, override (`KEY=VALUE` strings, as given to `--set`) and validate a pipeline file."""
    source = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise UserError(f"{source}: no such file") from None
    except (OSError, UnicodeDecodeError) as e:
        raise UserError(f"{source}: cannot read: {getattr(e, 'strerror', None) or e}") from e
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise UserError(f"{source}: {_yaml_problem(e)}") from e
    if data is None:
        raise UserError(f"{source}: file is empty; expected a mapping with name, env, method")
    return config_from_dict(data, source, overrides)


def config_from_dict(
    data: Any, source: str = "<dict>", overrides: Iterable[str] = ()
) -> PipelineConfig:
    """Validate plain data (a parsed pipeline, or a run's saved config) into a `PipelineConfig`."""
    validator = _Validator(source)
    data = copy.deepcopy(validator.mapping(data, ""))
    validator.overridden = _apply_overrides(data, overrides, source)
    return validator.build(PipelineConfig, data, "")


def config_to_dict(cfg: PipelineConfig) -> dict[str, Any]:
    """The fully resolved config as plain YAML-able data; `config_from_dict` reads it back."""
    return _plain(cfg)


def dump_yaml(cfg: PipelineConfig) -> str:
    """The fully resolved config as YAML text (lists in flow style)."""
    return yaml.dump(config_to_dict(cfg), Dumper=_Dumper, sort_keys=False)


class _Dumper(yaml.SafeDumper):
    pass


_Dumper.add_representer(
    list, lambda d, v: d.represent_sequence("tag:yaml.org,2002:seq", v, flow_style=True)
)


def _plain(value: Any) -> Any:
    if isinstance(value, EnvConfig):
        return {"id": value.id, **_plain(value.params)}
    if dataclasses.is_dataclass(value):
        head = {"id": value.id} if isinstance(value, MethodConfig) else {}
        return head | {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value


def _apply_overrides(data: dict, overrides: Iterable[str], source: str) -> tuple[str, ...]:
    """Apply `KEY=VALUE` overrides to `data` in place; returns the keys set.

    Setting `env.id` or `method.id` to a new id drops that section's other keys unless they were
    also given with --set: they were written for the old id.
    """
    keys = []
    for item in overrides:
        key, eq, text = item.partition("=")
        parts = key.strip().split(".")
        if not eq or not all(parts):
            raise UserError(f"{source}: --set {item!r}: expected KEY=VALUE, e.g. train.updates=10")
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError as e:
            raise UserError(f"{source}: --set {item!r}: VALUE is not valid YAML") from e
        node = data
        for i, part in enumerate(parts[:-1]):
            if node.get(part) is None:
                node[part] = {}
            node = node[part]
            if not isinstance(node, dict):
                where = ".".join(parts[: i + 1])
                raise UserError(f"{source}: --set {item!r}: {where} is not a mapping")
        if parts[1:] == ["id"] and parts[0] in _SWITCHABLE and node.get("id") != value:
            # The file's other keys belong to its own env/method: keep only the --set ones.
            node = data[parts[0]] = {k: v for k, v in node.items() if f"{parts[0]}.{k}" in keys}
        node[parts[-1]] = value
        keys.append(".".join(parts))
    return tuple(keys)


class _Validator:
    """Builds config dataclasses from plain data; raises `UserError` on the first problem."""

    def __init__(self, source: str) -> None:
        self.source = source
        self.overridden: tuple[str, ...] = ()

    def fail(self, path: str, message: str) -> UserError:
        by_set = any(path == k or path.startswith((k + ".", k + "[")) for k in self.overridden)
        where = f"{path}: " if path else ""
        return UserError(f"{self.source}: {where}{message}{' (from --set)' if by_set else ''}")

    def mapping(self, data: Any, path: str) -> dict:
        if not isinstance(data, dict):
            where = "" if path else " at the top level"
            raise self.fail(path, f"expected a mapping{where}, got {_typed(data)}")
        return data

    def keys(self, data: dict, valid: Sequence[str], path: str) -> None:
        for key in data:
            if key not in valid:
                raise self.fail(
                    _join(path, str(key)),
                    f"unknown key{_did_you_mean(key, valid)}; valid keys: {', '.join(valid)}",
                )

    def registered_id(self, data: dict, known: Sequence[str], path: str) -> str:
        where = _join(path, "id")
        if "id" not in data:
            raise self.fail(where, f"missing required key; one of: {', '.join(known)}")
        if data["id"] not in known:
            raise self.fail(
                where,
                f"unknown {path} {_show(data['id'])}{_did_you_mean(data['id'], known)};"
                f" valid: {', '.join(known)}",
            )
        return data["id"]

    def build(self, cls: type, data: Any, path: str) -> Any:
        """Validate mapping `data` against dataclass `cls` (None reads as {}) and construct it."""
        data = self.mapping({} if data is None else data, path)
        if cls is EnvConfig:
            return self.env(data, path)
        if cls is MethodConfig:
            cls = METHODS[self.registered_id(data, list(METHODS), path)]
            data = {k: v for k, v in data.items() if k != "id"}
        fields = dataclasses.fields(cls)
        self.keys(data, [f.name for f in fields], path)
        hints = _hints(cls)
        kwargs = {}
        for f in fields:
            where = _join(path, f.name)
            if f.name in data:
                kwargs[f.name] = self.value(hints[f.name], f.metadata, data[f.name], where)
            elif f.default is REQUIRED:
                raise self.fail(where, f"missing required key ({f.metadata['doc']})")
        built = cls(**kwargs)
        for name, message in getattr(built, "problems", lambda: ())():
            raise self.fail(_join(path, name), message)
        return built

    def env(self, data: dict, path: str) -> EnvConfig:
        from secli.envs import env_class, list_envs, param_defaults

        env_id = self.registered_id(data, list_envs(), path)
        defaults = param_defaults(env_id)
        rules = getattr(env_class(env_id), "param_rules", {})
        self.keys(data, ["id", *defaults], path)
        params = {
            name: self.value(_hint_of(d), rules.get(name, {}), data[name], _join(path, name))
            if name in data
            else d
            for name, d in defaults.items()
        }
        for name, message in env_class(env_id).param_problems(params):
            raise self.fail(_join(path, name), message)
        return EnvConfig(id=env_id, params=params)

    def value(self, hint: Any, rules: Mapping[str, Any], value: Any, path: str) -> Any:
        """Check `value` against type `hint` and the constraints in `rules`; return it converted."""
        if dataclasses.is_dataclass(hint):
            return self.build(hint, value, path)
        if typing.get_origin(hint) is tuple:
            args = typing.get_args(hint)
            variable = len(args) == 2 and args[1] is Ellipsis
            if not isinstance(value, list | tuple):
                what = f"of {_name(args[0])}" if variable else f"of {len(args)} values"
                raise self.fail(path, f"expected a list {what}, got {_typed(value)}")
            if not variable and len(value) != len(args):
                raise self.fail(path, f"expected a list of {len(args)} values, got {_show(value)}")
            elems = [args[0]] * len(value) if variable else args
            return tuple(
                self.value(h, rules, v, f"{path}[{i}]")
                for i, (h, v) in enumerate(zip(elems, value, strict=True))
            )
        value = self.scalar(hint, value, path)
        self.constraints(rules, value, path)
        return value

    def scalar(self, hint: Any, value: Any, path: str) -> Any:
        if hint is Any:
            return value
        if hint is float and isinstance(value, str) and _SCIENTIFIC.fullmatch(value):
            value = float(value)
        if isinstance(value, bool) and hint is not bool:  # bool is an int, but not a number
            raise self.fail(path, f"expected {_name(hint)}, got {_typed(value)}")
        if hint is float and isinstance(value, int | float):
            if not math.isfinite(value):
                raise self.fail(path, f"expected a finite number, got {value}")
            return float(value)
        if not isinstance(value, hint):
            raise self.fail(path, f"expected {_name(hint)}, got {_typed(value)}")
        return value

    def constraints(self, rules: Mapping[str, Any], value: Any, path: str) -> None:
        choices = rules.get("choices")
        if choices is not None and value not in choices:
            raise self.fail(
                path,
                f"expected one of {', '.join(map(str, choices))}, got {_show(value)}"
                f"{_did_you_mean(value, choices)}",
            )
        pattern = rules.get("pattern")
        if pattern is not None and isinstance(value, str) and not re.fullmatch(pattern, value):
            raise self.fail(path, f"expected a string matching {pattern}, got {_show(value)}")
        if isinstance(value, str):
            return
        bounds = [(op, rules[op]) for op in _BOUNDS if rules.get(op) is not None]
        if not all(_BOUNDS[op][0](value, bound) for op, bound in bounds):
            kind = "an integer" if isinstance(value, int) else "a number"
            allowed = " and ".join(f"{_BOUNDS[op][1]} {bound}" for op, bound in bounds)
            raise self.fail(path, f"expected {kind} {allowed}, got {value}")


@functools.cache
def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _hint_of(default: Any) -> Any:
    """The type an env `Params` field takes, judged from its default."""
    if isinstance(default, tuple):
        return tuple[tuple(_hint_of(d) for d in default)] if default else tuple[Any, ...]
    return next((t for t in (bool, int, float, str) if isinstance(default, t)), Any)


def _yaml_problem(e: yaml.YAMLError) -> str:
    """'line N: malformed YAML: what (while doing what at line M)' from a PyYAML error."""
    mark, context = getattr(e, "problem_mark", None), getattr(e, "context", None)
    text = f"line {mark.line + 1}: " if mark else ""
    text += f"malformed YAML: {getattr(e, 'problem', None) or e}"
    if context:
        at = getattr(e, "context_mark", None)
        text += f" ({context}{f' at line {at.line + 1}' if at else ''})"
    return text


def _name(hint: Any) -> str:
    return getattr(hint, "__name__", str(hint))


def _join(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def _brief_repr() -> reprlib.Repr:
    """A repr that renders at most a few items per level and 3 levels: bounded work and length
    even for a YAML alias bomb, whose expansion is exponential in the file's size."""
    brief = reprlib.Repr()
    brief.maxlevel, brief.maxlist, brief.maxdict, brief.maxtuple = 3, 4, 4, 4
    brief.maxstring = brief.maxother = 40
    return brief


_BRIEF = _brief_repr()


def _show(value: Any) -> str:
    text = _BRIEF.repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _typed(value: Any) -> str:
    if value is None:
        return "null"
    name = {dict: "mapping", list: "list"}.get(type(value), type(value).__name__)
    return f"{name} {_show(value)}"


def _did_you_mean(value: Any, valid: Iterable[Any]) -> str:
    if not isinstance(value, str | int | float):  # str() of a nested value costs its full size
        return ""
    close = difflib.get_close_matches(str(value), [str(v) for v in valid], n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""
