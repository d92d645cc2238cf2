"""The samples behind `secli visualize`'s figures (pure JAX; the drawing is in `secli.run`)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp

from secli.core import posterior as post
from secli.core.evaluate import EvalSettings, fit_posterior, posterior_image
from secli.core.skillset import rollout_trajectory, sample_noise

SKILLS, ROLLOUTS, POSTERIOR_SAMPLES = 4, 12, 5  # the paper's H(S_n|Z) and H(Z|S_n) figures


def figure_sampler(
    env: Any, env_params: Any, algo: Any, skill_dim: int, sigma0: float, num: int
) -> Callable[[jax.Array, Any], dict[str, jax.Array]]:
    """The jitted `(key, algorithm state) -> arrays` of a skillset's figures: `start` [U],
    `state_n` [num, U], `rep_state_n` [4, 12, U], `z` [4, d], `post_z` [4, 5, d], `frames`
    [4, n + 1, obs] and `phi` [] (U = underlying size).  The greedy skillset is built from the
    traced state.  All rollouts share one scan (as `secli.core.skillset.sample_skillset` draws
    them): the `num` i.i.d. skills first, then 12 of each of the 4 skills; a fresh posterior is
    fitted on the first."""
    d, rep = skill_dim, SKILLS * ROLLOUTS

    @jax.jit
    def compute(key: jax.Array, state: Any) -> dict[str, jax.Array]:
        phi, pi = algo.greedy(state)
        k_noise, k_u, k_fit, k_post = jax.random.split(key, 4)
        noise = sample_noise(k_noise, num + rep, d, int(env_params.horizon), env.action_size)
        u4 = jax.random.uniform(k_u, (SKILLS, d), jnp.float32, -1.0, 1.0)
        noise = noise._replace(u=noise.u.at[num:].set(jnp.repeat(u4, ROLLOUTS, axis=0)))
        u, z = noise.u, jnp.exp(phi) * noise.u

        def mean_action(obs):
            return algo.policy_mean(pi, state.norm, obs, z[None])

        obs, states = rollout_trajectory(env, env_params, mean_action, noise, sigma0)
        settings = EvalSettings(image=posterior_image(env))
        n_train = int(num * settings.train_fraction)  # the rest validates: no test split here
        spec, psi, norm = fit_posterior(
            k_fit, obs[-1, :num], u[:num], settings, slice(0, n_train), slice(n_train, num)
        )
        x = norm(obs[-1, num:].reshape(SKILLS, ROLLOUTS, -1)[:, :POSTERIOR_SAMPLES])
        mean, log_std = post.gaussian(spec, psi, x)
        post_u = mean + jnp.exp(log_std) * jax.random.normal(k_post, mean.shape)
        return {
            "start": states[0, 0],
            "state_n": states[-1, :num],
            "rep_state_n": states[-1, num:].reshape(SKILLS, ROLLOUTS, -1),
            "z": z[num::ROLLOUTS],
            "post_z": jnp.exp(phi) * post_u,
            "frames": jnp.swapaxes(obs[:, num::ROLLOUTS], 0, 1),
            "phi": phi,
        }

    return compute
