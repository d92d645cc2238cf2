"""Proximal Policy Optimization (Schulman et al., 2017), one jitted iteration, purejaxrl style.

A Gaussian policy N(f_actor(obs), diag(e^{2·log_std})) with a state-independent learned log-std
and a separate value MLP, trained with the clipped surrogate objective, GAE(λ) advantages
(normalised per minibatch), a squared-error value loss and global-norm gradient clipping.  The
environment is a `DecisionEnv`; PPO runs `num_envs` copies of it and resets an episode when it
ends.  Episode ends (success or time limit) are treated as terminal: the decision environments
put the remaining time in the observation, so the time limit is part of the state.

    ppo = PPO(env, PPOSettings())
    state = ppo.init(key)
    state, metrics = jax.jit(ppo.iteration)(state, key)   # one rollout + update
    params = state.params

`Learner` is the update alone (parameters, GAE, clipped-surrogate epochs), for algorithms that
collect their own transitions (VIC).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import optax

from secli.core.gaussian import HALF_LOG_2PI, diagonal_log_density
from secli.core.nets import MLPSpec, Net, init_mlp, mlp_apply


class DecisionEnv(NamedTuple):
    """A functional episodic environment: what PPO acts in.

    reset(key) -> (obs float32 [obs_size], state); step(key, state, action float32
    [action_size]) -> (obs, state, reward scalar, done bool, success bool).  Observations are
    already normalised.
    """

    obs_size: int
    action_size: int
    reset: Callable[[jax.Array], tuple[jax.Array, Any]]
    step: Callable[[jax.Array, Any, jax.Array], tuple[jax.Array, Any, jax.Array, jax.Array, Any]]


class PPOSettings(NamedTuple):
    """PPO hyperparameters (the common defaults of PPO implementations, e.g. purejaxrl)."""

    num_envs: int = 64
    rollout_len: int = 8  # decisions per environment per iteration
    epochs: int = 4
    minibatches: int = 4
    learning_rate: float = 3e-4
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip: float = 0.2
    entropy_coef: float = 0.0
    value_coef: float = 0.5
    max_grad_norm: float = 0.5
    hidden: tuple[int, ...] = (64, 64)
    init_log_std: float = 0.0
    learn_log_std: bool = True  # False: the policy's std stays e^init_log_std


class Params(NamedTuple):
    """Policy parameters: actor MLP [.], value MLP [.], log-std [action_size]."""

    actor: jax.Array
    critic: jax.Array
    log_std: jax.Array


class PPOState(NamedTuple):
    """Training state: parameters, optimiser state, and the `num_envs` running episodes."""

    params: Params
    opt_state: Any
    env_state: Any
    obs: jax.Array  # [num_envs, obs_size]
    episode_return: jax.Array  # [num_envs], return so far of the running episodes


class Transition(NamedTuple):
    obs: jax.Array
    action: jax.Array
    log_prob: jax.Array
    value: jax.Array
    reward: jax.Array
    done: jax.Array
    episode_return: jax.Array  # return of the episode including this step
    success: jax.Array


def gaussian_log_prob(x: jax.Array, mean: jax.Array, log_std: jax.Array) -> jax.Array:
    """log N(x; mean, e^{2 log_std}) summed over the last axis."""
    z = (x - mean) * jnp.exp(-log_std)
    return diagonal_log_density(z, log_std)


class Learner:
    """The PPO update for observations [obs_size] and actions [action_size].

    The actor sees the first `actor_inputs` observation entries (default all), the value MLP all
    of them, so a value can condition on what the policy must not (e.g. elapsed time).  The
    actor's hidden widths are `actor_hidden` (default `settings.hidden`, as the value MLP's), or
    `actor_spec` gives the whole actor network (e.g. a keypoint network).
    """

    def __init__(
        self,
        obs_size: int,
        action_size: int,
        settings: PPOSettings,
        actor_inputs: int | None = None,
        actor_hidden: tuple[int, ...] | None = None,
        actor_spec: Net | None = None,
    ) -> None:
        self.s = settings
        self.actor_inputs = obs_size if actor_inputs is None else actor_inputs
        hidden = settings.hidden if actor_hidden is None else actor_hidden
        if actor_spec is None:
            actor_spec = MLPSpec((self.actor_inputs, *hidden, action_size), "tanh")
        self.actor_spec = actor_spec
        self.critic_spec = MLPSpec((obs_size, *settings.hidden, 1), "tanh")
        self.optimizer = optax.chain(
            optax.clip_by_global_norm(settings.max_grad_norm), optax.adam(settings.learning_rate)
        )

    def init(self, key: jax.Array, actor: jax.Array | None = None) -> tuple[Params, Any]:
        """(fresh parameters, optimiser state); `actor` replaces the small random actor."""
        k_a, k_c = jax.random.split(key)
        params = Params(
            actor=self.actor_spec.init(k_a, out_scale=0.01) if actor is None else actor,
            critic=init_mlp(k_c, self.critic_spec),
            log_std=jnp.full(self.actor_spec.out_size, self.s.init_log_std, jnp.float32),
        )
        return params, self.optimizer.init(params)

    def act(self, params: Params, obs: jax.Array) -> jax.Array:
        """The deterministic (mean) action [..., action_size] for obs [..., obs_size]."""
        return self.actor_spec.apply(params.actor, obs[..., : self.actor_inputs])

    def value(self, params: Params, obs: jax.Array) -> jax.Array:
        """V(obs) [...]."""
        return mlp_apply(self.critic_spec, params.critic, obs)[..., 0]

    def sample(self, params: Params, obs: jax.Array, key: jax.Array):
        """(action, its log-probability, V(obs)) for obs [..., obs_size]."""
        mean = self.act(params, obs)
        action = mean + jnp.exp(params.log_std) * jax.random.normal(key, mean.shape)
        return action, gaussian_log_prob(action, mean, params.log_std), self.value(params, obs)

    def learn(
        self, params: Params, opt_state: Any, batch: Transition, last_obs: jax.Array, key: jax.Array
    ) -> tuple[Params, Any, dict[str, jax.Array]]:
        """GAE on `batch` [T, E, ...] (bootstrapped from V(last_obs [E, obs])), then the epochs."""
        advantages, targets = self._gae(params, batch, last_obs)
        return self._update(params, opt_state, batch, advantages, targets, key)

    def _gae(self, params: Params, batch: Transition, last_obs: jax.Array):
        s = self.s

        def body(carry, t):
            gae, next_value = carry
            live = 1.0 - t.done.astype(jnp.float32)
            delta = t.reward + s.gamma * next_value * live - t.value
            gae = delta + s.gamma * s.gae_lambda * live * gae
            return (gae, t.value), gae

        init = (jnp.zeros_like(batch.value[0]), self.value(params, last_obs))
        _, advantages = jax.lax.scan(body, init, batch, reverse=True)
        return advantages, advantages + batch.value

    def _update(self, params, opt_state, batch, advantages, targets, key):
        s = self.s
        flat = jax.tree.map(lambda x: x.reshape((-1,) + x.shape[2:]), (batch, advantages, targets))
        size = flat[1].shape[0]
        mb = size // s.minibatches

        def loss_fn(p, b, adv, tgt):
            mean = self.act(p, b.obs)
            log_std = p.log_std if s.learn_log_std else jax.lax.stop_gradient(p.log_std)
            log_prob = gaussian_log_prob(b.action, mean, log_std)
            ratio = jnp.exp(log_prob - b.log_prob)
            adv = (adv - adv.mean()) / (adv.std() + 1e-8)
            surrogate = jnp.minimum(
                ratio * adv, jnp.clip(ratio, 1 - s.clip, 1 + s.clip) * adv
            ).mean()
            value_loss = 0.5 * jnp.mean((self.value(p, b.obs) - tgt) ** 2)
            entropy = jnp.sum(log_std + 0.5 + HALF_LOG_2PI)
            total = -surrogate + s.value_coef * value_loss - s.entropy_coef * entropy
            return total, (value_loss, entropy)

        def minibatch(carry, idx):
            p, o = carry
            part = jax.tree.map(lambda x: x[idx], flat)
            (loss, aux), g = jax.value_and_grad(loss_fn, has_aux=True)(p, *part)
            updates, o = self.optimizer.update(g, o, p)
            return (optax.apply_updates(p, updates), o), (loss, *aux)

        def epoch(carry, k):
            perm = jax.random.permutation(k, size)[: mb * s.minibatches]
            return jax.lax.scan(minibatch, carry, perm.reshape(s.minibatches, mb))

        (params, opt_state), (loss, value_loss, entropy) = jax.lax.scan(
            epoch, (params, opt_state), jax.random.split(key, s.epochs)
        )
        return (
            params,
            opt_state,
            {"loss": loss.mean(), "value_loss": value_loss.mean(), "entropy": entropy.mean()},
        )


class PPO:
    """PPO on one `DecisionEnv`: its episodes, reset when they end, and the `Learner` update."""

    def __init__(
        self, env: DecisionEnv, settings: PPOSettings, actor_spec: Net | None = None
    ) -> None:
        """`actor_spec`: the policy network (`Learner`; default an MLP of `settings.hidden`)."""
        self.env, self.s = env, settings
        self.learner = Learner(env.obs_size, env.action_size, settings, actor_spec=actor_spec)
        self.act = self.learner.act

    def init(self, key: jax.Array) -> PPOState:
        """Fresh parameters (small actor output layer) and `num_envs` freshly reset episodes."""
        k_p, k_env = jax.random.split(key)
        params, opt_state = self.learner.init(k_p)
        obs, env_state = jax.vmap(self.env.reset)(jax.random.split(k_env, self.s.num_envs))
        return PPOState(params, opt_state, env_state, obs, jnp.zeros(self.s.num_envs, jnp.float32))

    def iteration(self, state: PPOState, key: jax.Array) -> tuple[PPOState, dict[str, jax.Array]]:
        """Collect `rollout_len` steps in each of `num_envs` episodes, then update.

        Metrics (scalars): `return` and `success` — mean return and success rate of the episodes
        that ended in this rollout (NaN if none did) — `episodes` (how many ended), the losses.
        """
        k_roll, k_update = jax.random.split(key)
        state, batch = self._rollout(state, k_roll)
        params, opt_state, losses = self.learner.learn(
            state.params, state.opt_state, batch, state.obs, k_update
        )
        ended = jnp.sum(batch.done)
        per_episode = jnp.where(ended > 0, 1.0 / jnp.maximum(ended, 1), jnp.nan)
        metrics = {
            "return": jnp.sum(batch.episode_return * batch.done) * per_episode,
            "success": jnp.sum(batch.success * batch.done) * per_episode,
            "episodes": ended.astype(jnp.float32),
            **losses,
        }
        return state._replace(params=params, opt_state=opt_state), metrics

    def _rollout(self, state: PPOState, key: jax.Array) -> tuple[PPOState, Transition]:
        env, n = self.env, self.s.num_envs

        def step(carry, k):
            params, env_state, obs, ep_ret = carry
            k_a, k_s, k_r = jax.random.split(k, 3)
            action, log_prob, value = self.learner.sample(params, obs, k_a)
            next_obs, next_state, reward, done, success = jax.vmap(env.step)(
                jax.random.split(k_s, n), env_state, action
            )
            reset_obs, reset_state = jax.vmap(env.reset)(jax.random.split(k_r, n))
            next_state = jax.tree.map(
                lambda r, s: jnp.where(done.reshape((n,) + (1,) * (s.ndim - 1)), r, s),
                reset_state,
                next_state,
            )
            next_obs = jnp.where(done[:, None], reset_obs, next_obs)
            ep_ret = ep_ret + reward
            t = Transition(obs, action, log_prob, value, reward, done, ep_ret, success)
            return (params, next_state, next_obs, jnp.where(done, 0.0, ep_ret)), t

        carry = (state.params, state.env_state, state.obs, state.episode_return)
        (_, env_state, obs, ep_ret), batch = jax.lax.scan(
            step, carry, jax.random.split(key, self.s.rollout_len)
        )
        return state._replace(env_state=env_state, obs=obs, episode_return=ep_ret), batch

    def evaluate(
        self, params: Params, key: jax.Array, episodes: int, max_steps: int
    ) -> dict[str, jax.Array]:
        """Mean return and success rate of `episodes` episodes of the deterministic policy.

        `max_steps` must be at least the environment's episode length.
        """
        env = self.env
        obs, env_state = jax.vmap(env.reset)(jax.random.split(key, episodes))

        def step(carry, k):
            obs, env_state, ret, ended, succeeded = carry
            obs2, env_state2, reward, done, success = jax.vmap(env.step)(
                jax.random.split(k, episodes), env_state, self.act(params, obs)
            )
            live = ~ended
            return (
                obs2,
                env_state2,
                ret + jnp.where(live, reward, 0.0),
                ended | done,
                succeeded | (live & success),
            ), None

        init = (
            obs,
            env_state,
            jnp.zeros(episodes),
            jnp.zeros(episodes, bool),
            jnp.zeros(episodes, bool),
        )
        (_, _, ret, ended, succeeded), _ = jax.lax.scan(
            step, init, jax.random.split(jax.random.fold_in(key, 1), max_steps)
        )
        return {
            "return": ret.mean(),
            "success": succeeded.mean(),
            "ended": ended.mean(),
        }
