"""The `hier_policy` stage: downstream agents over a run's skillset (paper appendix E).

Three PPO agents learn the same task (`secli.core.tasks`) for the same number of primitive steps:
`trained` chooses skills of the run's latest skillset, `untrained` skills of its update-0
skillset, `flat` primitive actions.  Writes into OUT (default `RUN_DIR/hier/<task>/`):

    summary.json   per agent: final success rate and return of the deterministic policy over
                   `eval_episodes` episodes, and the training curve (per iteration: primitive
                   steps so far, mean return and success rate of the episodes that ended)
    curves.png     success rate and return against primitive steps, one line per agent
    policies/      orbax checkpoint of the three agents' parameters {agent: Params}
"""

from __future__ import annotations

import json
import math
import shutil
import time
from pathlib import Path
from typing import Any

import jax
import numpy as np
import orbax.checkpoint as ocp

from secli.core.hier import flat_agent_env, skill_agent_env
from secli.core.ppo import PPO, DecisionEnv, PPOSettings
from secli.core.tasks import known_tasks, resolve_task
from secli.errors import UserError
from secli.run.run_dir import Skillset, load_skillset

AGENTS = ("trained", "untrained", "flat")


def hier_policy_run(
    target: str | Path,
    *,
    task: str | None = None,
    iterations: int | None = None,
    seed: int = 0,
    out: str | Path | None = None,
    log: Any = print,
) -> dict[str, Any]:
    """Train and compare the three agents on a run's skillsets; returns the summary record.

    `task`/`iterations` default to the run's `hier_policy` section; `log(line)` reports progress.
    """
    sk = load_skillset(target)
    cfg = sk.cfg
    hp = cfg.hier_policy
    chosen = resolve_task(cfg.env.id, hp.task if task is None else task)
    if chosen is None:
        known = known_tasks(cfg.env.id)
        raise UserError(f"--task {task or hp.task}: not a task of {cfg.env.id}; {known}")
    iterations = hp.iterations if iterations is None else iterations
    out = Path(out) if out is not None else sk.run_dir / "hier" / chosen.name
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out}: is a file; give a directory")
    n = int(sk.compiled.env_params.horizon)
    settings = PPOSettings(
        num_envs=hp.num_envs,
        rollout_len=hp.rollout_skills,
        epochs=hp.epochs,
        minibatches=hp.minibatches,
        learning_rate=hp.learning_rate,
        hidden=hp.hidden,
        entropy_coef=hp.entropy_coef,
        init_log_std=hp.init_log_std,
    )
    envs = {
        "trained": _skill_env(sk, chosen, hp.skills_per_episode),
        "untrained": _skill_env(load_skillset(sk.run_dir, 0), chosen, hp.skills_per_episode),
        "flat": flat_agent_env(
            sk.compiled.env,
            sk.compiled.env_params,
            chosen,
            sk.state.norm,
            cfg.method.sigma0,
            hp.skills_per_episode,
        ),
    }
    steps_per_iteration = hp.num_envs * hp.rollout_skills * n
    summary: dict[str, Any] = {
        "run_dir": str(sk.run_dir),
        "update": sk.update,
        "task": chosen.qualified_name,
        "seed": seed,
        "iterations": iterations,
        "primitive_steps": iterations * steps_per_iteration,
        "skills_per_episode": hp.skills_per_episode,
        "skill_steps": n,
        "agents": {},
    }
    policies = {}
    for i, (name, env) in enumerate(envs.items()):
        flat = name == "flat"
        agent_settings = settings._replace(rollout_len=settings.rollout_len * (n if flat else 1))
        start = time.perf_counter()
        params, curve, final = _train_agent(
            env,
            agent_settings,
            jax.random.PRNGKey(seed + 1000 * i),
            iterations,
            hp.eval_episodes,
            hp.skills_per_episode * (n if flat else 1),
        )
        policies[name] = params
        summary["agents"][name] = {
            "success": final["success"],
            "return": final["return"],
            "train_s": time.perf_counter() - start,
            "curve": [
                {"primitive_steps": (k + 1) * steps_per_iteration, **point}
                for k, point in enumerate(curve)
            ],
        }
        log(f"hier-policy: {name} agent trained ({summary['agents'][name]['train_s']:.0f} s)")
    out.mkdir(parents=True, exist_ok=True)
    _save_policies(out / "policies", policies)
    summary["figure"] = str(_plot(summary, out / "curves.png"))
    (out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n", encoding="utf-8")
    summary["summary"] = str(out / "summary.json")
    return summary


def _skill_env(sk: Skillset, task: Any, skills_per_episode: int) -> DecisionEnv:
    algo, hp = sk.compiled.algo, sk.cfg.method

    def skill_action(obs: jax.Array, z: jax.Array) -> jax.Array:
        return algo.policy_mean(sk.pi, sk.state.norm, obs, z)

    return skill_agent_env(
        sk.compiled.env,
        sk.compiled.env_params,
        task,
        sk.state.norm,
        skill_action,
        sk.phi,
        hp.skill_dim,
        hp.sigma0,
        skills_per_episode,
    )


def _train_agent(env, settings, key, iterations, episodes, max_steps):
    """(params, curve [per iteration {return, success}], final {return, success})."""
    ppo = PPO(env, settings)
    k_init, k_train, k_eval = jax.random.split(key, 3)

    @jax.jit
    def train(k_init, k_train):
        state, metrics = jax.lax.scan(
            ppo.iteration, ppo.init(k_init), jax.random.split(k_train, iterations)
        )
        return state.params, metrics, ppo.evaluate(state.params, k_eval, episodes, max_steps)

    params, metrics, final = train(k_init, k_train)
    curve = [
        {"return": _number(r), "success": _number(s)}
        for r, s in zip(np.asarray(metrics["return"]), np.asarray(metrics["success"]), strict=True)
    ]
    return params, curve, {k: float(v) for k, v in final.items() if k != "ended"}


def _number(x: Any) -> float | None:
    """A JSON-able float (None for NaN: no episode ended in that iteration)."""
    return None if math.isnan(float(x)) else float(x)


def _save_policies(path: Path, policies: dict[str, Any]) -> None:
    path = path.resolve()  # orbax needs an absolute path
    if path.exists():
        shutil.rmtree(path)
    checkpointer = ocp.StandardCheckpointer()
    checkpointer.save(path, policies)
    checkpointer.wait_until_finished()
    checkpointer.close()


def _plot(summary: dict[str, Any], path: Path) -> Path:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 4), layout="constrained")
    axes = fig.subplots(1, 2)
    for name, agent in summary["agents"].items():
        x = [p["primitive_steps"] for p in agent["curve"]]
        for ax, key in zip(axes, ("success", "return"), strict=True):
            y = [np.nan if p[key] is None else p[key] for p in agent["curve"]]
            ax.plot(x, y, label=f"{name} (deterministic eval {agent[key]:.2f})")
    for ax, label in zip(axes, ("success rate", "episode return"), strict=True):
        ax.set_xlabel("primitive environment steps")
        ax.set_ylabel(f"{label} (training episodes)")
        ax.grid(alpha=0.3)
        ax.legend()
    fig.suptitle(
        f"{summary['task']}: hierarchical agent over skillset update {summary['update']}"
        f" vs untrained skillset vs flat PPO"
    )
    fig.savefig(path, dpi=100)
    return path
