"""Zero-shot goal reaching: a skillset's skills chosen for goals, executed and scored.

A domain's goal space (`secli.envs.base.GoalSpace`) says what a goal is and when it is reached.
For N goals drawn from it, a skill chooser maps each goal to a unit skill u ∈ [-1, 1]^d (the
skill is z = e^φ·u); the skill then runs once for n primitive steps from the start state, with
the policy's σ0 action noise and the environment's own noise, and its end state is scored
against the goal (success, distance).  Skill choosers:

- through a posterior q(u | s_n): the mean of the mixture (1/K)·Σ_k q(u | o_k) over the K equally
  likely end observations o_k the goal denotes (`GoalSpace.observations`), i.e. the average of
  the K posterior means, clipped into the cube (`mixture_mean`);
- through a fresh posterior q(u | g) fitted to the skillset's rollouts by the evaluation
  protocol's early-stopped maximum likelihood (`secli.core.evaluate.fit_posterior`) with the goal
  each rollout achieved, g(s_n), as its input (`fit_goal_posterior`): a goal is then exactly
  the posterior's input, whatever the goal leaves free;
- random: u ~ U[-1, 1]^d, whatever the goal (`random_skills`);
- the oracle (`oracle_skills`): M unit skills drawn uniformly, each rolled out R times; per goal
  the skill with the most of its R rollouts reaching the goal, ties broken by the smallest mean
  distance over the R rollouts.  Its chosen skill is then executed afresh like every other, so
  its score is not inflated by picking on the rollouts that scored it.

No I/O; every function is jit-able.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

from secli.core import posterior as post
from secli.core.evaluate import EvalSettings, fit_posterior
from secli.core.skillset import Samples, Skillset, sample_skillset


class Outcome(NamedTuple):
    """Per goal: whether the executed skill reached it (bool [N]) and its distance [N]."""

    success: jax.Array
    distance: jax.Array


def sample_goals(key: jax.Array, goal_space: Any, env_params: Any, num: int) -> jax.Array:
    """`num` goals of the goal space: float32 [num, g]."""
    keys = jax.random.split(key, num)
    return jax.vmap(goal_space.sample_goal, (0, None))(keys, env_params)


def goal_observations(
    key: jax.Array, goal_space: Any, env_params: Any, goals: jax.Array
) -> jax.Array:
    """The K end observations each goal denotes: [N, K, observation_size]."""
    keys = jax.random.split(key, goals.shape[0])
    return jax.vmap(goal_space.observations, (0, 0, None))(keys, goals, env_params)


def mixture_mean(means: jax.Array) -> jax.Array:
    """The mean of an equal mixture of posteriors over a goal's K observations, clipped into the
    skill cube: means [N, K, d] -> unit skills [N, d]."""
    return jnp.clip(means.mean(axis=1), -1.0, 1.0)


def random_skills(key: jax.Array, num: int, skill_dim: int) -> jax.Array:
    """Unit skills drawn uniformly, whatever the goal: [num, d]."""
    return jax.random.uniform(key, (num, skill_dim), jnp.float32, -1.0, 1.0)


def execute(key: jax.Array, skillset: Skillset, u: jax.Array) -> jax.Array:
    """Run unit skills u [N, d] of `skillset` once each from the start state: end underlying
    states [N, s]."""
    return sample_skillset(key, skillset, u.shape[0], u=u).state_n


def score(goal_space: Any, env_params: Any, goals: jax.Array, state_n: jax.Array) -> Outcome:
    """Goals [N, g] against the end underlying states [N, s] that tried them."""
    achieved = goal_space.goal_of(state_n, env_params)
    distance = goal_space.distance(goals, achieved, env_params)
    return Outcome(distance <= goal_space.tolerance, distance)


def oracle_skills(
    key: jax.Array,
    skillset: Skillset,
    goal_space: Any,
    goals: jax.Array,
    skills: int,
    rollouts: int,
) -> jax.Array:
    """Per goal, the best of `skills` uniformly drawn unit skills, each rolled out `rollouts`
    times (most rollouts reaching the goal, then smallest mean distance): [N, d]."""
    k_u, k_roll = jax.random.split(key)
    u = random_skills(k_u, skills, skillset.skill_dim)
    state_n = execute(k_roll, skillset, jnp.repeat(u, rollouts, axis=0))
    params = skillset.env_params
    achieved = goal_space.goal_of(state_n, params).reshape(skills, rollouts, -1)

    def best(goal: jax.Array) -> jax.Array:
        distance = goal_space.distance(goal, achieved, params)  # [M, R]
        hits = jnp.mean(distance <= goal_space.tolerance, axis=1)
        mean_distance = jnp.mean(distance, axis=1)
        return jnp.argmin(jnp.where(hits == hits.max(), mean_distance, jnp.inf))

    return u[jax.lax.map(best, goals)]


class GoalPosterior(NamedTuple):
    """A posterior q(u | g) over goals fitted by `fit_goal_posterior`."""

    spec: Any
    psi: jax.Array
    norm: Any

    def skills(self, goals: jax.Array) -> jax.Array:
        """Its means for goals [N, g], clipped into the skill cube: unit skills [N, d]."""
        mean, _ = post.gaussian(self.spec, self.psi, self.norm(goals))
        return jnp.clip(mean, -1.0, 1.0)


def fit_goal_posterior(
    key: jax.Array, goal_space: Any, env_params: Any, samples: Samples, settings: EvalSettings
) -> GoalPosterior:
    """A fresh MLP posterior q(u | g(s_n)) on the skillset's rollouts `samples`, early-stopped
    as the evaluation protocol's (train / validation split of `settings`)."""
    goals = goal_space.goal_of(samples.state_n, env_params)
    n = goals.shape[0]
    n_train = int(n * settings.train_fraction)
    n_val = int(n * settings.val_fraction)
    train, val = slice(0, n_train), slice(n_train, n_train + n_val)
    spec, psi, norm = fit_posterior(
        key, goals, samples.u, settings._replace(image=None), train, val
    )
    return GoalPosterior(spec, psi, norm)
