"""Skill-conditioned policies trained by PPO on a reward at the skill's end: the baselines' base.

VIC (`secli.algos.vic`), GCRL (`secli.algos.gcrl`) and RIG (`secli.algos.rig`) share the
skillset form of Skillset Empowerment — unit skills u ~ U([-1, 1]^d), skills z = e^φ·u with a
fixed φ, actions N(f_π(s, c(z)), σ0²) — and differ in the policy's conditioning c(z) and in the
reward r(s_n, z) given at step n (0 before), which is each method's variational bound on
I(Z; S_n) per sample (nats).  One update (one jitted function): B skills of n steps from the
single start state, scored by the method's posterior BEFORE it learns from them (`mi_train`, a
held-out training-time bound), one PPO update (`secli.core.ppo.Learner`) of π and of the value
V(s_t, c(z), t/n), then the method's own learning step (`learn`).  The policy's std is fixed at
σ0, so the PPO policy and the evaluated skillset are the same thing.

A subclass sets `condition_size` and implements `condition`, `reward`, `init_extra`, `learn`.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

from secli.core.nets import init_policy
from secli.core.ppo import Learner, Params, PPOSettings, Transition
from secli.core.skillset import Normalizer, entropy_z, make_normalizer, policy_spec


class SkillsState(NamedTuple):
    """Everything one run carries from update to update (a pytree)."""

    policy: Params  # PPO parameters: actor = π [|π|], value MLP, log-std (fixed at log σ0)
    policy_opt: Any
    extra: Any  # the method's own state (its posterior, VAE, ...)
    norm: Normalizer
    update: jax.Array  # int32 scalar


class PPOSkills:
    """Base of the PPO-trained baselines for one environment and method config `hp`; no I/O.

    `hp` needs skill_dim, policy_hidden, policy_init_scale, policy_skill_gain, sigma0, batch,
    policy_lr, ppo_epochs, ppo_minibatches, ppo_clip, gae_lambda, value_hidden,
    normalizer_samples, net, keypoint_maps, keypoint_sharpness, posterior_keypoint_maps.
    """

    condition_size: int  # size of c(z)

    def __init__(self, env: Any, env_params: Any, hp: Any) -> None:
        self.env, self.env_params, self.hp = env, env_params, hp
        self.horizon = int(env_params.horizon)
        obs, c = env.observation_size, self.condition_size
        self.policy_spec = policy_spec(env, hp, c)
        self.num_params = self.policy_spec.num_params
        settings = PPOSettings(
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
        )
        self.learner = Learner(
            obs + c + 1,
            env.action_size,
            settings,
            actor_inputs=obs + c,
            actor_spec=self.policy_spec,
        )

    # ------------------------------------------------------------------------ method hooks
    phi_value: float = 0.0  # fixed φ

    def condition(self, norm: Normalizer, z: jax.Array) -> jax.Array:
        """The policy's conditioning c(z) [..., condition_size] of skills z [..., d]."""
        raise NotImplementedError

    def reward(self, state: SkillsState, obs_n: jax.Array, z: jax.Array) -> jax.Array:
        """The per-sample bound r(s_n, z) [B] (nats) for raw s_n [B, obs], skills z [B, d]."""
        raise NotImplementedError

    def init_extra(self, key: jax.Array, norm: Normalizer) -> Any:
        """The method's own initial state."""
        raise NotImplementedError

    def learn(self, state: SkillsState, obs_n: jax.Array, z: jax.Array, key: jax.Array) -> Any:
        """The method's own learning step on this update's rollouts; returns the new extra."""
        raise NotImplementedError

    # ------------------------------------------------------------------------------- skillset
    def init(self, key: jax.Array) -> SkillsState:
        """Random policy π0 (drawn as Skillset Empowerment's), fresh value function and extra."""
        k_norm, k_pi, k_ppo, k_extra = jax.random.split(key, 4)
        hp = self.hp
        pi0 = init_policy(  # inputs: [norm(obs), c(z)]
            k_pi, self.policy_spec, self.condition_size, hp.policy_init_scale, hp.policy_skill_gain
        )
        policy, policy_opt = self.learner.init(k_ppo, actor=pi0)
        norm = make_normalizer(k_norm, self.env, self.env_params, self.hp)
        return SkillsState(policy, policy_opt, self.init_extra(k_extra, norm), norm, jnp.int32(0))

    def greedy(self, state: SkillsState) -> tuple[jax.Array, jax.Array]:
        """The skillset (φ scalar, π [|π|])."""
        return jnp.float32(self.phi_value), state.policy.actor

    def policy_mean(self, pi: jax.Array, norm: Normalizer, obs: jax.Array, z: jax.Array):
        """f_π(s, c(z)): action means [..., action_size] for obs [..., obs_size], z [..., d]."""
        c = jnp.broadcast_to(self.condition(norm, z), obs.shape[:-1] + (self.condition_size,))
        return self.policy_spec.apply(pi, jnp.concatenate([norm(obs), c], axis=-1))

    def update(self, state: SkillsState, key: jax.Array) -> tuple[SkillsState, dict]:
        """One update; metrics: phi, h_z, mi_train (nats) and the PPO losses."""
        hp, env, p = self.hp, self.env, self.env_params
        k_u, k_roll, k_ppo, k_learn = jax.random.split(key, 4)
        d, b, n = hp.skill_dim, hp.batch, self.horizon
        phi = jnp.float32(self.phi_value)
        z = jnp.exp(phi) * jax.random.uniform(k_u, (b, d), jnp.float32, -1.0, 1.0)
        c = self.condition(state.norm, z)
        obs0, env0 = env.reset(jax.random.PRNGKey(0), p)
        start = jax.tree.map(lambda x: jnp.broadcast_to(x, (b,) + x.shape), (obs0, env0))

        def step(carry, xs):
            obs, env_state = carry
            t, k = xs
            k_a, k_env = jax.random.split(k)
            time = jnp.full((b, 1), t / n, jnp.float32)
            x = jnp.concatenate([state.norm(obs), c, time], axis=-1)
            action, log_prob, value = self.learner.sample(state.policy, x, k_a)
            obs, env_state, *_ = jax.vmap(env.step, (0, 0, 0, None))(
                jax.random.split(k_env, b), env_state, action, p
            )
            return (obs, env_state), (x, action, log_prob, value)

        (obs_n, _), (x, action, log_prob, value) = jax.lax.scan(
            step, start, (jnp.arange(n), jax.random.split(k_roll, n))
        )
        reward_n = self.reward(state, obs_n, z)
        last = jnp.broadcast_to((jnp.arange(n) == n - 1)[:, None], (n, b))
        reward = jnp.where(last, reward_n[None], 0.0)
        batch = Transition(x, action, log_prob, value, reward, last, reward, jnp.zeros_like(last))
        policy, policy_opt, losses = self.learner.learn(
            state.policy, state.policy_opt, batch, x[-1], k_ppo
        )
        extra = self.learn(state, obs_n, z, k_learn)
        new_state = SkillsState(policy, policy_opt, extra, state.norm, state.update + 1)
        metrics = {"phi": phi, "h_z": entropy_z(phi, d), "mi_train": reward_n.mean(), **losses}
        return new_state, metrics
