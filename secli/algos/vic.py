"""Variational Intrinsic Control (Gregor et al., 2016) as the paper frames it (§2.2, eq. 6–7).

The skill-conditioned policy f_π(s, z) is trained by PPO (`secli.algos.ppo_skills`) on

    r(s_n, z) = log q_ψ(z | s_n) - log φ(z) = log N(u; q_ψ(s_n)) + d·log 2     (nats, u = z/e^φ)

with the posterior q_ψ trained by maximum likelihood (`posterior_steps` Adam steps per update)
on the rollouts of the CURRENT skillset — the "existing empowerment" bound of eq. 7.  φ is fixed
(`phi`): VIC's uniform-prior variant has no learned skill-space size.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import optax

from secli.algos.ppo_skills import PPOSkills, SkillsState
from secli.core import posterior as post
from secli.core.skillset import LOG2, Normalizer, image_posterior


class VIC(PPOSkills):
    """VIC for one environment and method config (`secli.config.VICConfig`); no I/O."""

    def __init__(self, env: Any, env_params: Any, hp: Any) -> None:
        self.condition_size = hp.skill_dim
        self.phi_value = hp.phi
        super().__init__(env, env_params, hp)
        self.posterior_spec = post.posterior_spec(
            env.observation_size, hp.skill_dim, hp.posterior_hidden, image_posterior(env, hp)
        )
        self.posterior_opt = optax.adam(hp.posterior_lr)

    def condition(self, norm: Normalizer, z: jax.Array) -> jax.Array:
        return z

    def reward(self, state: SkillsState, obs_n: jax.Array, z: jax.Array) -> jax.Array:
        psi, _ = state.extra
        u = z / jnp.exp(self.phi_value)
        return post.log_prob(self.posterior_spec, psi, state.norm(obs_n), u) + z.shape[-1] * LOG2

    def init_extra(self, key: jax.Array, norm: Normalizer) -> Any:
        psi = post.init_posterior(key, self.posterior_spec)
        return psi, self.posterior_opt.init(psi)

    def learn(self, state: SkillsState, obs_n: jax.Array, z: jax.Array, key: jax.Array) -> Any:
        psi, psi_opt = state.extra
        u = z / jnp.exp(self.phi_value)
        return post.train_steps(
            self.posterior_spec,
            self.posterior_opt,
            psi,
            psi_opt,
            state.norm(obs_n),
            u,
            self.hp.posterior_steps,
        )
