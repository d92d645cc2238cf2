"""Variational Intrinsic Control (Gregor et al., 2016) as the paper frames it (§2.2, eq. 6–7).

The same skillset form as Skillset Empowerment: skills z = e^φ·u, u ~ U([-1, 1]^d), and actions
N(f_π(s, z), σ0²) from the skill-conditioned policy MLP f_π.  Here φ is fixed (`phi`; VIC's
uniform-prior variant has no learned skill-space size) and π is trained by PPO
(`secli.rl.ppo.Learner`) on the intrinsic reward

    r_n = log q_ψ(z | s_n) - log φ(z) = log N(u; q_ψ(s_n)) + d·log 2     (nats, at step n; 0 before)

with the posterior q_ψ trained by maximum likelihood on the rollouts of the CURRENT skillset —
the "existing empowerment" bound of eq. 7.  One update (one jitted function): B skills of n
steps from the single start state, their rewards scored by the posterior before it sees them
(the `mi_train` metric, a held-out training-time bound), a PPO update of π and of the value
function V(s_t, z, t/n), then `posterior_steps` Adam steps of the posterior on the batch.  The
policy's std is fixed at σ0, so the PPO policy and the evaluated skillset are the same thing.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import optax

from secli import posterior as post
from secli.nets import MLPSpec, init_mlp, mlp_apply
from secli.rl.ppo import Learner, Params, PPOSettings, Transition
from secli.skillset import LOG2, Normalizer, entropy_z, fit_normalizer


class VICState(NamedTuple):
    """Everything one VIC run carries from update to update (a pytree)."""

    policy: Params  # PPO parameters: actor = π [|π|], value MLP, log-std (fixed at log σ0)
    policy_opt: Any
    psi: jax.Array  # posterior [|ψ|]
    psi_opt: Any
    norm: Normalizer
    update: jax.Array  # int32 scalar


class VIC:
    """VIC for one environment and method config (`secli.config.VICConfig`); no I/O."""

    def __init__(self, env: Any, env_params: Any, hp: Any) -> None:
        self.env, self.env_params, self.hp = env, env_params, hp
        self.horizon = int(env_params.horizon)
        obs, d = env.observation_size, hp.skill_dim
        self.policy_spec = MLPSpec((obs + d, *hp.policy_hidden, env.action_size), "tanh")
        self.num_params = self.policy_spec.num_params
        self.learner = Learner(
            obs + d + 1,
            env.action_size,
            PPOSettings(
                num_envs=hp.batch,
                rollout_len=self.horizon,
                epochs=hp.ppo_epochs,
                minibatches=hp.ppo_minibatches,
                learning_rate=hp.policy_lr,
                gamma=1.0,
                gae_lambda=hp.gae_lambda,
                clip=hp.ppo_clip,
                hidden=hp.value_hidden,
                init_log_std=float(jnp.log(hp.sigma0)),
                learn_log_std=False,
            ),
            actor_inputs=obs + d,
            actor_hidden=hp.policy_hidden,
        )
        self.posterior_spec = post.posterior_spec(obs, d, hp.posterior_hidden)
        self.posterior_opt = optax.adam(hp.posterior_lr)

    def init(self, key: jax.Array) -> VICState:
        """Random policy π0 (as Skillset Empowerment's), fresh value function and posterior."""
        k_norm, k_pi, k_ppo, k_psi = jax.random.split(key, 4)
        pi0 = init_mlp(k_pi, self.policy_spec, out_scale=self.hp.policy_init_scale)
        policy, policy_opt = self.learner.init(k_ppo, actor=pi0)
        psi = post.init_posterior(k_psi, self.posterior_spec)
        norm = fit_normalizer(k_norm, self.env, self.env_params, self.hp.normalizer_samples)
        return VICState(policy, policy_opt, psi, self.posterior_opt.init(psi), norm, jnp.int32(0))

    def phi(self, state: VICState) -> jax.Array:
        return jnp.float32(self.hp.phi)

    def greedy(self, state: VICState) -> tuple[jax.Array, jax.Array]:
        """The skillset (φ scalar, π [|π|])."""
        return self.phi(state), state.policy.actor

    def policy_mean(self, pi: jax.Array, norm: Normalizer, obs: jax.Array, z: jax.Array):
        """f_π(s, z): action means [..., action_size] for obs [..., obs_size], z [..., d]."""
        return mlp_apply(self.policy_spec, pi, jnp.concatenate([norm(obs), z], axis=-1))

    def update(self, state: VICState, key: jax.Array) -> tuple[VICState, dict[str, jax.Array]]:
        """One VIC update; metrics: phi, h_z, mi_train (nats) and the PPO losses."""
        hp, env, p = self.hp, self.env, self.env_params
        k_u, k_roll, k_ppo = jax.random.split(key, 3)
        d, b, n = hp.skill_dim, hp.batch, self.horizon
        phi = self.phi(state)
        u = jax.random.uniform(k_u, (b, d), jnp.float32, -1.0, 1.0)
        z = jnp.exp(phi) * u
        obs0, env0 = env.reset(jax.random.PRNGKey(0), p)
        broadcast = jax.tree.map(lambda x: jnp.broadcast_to(x, (b,) + x.shape), (obs0, env0))

        def features(obs, t):
            time = jnp.full((b, 1), t / n, jnp.float32)
            return jnp.concatenate([state.norm(obs), z, time], axis=-1)

        def step(carry, xs):
            obs, env_state = carry
            t, k = xs
            k_a, k_env = jax.random.split(k)
            x = features(obs, t)
            action, log_prob, value = self.learner.sample(state.policy, x, k_a)
            obs, env_state, *_ = jax.vmap(env.step, (0, 0, 0, None))(
                jax.random.split(k_env, b), env_state, action, p
            )
            return (obs, env_state), (x, action, log_prob, value)

        (obs_n, _), (x, action, log_prob, value) = jax.lax.scan(
            step, broadcast, (jnp.arange(n), jax.random.split(k_roll, n))
        )
        s_n = state.norm(obs_n)
        reward_n = post.log_prob(self.posterior_spec, state.psi, s_n, u) + d * LOG2
        last = (jnp.arange(n) == n - 1)[:, None]
        batch = Transition(
            obs=x,
            action=action,
            log_prob=log_prob,
            value=value,
            reward=jnp.where(last, reward_n[None], 0.0),
            done=jnp.broadcast_to(last, (n, b)),
            episode_return=jnp.where(last, reward_n[None], 0.0),
            success=jnp.zeros((n, b), bool),
        )
        policy, policy_opt, losses = self.learner.learn(
            state.policy, state.policy_opt, batch, x[-1], k_ppo
        )
        psi, psi_opt = post.train_steps(
            self.posterior_spec,
            self.posterior_opt,
            state.psi,
            state.psi_opt,
            s_n,
            u,
            hp.posterior_steps,
        )
        new_state = VICState(policy, policy_opt, psi, psi_opt, state.norm, state.update + 1)
        metrics = {"phi": phi, "h_z": entropy_z(phi, d), "mi_train": reward_n.mean(), **losses}
        return new_state, metrics
