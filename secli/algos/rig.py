"""Reinforcement learning with Imagined Goals (Nair et al., 2018) as the paper uses it (appendix F).

At init a VAE (`secli.core.vae`) is fitted to a dataset of reachable observations the environment
generates (`env.reachable_observation`: every cell equally likely, a fresh QR background each).
GCRL then runs in its latent space: goals are drawn from the VAE prior N(0, I) — as the probit
z_g = Φ⁻¹((u + 1)/2) of a unit skill u ~ U([-1, 1]^d), a one-to-one map, so the common evaluation
of I(U; S_n) measures I(Z_g; S_n) — the policy f_π(s, z_g) is trained by PPO
(`secli.algos.ppo_skills`), and the reward is RIG's latent goal-reaching objective written as a
fixed posterior around the encoded skill-terminating state:

    r(s_n, z_g) = log N(z_g; μ_enc(s_n), σ_g² I) - log N(z_g; 0, I)     (nats)

The VAE stays fixed after init (its loss curve's last value is logged as `vae_loss`).
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from secli.algos.ppo_skills import PPOSkills, SkillsState
from secli.core.gaussian import HALF_LOG_2PI
from secli.core.skillset import Normalizer, image_posterior
from secli.core.vae import VAE, train_vae

_EDGE = 1e-6  # keeps the probit finite at u = ±1


def latent_goal(u: jax.Array) -> jax.Array:
    """The prior-distributed latent goal Φ⁻¹((u + 1)/2) [..., d] of unit skills u [..., d]."""
    return jax.scipy.special.ndtri(jnp.clip((u + 1.0) / 2.0, _EDGE, 1.0 - _EDGE))


class RIG(PPOSkills):
    """RIG for an environment with `reachable_observation` and `secli.config.RIGConfig`."""

    def __init__(self, env: Any, env_params: Any, hp: Any) -> None:
        if not hasattr(env, "reachable_observation"):
            raise ValueError(f"rig needs reachable observations, which {env.id} does not provide")
        self.condition_size = hp.skill_dim
        super().__init__(env, env_params, hp)
        image = image_posterior(env, hp)  # net: keypoint -> the posteriors' keypoint encoder
        self.vae = VAE(env.observation_size, hp.skill_dim, hp.vae_hidden, hp.vae_obs_std, image)

    def condition(self, norm: Normalizer, z: jax.Array) -> jax.Array:
        return latent_goal(z)

    def reward(self, state: SkillsState, obs_n: jax.Array, z: jax.Array) -> jax.Array:
        vae_params, _ = state.extra
        goal = latent_goal(z)
        mean, _ = self.vae.encode(vae_params, obs_n)
        sigma = self.hp.goal_std
        log_q = -0.5 * ((goal - mean) / sigma) ** 2 - np.log(sigma) - HALF_LOG_2PI
        log_p = -0.5 * goal**2 - HALF_LOG_2PI
        return jnp.sum(log_q - log_p, axis=-1)

    def init_extra(self, key: jax.Array, norm: Normalizer) -> Any:
        """(VAE params, final training loss): the VAE fitted to reachable observations."""
        hp = self.hp
        k_data, k_fit = jax.random.split(key)
        keys = jax.random.split(k_data, hp.vae_samples)
        data = jax.vmap(self.env.reachable_observation, (0, None))(keys, self.env_params)
        params, losses = train_vae(self.vae, k_fit, data, hp.vae_steps, hp.vae_batch, hp.vae_lr)
        return params, jnp.mean(losses[-100:])

    def learn(self, state: SkillsState, obs_n: jax.Array, z: jax.Array, key: jax.Array) -> Any:
        return state.extra

    def update(self, state: SkillsState, key: jax.Array) -> tuple[SkillsState, dict]:
        state, metrics = super().update(state, key)
        return state, {**metrics, "vae_loss": state.extra[1]}
