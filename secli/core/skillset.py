"""Skillsets (φ, π): skill sampling, log φ(z) and n-step skill rollouts from the start state.

φ is the log half-side of a uniform d-cube of skills (paper appendix E): z ~ U([-e^φ, e^φ]^d), so
log φ(z) = -d·(φ + log 2) and H(Z) = d·(φ + log 2) nats.  Skills are drawn as unit skills
u ~ U([-1, 1]^d) and scaled, z = e^φ·u, so that candidates with different φ share the same u
(common random numbers).  π is the flat weight vector of the policy MLP f_π(s, z) -> action mean;
actions are N(f_π(s, z), σ0²), then clipped or discretised by the environment.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from secli.core.nets import MLPSpec, Net, keypoint_spec

LOG2 = float(np.log(2.0))


def log_phi(phi: jax.Array, skill_dim: int) -> jax.Array:
    """log φ(z) of the uniform cube with log half-side `phi` (the same for every z in it), nats."""
    return -skill_dim * (phi + LOG2)


def entropy_z(phi: jax.Array, skill_dim: int) -> jax.Array:
    """H(Z) = -E log φ(z) = d·(φ + log 2), nats."""
    return -log_phi(phi, skill_dim)


class RolloutNoise(NamedTuple):
    """The randomness of B skill rollouts, shared by every candidate skillset in an update.

    u: unit skills [B, d]; env_keys: [n, B] PRNG keys of the environment; action_eps: standard
    normal action noise [n, B, action_size].
    """

    u: jax.Array
    env_keys: jax.Array
    action_eps: jax.Array


def sample_noise(key: jax.Array, batch: int, skill_dim: int, horizon: int, action_size: int):
    """Draw the common random numbers of `batch` skill rollouts of `horizon` steps."""
    k_u, k_env, k_eps = jax.random.split(key, 3)
    return RolloutNoise(
        u=jax.random.uniform(k_u, (batch, skill_dim), jnp.float32, -1.0, 1.0),
        env_keys=jax.random.split(k_env, horizon * batch).reshape(horizon, batch, -1),
        action_eps=jax.random.normal(k_eps, (horizon, batch, action_size), jnp.float32),
    )


class Normalizer(NamedTuple):
    """Affine observation normaliser: (obs - mean) / std, float32 [obs_size] each."""

    mean: jax.Array
    std: jax.Array

    def __call__(self, obs: jax.Array) -> jax.Array:
        return (obs - self.mean) / self.std


def rollout(
    env: Any,
    env_params: Any,
    mean_action: Callable[[jax.Array], jax.Array],
    noise: RolloutNoise,
    sigma0: float,
    num_candidates: int,
) -> tuple[jax.Array, jax.Array]:
    """Roll out `num_candidates` skillsets × B skills for n steps from the single start state.

    `mean_action(obs [C, B, obs_size]) -> [C, B, action_size]` is the policy mean (the skills are
    closed over).  Every candidate sees the same environment keys and action noise (common random
    numbers).  Returns the skill-terminating observations [C, B, obs_size] and underlying states
    [C, B, underlying_size].
    """
    (obs_n, state_n), _ = _scan_steps(
        env, env_params, mean_action, noise, sigma0, num_candidates, False
    )
    return obs_n, jax.vmap(jax.vmap(env.underlying))(state_n)


@functools.partial(
    jax.tree_util.register_dataclass,
    data_fields=["policy_mean", "phi"],
    meta_fields=["env", "env_params", "sigma0", "skill_dim"],
)
@dataclasses.dataclass(frozen=True)
class Skillset:
    """A skillset (φ, f_π) ready to roll out: what rollouts, evaluation, figures, downstream
    agents and benchmarks take.

    `policy_mean(obs [1, N, obs], z [N, d]) -> [1, N, action]`; `phi` the log half-side (scalar).
    A pytree: `policy_mean` (a `jax.tree_util.Partial` to trace its arrays) and `phi` are its
    leaves, the env, its params, σ0 and d are static.
    """

    env: Any
    env_params: Any
    policy_mean: Any
    phi: jax.Array
    sigma0: float
    skill_dim: int


class Samples(NamedTuple):
    """Rollouts of one skillset: unit skills u [N, d], skills z [N, d], s_n obs and underlying."""

    u: jax.Array
    z: jax.Array
    obs_n: jax.Array
    state_n: jax.Array


def sample_skillset(
    key: jax.Array, skillset: Skillset, num: int, u: jax.Array | None = None
) -> Samples:
    """Roll out `num` skills of `skillset` from the start state; `u` [num, d] fixes the unit
    skills (for repeated rollouts of the same skills), else they are drawn uniformly."""
    sk = skillset
    horizon = int(sk.env_params.horizon)
    noise = sample_noise(key, num, sk.skill_dim, horizon, sk.env.action_size)
    if u is not None:
        noise = noise._replace(u=u)
    z = jnp.exp(sk.phi) * noise.u
    policy = sk.policy_mean
    obs_n, state_n = rollout(sk.env, sk.env_params, lambda o: policy(o, z), noise, sk.sigma0, 1)
    return Samples(noise.u, z, obs_n[0], state_n[0])


def rollout_trajectory(
    env: Any,
    env_params: Any,
    mean_action: Callable[[jax.Array], jax.Array],
    noise: RolloutNoise,
    sigma0: float,
) -> tuple[jax.Array, jax.Array]:
    """Every step of B skill rollouts of one skillset, the start first: observations [n + 1, B,
    obs_size] and underlying states [n + 1, B, underlying_size].

    Same start, noise and steps as `rollout` with one candidate (`mean_action(obs [1, B,
    obs_size]) -> [1, B, action_size]`): the last step is its s_n for the same noise.
    """
    obs0, state0 = env.reset(jax.random.PRNGKey(0), env_params)
    _, (obs, states) = _scan_steps(env, env_params, mean_action, noise, sigma0, 1, True)
    under = jax.vmap(jax.vmap(env.underlying))(jax.tree_util.tree_map(lambda x: x[:, 0], states))
    start_obs = jnp.broadcast_to(obs0, (1,) + obs.shape[2:])
    start_under = jnp.broadcast_to(env.underlying(state0), (1,) + under.shape[1:])
    return jnp.concatenate([start_obs, obs[:, 0]]), jnp.concatenate([start_under, under])


def _scan_steps(
    env: Any,
    env_params: Any,
    mean_action: Callable[[jax.Array], jax.Array],
    noise: RolloutNoise,
    sigma0: float,
    num_candidates: int,
    record: bool,
) -> tuple[tuple[jax.Array, Any], tuple[jax.Array, Any] | None]:
    """The n steps of `rollout`: ((final obs [C, B, o], final env states), the (obs [n, C, B, o],
    env states) after each step if `record` else None)."""
    obs0, state0 = env.reset(jax.random.PRNGKey(0), env_params)
    batch = noise.u.shape[0]
    shape = (num_candidates, batch)

    def broadcast(x):
        return jnp.broadcast_to(x, shape + x.shape)

    step_one = jax.vmap(jax.vmap(env.step, (0, 0, 0, None)), (None, 0, 0, None))

    def body(carry, step_noise):
        obs, state = carry
        keys, eps = step_noise
        action = mean_action(obs) + sigma0 * eps
        obs, state, *_ = step_one(keys, state, action, env_params)
        return (obs, state), ((obs, state) if record else None)

    carry = (broadcast(obs0), jax.tree_util.tree_map(broadcast, state0))
    return jax.lax.scan(body, carry, (noise.env_keys, noise.action_eps))


def policy_spec(env: Any, hp: Any, condition_size: int) -> Net:
    """The policy network f_π([obs, condition]) -> action mean of method config `hp`: an MLP over
    the whole input (`hp.net: mlp`) or a keypoint network over the image with the condition (the
    skill or goal, `condition_size` values) fed to its head (`keypoint`)."""
    out = env.action_size
    if hp.net == "mlp":
        return MLPSpec((env.observation_size + condition_size, *hp.policy_hidden, out), "tanh")
    return keypoint_spec(
        env.image_shape,
        hp.keypoint_maps,
        condition_size,
        hp.policy_hidden,
        out,
        "tanh",
        hp.keypoint_sharpness,
    )


def image_posterior(env: Any, hp: Any) -> tuple[tuple[int, int, int], int, float] | None:
    """`posterior_spec`'s `image` argument for method config `hp`: None for `net: mlp`."""
    if hp.net == "mlp":
        return None
    return env.image_shape, hp.posterior_keypoint_maps, hp.keypoint_sharpness


def make_normalizer(key: jax.Array, env: Any, env_params: Any, hp: Any) -> Normalizer:
    """The observation normaliser of method config `hp`: fitted (`fit_normalizer`) for an MLP;
    the identity for a keypoint network, whose 1x1 convolution needs every pixel on one scale."""
    if hp.net == "mlp":
        return fit_normalizer(key, env, env_params, hp.normalizer_samples)
    size = env.observation_size
    return Normalizer(jnp.zeros(size, jnp.float32), jnp.ones(size, jnp.float32))


def fit_normalizer(key: jax.Array, env: Any, env_params: Any, samples: int) -> Normalizer:
    """Mean/std of skill-terminating observations of `samples` unit-Gaussian random-action
    rollouts from the start state (std floored at 1e-3)."""
    size = env.action_size
    noise = sample_noise(key, samples, 1, int(env_params.horizon), size)
    obs_n, _ = rollout(env, env_params, lambda o: jnp.zeros(o.shape[:-1] + (size,)), noise, 1.0, 1)
    return Normalizer(obs_n[0].mean(0), jnp.maximum(obs_n[0].std(0), 1e-3))
