"""Agents for downstream tasks: a hierarchical agent over a learned skillset, and a flat one.

Paper appendix E: the higher-level policy outputs a skill z = e^φ·tanh(a) in the skillset's cube
[-e^φ, e^φ]^d (`skill_from_action`), and the skill-conditioned policy f_π then runs for n
primitive steps with its action noise σ0, exactly as during skill learning.  The flat agent
chooses primitive actions itself, executed with the same N(0, σ0²) actuator noise the skills
have (so neither agent acts more precisely than the other; the domain then clips).  Both are
`DecisionEnv`s for `secli.core.ppo`, with the same task (`secli.core.tasks`), episode length
(`skills_per_episode` times n primitive steps) and observation: the domain's normalised
observation, the task's observed goal (`Task.observe_goal`), and the fraction of the
episode's decisions taken.  A task may advance its goal (a sequence of goals) as it rewards.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

from secli.core.ppo import DecisionEnv
from secli.core.tasks import Task


class AgentState(NamedTuple):
    """The running episode: the domain state and observation, the goal, decisions taken."""

    env_state: Any
    obs: jax.Array  # raw domain observation [obs_size]
    goal: jax.Array  # [goal_size], the task's state (`secli.core.tasks.Task`)
    t: jax.Array  # int32, decisions taken


def skill_from_action(action: jax.Array, phi: jax.Array) -> jax.Array:
    """The skill z = e^φ·tanh(a) [..., d] chosen by a higher-level action a [..., d]."""
    return jnp.exp(phi) * jnp.tanh(action)


class _Episodes:
    """Reset and observation shared by both agents (`limit` decisions per episode)."""

    def __init__(
        self, env: Any, env_params: Any, task: Task, normalize: Callable, limit: int
    ) -> None:
        self.env, self.env_params, self.task = env, env_params, task
        self.normalize, self.limit = normalize, limit
        self.obs_size = env.observation_size + task.observed_size + 1

    def observe(self, st: AgentState) -> jax.Array:
        goal = self.task.observe_goal(st.goal, self.env_params)
        used = (st.t / self.limit).astype(jnp.float32)[None]
        return jnp.concatenate([self.normalize(st.obs), goal, used])

    def reset(self, key: jax.Array) -> tuple[jax.Array, AgentState]:
        k_env, k_goal = jax.random.split(key)
        obs, env_state = self.env.reset(k_env, self.env_params)
        st = AgentState(
            env_state, obs, self.task.sample_goal(k_goal, self.env_params), jnp.int32(0)
        )
        return self.observe(st), st

    def primitive(self, key: jax.Array, st: AgentState, action: jax.Array):
        """One primitive step: (state after it, its task reward, success)."""
        obs, env_state, *_ = self.env.step(key, st.env_state, action, self.env_params)
        reward, success, goal = self.task.step_reward(action, env_state, st.goal, self.env_params)
        return st._replace(env_state=env_state, obs=obs, goal=goal), reward, success


def skill_agent_env(
    env: Any,
    env_params: Any,
    task: Task,
    normalize: Callable[[jax.Array], jax.Array],
    skill_action: Callable[[jax.Array, jax.Array], jax.Array],
    phi: jax.Array,
    skill_dim: int,
    sigma0: float,
    skills_per_episode: int,
) -> DecisionEnv:
    """The hierarchical agent's environment: one d-dim decision = one skill of n steps.

    `skill_action(obs [obs_size], z [d]) -> mean action [action_size]` is the learned f_π.
    Rewards after a success within the skill are not counted (the episode ends there).
    """
    ep = _Episodes(env, env_params, task, normalize, skills_per_episode)
    n = int(env_params.horizon)

    def step(key, st, action):
        z = skill_from_action(action, phi)

        def body(carry, k):
            st, ret, succeeded = carry
            k_eps, k_env = jax.random.split(k)
            eps = jax.random.normal(k_eps, (env.action_size,), jnp.float32)
            st, r, success = ep.primitive(k_env, st, skill_action(st.obs, z) + sigma0 * eps)
            return (st, ret + jnp.where(succeeded, 0.0, r), succeeded | success), None

        init = (st, jnp.float32(0.0), jnp.bool_(False))
        (st, ret, succeeded), _ = jax.lax.scan(body, init, jax.random.split(key, n))
        r_end, success_end, goal = task.skill_end_reward(st.env_state, st.goal, env_params)
        st = st._replace(goal=goal, t=st.t + 1)
        success = succeeded | success_end
        done = success | (st.t >= skills_per_episode)
        return ep.observe(st), st, ret + jnp.where(succeeded, 0.0, r_end), done, success

    return DecisionEnv(ep.obs_size, skill_dim, ep.reset, step)


def flat_agent_env(
    env: Any,
    env_params: Any,
    task: Task,
    normalize: Callable[[jax.Array], jax.Array],
    sigma0: float,
    skills_per_episode: int,
) -> DecisionEnv:
    """The flat agent's environment: one decision = one primitive action (plus σ0 noise)."""
    n = int(env_params.horizon)
    ep = _Episodes(env, env_params, task, normalize, skills_per_episode * n)

    def step(key, st, action):
        k_eps, k_env = jax.random.split(key)
        eps = jax.random.normal(k_eps, (env.action_size,), jnp.float32)
        st, reward, success = ep.primitive(k_env, st, action + sigma0 * eps)
        st = st._replace(t=st.t + 1)
        r_end, success_end, goal = task.skill_end_reward(st.env_state, st.goal, env_params)
        skill_end = st.t % n == 0
        st = st._replace(goal=jnp.where(skill_end, goal, st.goal))
        success = success | (skill_end & success_end)
        reward = reward + jnp.where(skill_end, r_end, 0.0)
        done = success | (st.t >= skills_per_episode * n)
        return ep.observe(st), st, reward, done, success

    return DecisionEnv(ep.obs_size, env.action_size, ep.reset, step)
