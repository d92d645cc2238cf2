"""Goal-conditioned RL with a fixed posterior (paper §2.2, appendix F), four-rooms domains.

The agent is handed the distribution of reachable states as its goal distribution (appendix F):
a unit skill u ~ U([-1, 1]^d) is mapped one-to-one onto a reachable state g = goal(u), uniform
over the union of the four rooms (navigation: the agent's position; pick-and-place: agent and
object positions in one shared room).  The policy f_π(s, g) is trained by PPO
(`secli.algos.ppo_skills`) on the fixed-posterior bound

    r(s_n, u) = log N(g; s_n, σ_g² I) - log p(g)     (nats; p uniform on the reachable set)

so `mi_train` is GCRL's own variational bound on I(Z; S_n).  φ = 0 (z = u); the common evaluation
then measures I(U; S_n) = I(G; S_n), as goal(·) is a bijection.

The map, per coordinate pair with room sign s = ±1 (u ≥ 0 -> +): the agent coordinate is
g = s·(c - h) + 2h·u, the object's g = s_agent·c + h·u (c = room_centre, h = room_half).
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from secli.algos.ppo_skills import PPOSkills, SkillsState
from secli.skillset import Normalizer

GOAL_DOMAINS = ("four_rooms_nav", "four_rooms_pnp")
_HALF_LOG_2PI = 0.5 * float(np.log(2 * np.pi))


def reachable_goal(env_id: str, u: jax.Array, params: Any) -> jax.Array:
    """The reachable state g [..., d] of unit skills u [..., d] (see the module docstring)."""
    c, h = params.room_centre, params.room_half
    sign = jnp.where(u[..., :2] >= 0, 1.0, -1.0)
    agent = sign * (c - h) + 2 * h * u[..., :2]
    if env_id == "four_rooms_nav":
        return agent
    return jnp.concatenate([agent, sign * c + h * u[..., 2:]], axis=-1)


def log_goal_density(env_id: str, params: Any) -> float:
    """log p(g) of the uniform reachable-goal distribution (the map's log-Jacobian subtracted)."""
    h = params.room_half
    log_jacobian = 2 * np.log(2 * h) + (0.0 if env_id == "four_rooms_nav" else 2 * np.log(h))
    d = 2 if env_id == "four_rooms_nav" else 4
    return float(-d * np.log(2.0) - log_jacobian)


class GCRL(PPOSkills):
    """GCRL for one four-rooms environment and method config (`secli.config.GCRLConfig`)."""

    def __init__(self, env: Any, env_params: Any, hp: Any) -> None:
        if env.id not in GOAL_DOMAINS:
            raise ValueError(f"gcrl has reachable-goal maps for {GOAL_DOMAINS}, not {env.id}")
        self.condition_size = env.observation_size
        super().__init__(env, env_params, hp)
        self.log_p_goal = log_goal_density(env.id, env_params)

    def condition(self, norm: Normalizer, z: jax.Array) -> jax.Array:
        return norm(reachable_goal(self.env.id, z, self.env_params))

    def reward(self, state: SkillsState, obs_n: jax.Array, z: jax.Array) -> jax.Array:
        goal = reachable_goal(self.env.id, z, self.env_params)
        sigma = self.hp.goal_std
        log_q = -0.5 * ((goal - obs_n) / sigma) ** 2 - np.log(sigma) - _HALF_LOG_2PI
        return jnp.sum(log_q, axis=-1) - self.log_p_goal

    def init_extra(self, key: jax.Array, norm: Normalizer) -> Any:
        return ()

    def learn(self, state: SkillsState, obs_n: jax.Array, z: jax.Array, key: jax.Array) -> Any:
        return ()
