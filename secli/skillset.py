"""Skillsets (φ, π): skill sampling, log φ(z) and n-step skill rollouts from the start state.

φ is the log half-side of a uniform d-cube of skills (paper appendix E): z ~ U([-e^φ, e^φ]^d), so
log φ(z) = -d·(φ + log 2) and H(Z) = d·(φ + log 2) nats.  Skills are drawn as unit skills
u ~ U([-1, 1]^d) and scaled, z = e^φ·u, so that candidates with different φ share the same u
(common random numbers).  π is the flat weight vector of the policy MLP f_π(s, z) -> action mean;
actions are N(f_π(s, z), σ0²), then clipped or discretised by the environment.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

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
        return (obs, state), None

    carry = (broadcast(obs0), jax.tree_util.tree_map(broadcast, state0))
    (obs_n, state_n), _ = jax.lax.scan(body, carry, (noise.env_keys, noise.action_eps))
    return obs_n, jax.vmap(jax.vmap(env.underlying))(state_n)
