"""Goal-conditioned RL with a fixed posterior (paper §2.2, appendix F), four-rooms domains.

The agent is handed the distribution of reachable states as its goal distribution (appendix F):
a unit skill u ~ U([-1, 1]^d) is mapped one-to-one onto a reachable state g = goal(u), uniform
over the union of the four rooms (navigation: the agent's position; pick-and-place: agent and
object positions in one shared room).  The policy f_π(s, g) is trained by PPO
(`secli.algos.ppo_skills`) on the fixed-posterior bound

    r(s_n, u) = log N(g; s_n, σ_g² I) - log p(g)     (nats; p uniform on the reachable set)

so `mi_train` is GCRL's own variational bound on I(Z; S_n).  φ = 0 (z = u); the common evaluation
then measures I(U; S_n) = I(G; S_n), as goal(·) is a bijection.

The map (`env.reachable_goal`, secli.envs.four_rooms), per coordinate pair with room sign
s = ±1 (u ≥ 0 -> +): the agent coordinate is g = s·(c - h) + 2h·u, the object's
g = s_agent·c + h·u (c = room_centre, h = room_half).
"""

from __future__ import annotations

from typing import Any

import jax
import numpy as np

from secli.algos.ppo_skills import PPOSkills, SkillsState
from secli.core.gaussian import diagonal_log_density
from secli.core.skillset import Normalizer


class GCRL(PPOSkills):
    """GCRL for an environment with a reachable-goal map (`env.reachable_goal`, the four-rooms
    domains) and `secli.config.GCRLConfig`."""

    def __init__(self, env: Any, env_params: Any, hp: Any) -> None:
        if not hasattr(env, "reachable_goal"):
            raise ValueError(f"gcrl needs a reachable-goal map (env.reachable_goal); {env.id}")
        self.condition_size = env.observation_size
        super().__init__(env, env_params, hp)
        self.log_p_goal = env.log_goal_density(env_params)

    def condition(self, norm: Normalizer, z: jax.Array) -> jax.Array:
        return norm(self.env.reachable_goal(z, self.env_params))

    def reward(self, state: SkillsState, obs_n: jax.Array, z: jax.Array) -> jax.Array:
        goal = self.env.reachable_goal(z, self.env_params)
        sigma = self.hp.goal_std
        return diagonal_log_density((goal - obs_n) / sigma, np.log(sigma)) - self.log_p_goal

    def init_extra(self, key: jax.Array, norm: Normalizer) -> Any:
        return ()

    def learn(self, state: SkillsState, obs_n: jax.Array, z: jax.Array, key: jax.Array) -> Any:
        return ()
