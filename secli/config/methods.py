"""The method table: one `method:` section dataclass per method, which also declares its
algorithm class, whether it shards and what it needs from an environment.

Adding a method is one dataclass here, with its `id`, `algorithm` ("module:Class", imported on
first use) and capabilities, plus an entry in `METHODS`.  No JAX is imported by this module.

Each dataclass's defaults are that method's own tuned settings (e.g. VIC's swept `policy_lr`):
`--set method.id=X` on a pipeline written for another method drops the file's `method:` keys, so
X trains with these.  The training budget is not a method setting: a comparison across methods
is fair at equal wall clock, the same `train.minutes` for each (`secli.config.validate` notes a
method switch that keeps an update budget chosen for another method).
"""

from __future__ import annotations

import dataclasses
import importlib
from collections.abc import Iterator
from typing import Any, ClassVar

from secli.config.fields import (
    MAX_BATCH,
    MAX_MAPS,
    MAX_SAMPLES,
    MAX_SKILL_DIM,
    MAX_WIDTH,
    param,
)


@dataclasses.dataclass(frozen=True, kw_only=True)
class MethodConfig:
    """Base of the `method:` section dataclasses.  Each method declares, as class variables:

    id         its `method.id`
    algorithm  "module:Class" of its algorithm, `Class(env, env_params, hp[, mesh])`
    sharded    whether the algorithm takes a device `mesh` (`train.devices` > 1)
    needs      env attribute -> what it is: what the method calls beyond the `Env` interface
    """

    id: ClassVar[str]
    algorithm: ClassVar[str]
    sharded: ClassVar[bool] = False
    needs: ClassVar[dict[str, str]] = {}
    elsewhere: ClassVar[str] = ""  # advice when an env lacks one of `needs`

    @classmethod
    def algorithm_class(cls) -> type:
        """The algorithm class (imports it, and JAX)."""
        module, name = cls.algorithm.split(":")
        return getattr(importlib.import_module(module), name)

    def for_run(self, updates: int) -> MethodConfig:
        """This config as the algorithm takes it when its update is called without traced
        arguments (tests, probes): the settings that follow a run of `updates` updates resolved.
        A run's compiled update gets them from `split_traced` instead."""
        return self

    def split_traced(self, updates: int) -> tuple[MethodConfig, dict[str, float]]:
        """(this config with the settings its algorithm's `update` takes as traced keyword
        arguments set to a placeholder, {argument: value}) for a run of `updates` updates (given
        where the run is compiled, `secli.run.compiled`): runs whose configs differ only in
        those settings, e.g. in `train.updates`, share one compiled update.  Nothing by
        default."""
        return self, {}

    def env_problems(self, env: Any) -> Iterator[tuple[str, str]]:
        """(field, message) for each rule between this method and an `Env` class."""
        for attr, what in self.needs.items():
            if not hasattr(env, attr):
                advice = f" ({self.elsewhere})" if self.elsewhere else ""
                yield "method.id", f"{self.id} needs {what} (env.{attr}); {env.id} has none{advice}"
                return


@dataclasses.dataclass(frozen=True, kw_only=True)
class _SkillsetForm(MethodConfig):
    """The skillset every method learns: d-dim skills, the policy MLP f_pi, its action noise."""

    skill_dim: int = param(2, "Dimension d of a skill vector z.", ge=1, cap=MAX_SKILL_DIM)
    policy_hidden: tuple[int, ...] = param(
        (32,), "Hidden widths of the policy MLP f_pi.", ge=1, cap=MAX_WIDTH
    )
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
    keypoint_maps: int = param(
        2, "Feature maps (= keypoints) of a keypoint network.", ge=1, cap=MAX_MAPS
    )
    keypoint_sharpness: float = param(
        10.0, "Inverse temperature of a keypoint network's spatial softmax.", gt=0
    )
    posterior_keypoint_maps: int = param(
        8,
        "Feature maps of keypoint posteriors (net: keypoint; 8: one per RGB-cube corner).",
        ge=1,
        cap=MAX_MAPS,
    )


@dataclasses.dataclass(frozen=True, kw_only=True)
class LinearCritic:
    """`critic: {form: linear}`: a local-linear critic per coordinate, a moving average of each
    update's least-squares line through its antithetic pair."""

    form: ClassVar[str] = "linear"
    rate: float = param(0.2, "Moving-average rate of the linear critic.", gt=0, le=1)


@dataclasses.dataclass(frozen=True, kw_only=True)
class MLPCritic:
    """`critic: {form: mlp}`: the paper's small MLP Q(Delta) per coordinate (eq. 17)."""

    form: ClassVar[str] = "mlp"
    hidden: tuple[int, ...] = param((16,), "Hidden widths of each MLP critic.", ge=1, cap=MAX_WIDTH)
    lr: float = param(1e-2, "Adam learning rate of the MLP critics.", gt=0)
    steps: int = param(5, "MLP critic Adam steps per update.", ge=1)


@dataclasses.dataclass(frozen=True, kw_only=True)
class CandidatePosterior:
    """`posterior: {form: candidate}`: each candidate's posterior is the base one refitted on
    that candidate's own rollouts (the paper, eq. 16)."""

    form: ClassVar[str] = "candidate"
    fit: str = param(
        "head",
        "What each candidate's posterior refits from the base: its output layer, or all weights.",
        choices=("head", "full"),
    )
    steps: int = param(
        2, "Gradient steps fitting each candidate's posterior from the base posterior.", ge=0
    )
    lr: float = param(
        1e-2, "Length of each candidate-posterior gradient step (parameter space).", gt=0
    )


@dataclasses.dataclass(frozen=True, kw_only=True)
class CurrentPosterior:
    """`posterior: {form: current}`: the base posterior, fitted once on the current skillset,
    scores every candidate (the eq. 7 ablation; nothing is refitted)."""

    form: ClassVar[str] = "current"


def form_of(value: Any) -> Any:
    """The form of a variant setting as a saved config writes it: `{form: F, ...}` (this
    version) or the plain string `F` (earlier ones); e.g. `form_of(cfg["method"]["posterior"])`."""
    return value.get("form") if isinstance(value, dict) else value


@dataclasses.dataclass(frozen=True, kw_only=True)
class SkillsetEmpowermentConfig(_SkillsetForm):
    """Skillset Empowerment: learn a large skillset that maximizes empowerment."""

    id = "skillset_empowerment"
    algorithm = "secli.algos.skillset_empowerment:SkillsetEmpowerment"
    sharded = True

    posterior: CandidatePosterior | CurrentPosterior = param(  # a variant: the default first
        CandidatePosterior(),
        "Posterior that scores each candidate skillset: the base one refitted on the candidate's"
        " rollouts (candidate, the paper's eq. 16) or the base one itself (current, eq. 7).",
    )
    posterior_hidden: tuple[int, ...] = param(
        (64, 64), "Hidden widths of each posterior MLP q_psi.", ge=1, cap=MAX_WIDTH
    )
    posterior_lr: float = param(1e-3, "Adam learning rate of the posteriors.", gt=0)
    posterior_steps: int = param(2, "Base-posterior Adam steps per update (greedy rollouts).", ge=1)
    warm_start_samples: int = param(
        4096,
        "Rollouts of the initial skillset used to warm-start every posterior.",
        ge=16,
        cap=MAX_SAMPLES,
    )
    batch: int = param(
        64, "Skills rolled out per candidate skillset per update (B).", ge=2, cap=MAX_BATCH
    )
    perturb_std: float = param(0.05, "Perturbation sigma_p of one policy parameter.", gt=0)
    coordinates_per_update: int = param(
        0,
        "Policy parameters whose candidate pairs an update evaluates, drawn at random without"
        " replacement (the others' critics are kept); 0, or any value >= |pi|: all of them"
        " (the paper).",
        ge=0,
    )
    phi_perturb_std: float = param(0.1, "Perturbation sigma_phi of phi.", gt=0)
    phi_init: float = param(0.0, "Initial phi (log half-side of the skill cube).")
    phi_bound: float = param(2.0, "phi is squashed into (-phi_bound, phi_bound).", gt=0)
    actor_hidden: tuple[int, ...] = param(
        (32,), "Hidden widths of the actors f_mu, f_lambda.", ge=1, cap=MAX_WIDTH
    )
    actor_lr: float = param(1e-4, "Adam learning rate of the pi actor f_lambda.", ge=0)
    phi_actor_lr: float = param(1e-4, "Adam learning rate of the phi actor f_mu.", ge=0)
    actor_lr_decay: int | str = param(
        "updates",
        "Updates over which both actors' learning rates decay (cosine) to actor_lr_floor times"
        " their value, then stay there: `updates` (the run's train.updates), a count, or 0 to"
        " keep them constant.",
        ge=0,
        pattern="updates",
    )
    actor_lr_floor: float = param(
        0.1, "Final fraction of the actors' learning rates when actor_lr_decay > 0.", gt=0, le=1
    )
    critic: LinearCritic | MLPCritic = param(  # a variant: the default form first
        LinearCritic(),
        "Critic of each coordinate: local-linear (a moving average of the pair's line), or the"
        " paper's small MLP.",
    )
    normalizer_samples: int = param(
        1024,
        "Random-action rollouts used to fit the observation normaliser.",
        ge=16,
        cap=MAX_SAMPLES,
    )
    # Performance only: these change memory use and speed, never a result.
    candidate_chunk: int = param(
        256,
        "Candidate skillsets rolled out together (memory/cache trade-off; same results).",
        ge=1,
        cap=MAX_BATCH,
        performance=True,
    )

    aliases: ClassVar[dict[str, tuple[str, str]]] = {
        "critic_rate": ("critic", "rate"),
        "critic_hidden": ("critic", "hidden"),
        "critic_lr": ("critic", "lr"),
        "critic_steps": ("critic", "steps"),
        "candidate_fit": ("posterior", "fit"),
        "candidate_steps": ("posterior", "steps"),
        "candidate_lr": ("posterior", "lr"),
    }
    """Flat key (the earlier form, still accepted) -> (variant field, its key)."""

    def decay_length(self, updates: int) -> int:
        """The actors' decay length, in updates, of a run of `updates` updates: `actor_lr_decay`,
        or `updates` where it says `updates`; 0: constant rates.  The one place that reads the
        word."""
        return updates if self.actor_lr_decay == "updates" else int(self.actor_lr_decay)

    def for_run(self, updates: int) -> MethodConfig:
        return dataclasses.replace(self, actor_lr_decay=self.decay_length(updates))

    def split_traced(self, updates: int) -> tuple[MethodConfig, dict[str, float]]:
        """A decay length > 0 is the update's traced `decay_steps` (placeholder 1), so runs of
        different `train.updates` share one compiled update."""
        length = self.decay_length(updates)
        if length == 0:
            return dataclasses.replace(self, actor_lr_decay=0), {}
        return dataclasses.replace(self, actor_lr_decay=1), {"decay_steps": float(length)}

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

    batch: int = param(64, "Skills rolled out per update (B).", ge=2, cap=MAX_BATCH)
    policy_lr: float = param(3e-4, "PPO Adam learning rate of the policy and value MLPs.", gt=0)
    ppo_epochs: int = param(4, "PPO epochs per update.", ge=1)
    ppo_minibatches: int = param(4, "PPO minibatches per epoch.", ge=1)
    ppo_clip: float = param(0.2, "PPO ratio clip.", gt=0)
    gae_lambda: float = param(0.95, "GAE lambda (the skill's n steps, undiscounted).", ge=0, le=1)
    value_hidden: tuple[int, ...] = param(
        (64, 64), "Hidden widths of the value MLP V(s_t, c(z), t/n).", ge=1, cap=MAX_WIDTH
    )
    normalizer_samples: int = param(
        1024,
        "Random-action rollouts used to fit the observation normaliser.",
        ge=16,
        cap=MAX_SAMPLES,
    )


@dataclasses.dataclass(frozen=True, kw_only=True)
class VICConfig(_PPOSkillsConfig):
    """VIC (Gregor et al. 2016): π trained by PPO on log q(z|s_n) - log φ(z), q on the current π."""

    id = "vic"
    algorithm = "secli.algos.vic:VIC"

    policy_lr: float = param(
        1e-3,
        "PPO Adam learning rate of the policy and value MLPs (VIC's rate, swept on"
        " four_rooms_nav; the other PPO-trained methods default to 3e-4).",
        gt=0,
    )
    phi: float = param(0.0, "Fixed phi (log half-side of the skill cube).")
    posterior_hidden: tuple[int, ...] = param(
        (64, 64), "Hidden widths of the posterior MLP q_psi.", ge=1, cap=MAX_WIDTH
    )
    posterior_lr: float = param(1e-3, "Adam learning rate of the posterior.", gt=0)
    posterior_steps: int = param(2, "Posterior Adam steps per update (on its rollouts).", ge=1)


@dataclasses.dataclass(frozen=True, kw_only=True)
class GCRLConfig(_PPOSkillsConfig):
    """GCRL: π(s, g) trained by PPO on log N(g; s_n, goal_std²) with reachable goals g."""

    id = "gcrl"
    algorithm = "secli.algos.gcrl:GCRL"
    needs = {"reachable_goal": "a reachable-goal map"}
    elsewhere = "the paper uses RIG, method.id: rig, on QR"

    goal_std: float = param(0.5, "Std sigma_g of the fixed posterior N(g; s_n, sigma_g^2).", gt=0)

    def env_problems(self, env: Any) -> Iterator[tuple[str, str]]:
        """Also: a skill is a goal state, so skill_dim is the env's underlying_size."""
        yield from super().env_problems(env)
        if hasattr(env, "reachable_goal") and self.skill_dim != env.underlying_size:
            yield (
                "method.skill_dim",
                f"gcrl's skills are goal states of {env.id}: skill_dim must be"
                f" {env.underlying_size}",
            )


@dataclasses.dataclass(frozen=True, kw_only=True)
class RIGConfig(_PPOSkillsConfig):
    """RIG: a VAE on reachable observations, then GCRL towards latent goals from its prior."""

    id = "rig"
    algorithm = "secli.algos.rig:RIG"
    needs = {"reachable_observation": "the environment's reachable observations"}
    elsewhere = "use gcrl on four rooms"

    skill_dim: int = param(4, "Latent (goal) dimension d of the VAE.", ge=1, cap=MAX_SKILL_DIM)
    goal_std: float = param(
        0.2, "Std sigma_g of the fixed latent posterior N(z_g; mu_enc(s_n), sigma_g^2).", gt=0
    )
    vae_hidden: tuple[int, ...] = param(
        (64,), "Hidden widths of the VAE encoder and decoder.", ge=1, cap=MAX_WIDTH
    )
    vae_obs_std: float = param(0.1, "Std of the VAE's Gaussian pixel likelihood.", gt=0)
    vae_samples: int = param(
        20000, "Reachable observations in the VAE's dataset.", ge=16, cap=MAX_SAMPLES
    )
    vae_steps: int = param(5000, "VAE Adam steps at init.", ge=1)
    vae_batch: int = param(256, "VAE minibatch size.", ge=1, cap=MAX_BATCH)
    vae_lr: float = param(1e-3, "VAE Adam learning rate.", gt=0)


METHODS: dict[str, type[MethodConfig]] = {
    cls.id: cls for cls in (SkillsetEmpowermentConfig, VICConfig, GCRLConfig, RIGConfig)
}
"""Method id -> its config dataclass (the `method:` section is `id` plus that class's fields)."""
