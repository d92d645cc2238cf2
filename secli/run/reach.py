"""The `reach` stage: zero-shot goal reaching over a checkpoint's skillset (`secli.core.reach`).

Goals come from the domain's goal space (`Env.goal_space`).  Each goal is mapped to a skill by
every chooser the run allows, all executed with the same environment and action noise:

    training   the method's own map from an end observation to its skill: Skillset
               Empowerment's base posterior ψ, VIC's posterior, RIG's VAE encoder (its latent
               goal), or GCRL's goal-conditioned policy (the goal state as its goal)
    fresh      a posterior q(u | g) fitted afresh to the skillset's rollouts with the goal each
               achieved as input (the evaluation protocol's early-stopped fit)
    random     uniform skills of the skillset, whatever the goal
    oracle     the best of M skills of the skillset, each rolled out R times, per goal

`success_rate` and `mean_distance` are the training chooser's where the method has one, else the
fresh posterior's (`default` names it).  Nothing is written into the run directory.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp

from secli.config.fields import check_product
from secli.core import posterior as post
from secli.core import reach as rc
from secli.core.evaluate import EvalSettings
from secli.core.skillset import sample_skillset
from secli.errors import UserError
from secli.run.run_dir import CHECKPOINTS, LoadedSkillset, load_skillset

TRAINING_CHOOSER = {
    "skillset_empowerment": "its base posterior psi on the goal's end observations",
    "vic": "its posterior on the goal's end observations",
    "rig": "its VAE encoder's latent goal of the goal's end observations",
    "gcrl": "its goal-conditioned policy, the goal's first end observation as its goal",
}
"""method id -> what the `training` chooser of its runs is."""


def reach_run(
    target: str | Path,
    *,
    step: int | None = None,
    goals: int = 1000,
    seed: int = 0,
    oracle_skills: int = 1024,
    oracle_rollouts: int = 8,
) -> dict[str, Any]:
    """Zero-shot goal reaching of a run's skillset (its latest checkpoint, or `step`): the
    result record (see `secli reach --help`)."""
    check_product("--oracle-skills", oracle_skills, "--oracle-rollouts", oracle_rollouts)
    sk = load_skillset(target, step)
    env, params = sk.compiled.env, sk.compiled.env_params
    goal_space = env.goal_space()
    if goal_space is None:
        raise UserError(
            f"{sk.cfg.env.id} declares no goal space, so its goals cannot be drawn; an"
            " environment gets `secli reach` by returning a secli.envs.GoalSpace from"
            " goal_space()"
        )
    hp = sk.cfg.method
    training = _training_chooser(sk)
    settings = EvalSettings(samples=sk.cfg.eval.samples, repeats=1)
    skillset = sk.skillset

    @jax.jit
    def measure(key: jax.Array) -> dict[str, rc.Outcome]:
        k_goal, k_obs, k_fresh, k_fit, k_rand, k_oracle, k_exec = jax.random.split(key, 7)
        g = rc.sample_goals(k_goal, goal_space, params, goals)
        smp = sample_skillset(k_fresh, skillset, settings.samples)
        fresh = rc.fit_goal_posterior(k_fit, goal_space, params, smp, settings)
        skills = {
            "fresh": fresh.skills(g),
            "random": rc.random_skills(k_rand, goals, hp.skill_dim),
            "oracle": rc.oracle_skills(
                k_oracle,
                skillset,
                goal_space,
                g,
                oracle_skills,
                oracle_rollouts,
            ),
        }
        if training is not None:
            skills["training"] = training(rc.goal_observations(k_obs, goal_space, params, g))
        # The same environment and action noise for every chooser (common random numbers).
        return {
            name: rc.score(
                goal_space,
                params,
                g,
                rc.execute(k_exec, skillset, u),
            )
            for name, u in skills.items()
        }

    outcomes = jax.device_get(measure(jax.random.PRNGKey(seed)))
    default = "training" if training is not None else "fresh"
    record: dict[str, Any] = {
        "name": sk.cfg.name,
        "env": sk.cfg.env.id,
        "method": hp.id,
        "update": sk.update,
        "checkpoint": str(sk.run_dir / CHECKPOINTS / str(sk.update)),
        "goals": goals,
        "seed": seed,
        "tolerance": goal_space.tolerance,
        "distance_units": goal_space.units,
        "default": default,
        "training_chooser": TRAINING_CHOOSER.get(hp.id),
        "fresh_samples": settings.samples,
        "oracle_skills": oracle_skills,
        "oracle_rollouts": oracle_rollouts,
        "phi": float(sk.phi),
    }
    record.update(_rates("", outcomes[default]))
    for name, prefix in (("training", "_training_posterior"), ("fresh", "_fresh_posterior")):
        record.update(_rates(prefix, outcomes.get(name)))
    record.update(_rates("random_", outcomes["random"], before=True))
    record.update(_rates("oracle_", outcomes["oracle"], before=True))
    return record


def _rates(affix: str, outcome: rc.Outcome | None, before: bool = False) -> dict[str, Any]:
    """success_rate, its binomial standard error and mean_distance, named with `affix` before
    (random_success_rate) or after (success_rate_fresh_posterior); None without an outcome."""

    def name(key: str) -> str:
        return f"{affix}{key}" if before else f"{key}{affix}"

    if outcome is None:
        return {name(k): None for k in ("success_rate", "success_stderr", "mean_distance")}
    rate = float(outcome.success.mean())
    n = outcome.success.shape[0]
    return {
        name("success_rate"): rate,
        name("success_stderr"): math.sqrt(rate * (1 - rate) / n),
        name("mean_distance"): float(outcome.distance.mean()),
    }


def _training_chooser(sk: LoadedSkillset) -> Callable[[jax.Array], jax.Array] | None:
    """The method's own map from goal observations [N, K, o] to unit skills [N, d], or None
    for a method that keeps none (`TRAINING_CHOOSER`)."""
    algo, state, method = sk.compiled.algo, sk.state, sk.cfg.method.id

    def flat(fn: Callable[[jax.Array], jax.Array]) -> Callable[[jax.Array], jax.Array]:
        """fn over observations [M, o] -> [M, d], applied to [N, K, o] and mixed over K."""

        def choose(obs: jax.Array) -> jax.Array:
            n, k = obs.shape[:2]
            return rc.mixture_mean(fn(obs.reshape(n * k, -1)).reshape(n, k, -1))

        return choose

    if method == "skillset_empowerment":
        return flat(lambda o: post.gaussian(algo.post_spec, state.psi, state.norm(o))[0])
    if method == "vic":
        psi = state.extra[0]
        return flat(lambda o: post.gaussian(algo.posterior_spec, psi, state.norm(o))[0])
    if method == "rig":
        vae_params = state.extra[0]
        return flat(lambda o: 2.0 * jax.scipy.special.ndtr(algo.vae.encode(vae_params, o)[0]) - 1)
    if method == "gcrl":  # its goal is reachable_goal(u): the goal state's own unit skill
        params = sk.compiled.env_params
        return lambda obs: jnp.clip(sk.compiled.env.reachable_skill(obs[:, 0], params), -1, 1)
    return None
