"""The `hier_policy` stage: downstream agents over a run's skillset (paper appendix E).

PPO agents learn the same task (`secli.core.tasks`) for the same number of primitive steps:
`trained` chooses skills of the run's latest skillset, `untrained` skills of its update-0
skillset, `vic` (when a VIC run of the same domain is given) skills of that run's latest
skillset, `flat` primitive actions.  Each agent trains once per PPO seed.  On a domain with
images (`hier_policy.net: auto`) every agent's policy is a keypoint network over the raw image,
as the skills' policies are.  Writes into OUT
(default `RUN_DIR/hier/<task>/`):

    summary.json   per agent: final success rate and return of the deterministic policy over
                   `eval_episodes` episodes (mean over the seeds, and per seed), and the
                   training curve (per iteration: primitive steps so far, mean return and
                   success rate of the episodes that ended; mean over the seeds, and per seed)
    curves.png     success rate and return against primitive steps, one line per agent (the
                   mean over the seeds, the band their range)
    policies/      orbax checkpoint of the agents' parameters: {agent: Params} for one seed,
                   {agent: {seed-S: Params}} for several

through `secli.run.files.OutputFolder`: an OUT the user names also gets its manifest
`.secli-outputs.json`, and a file or folder of these names there that secli did not write is
never replaced.
"""

from __future__ import annotations

import contextlib
import json
import logging
import math
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import jax
import numpy as np
import orbax.checkpoint as ocp

from secli.core.hier import flat_agent_env, skill_agent_env
from secli.core.nets import KeypointSpec, keypoint_spec
from secli.core.ppo import PPO, DecisionEnv, PPOSettings
from secli.core.tasks import known_tasks, resolve_task
from secli.errors import UserError
from secli.run.files import OutputFolder, remove, replace, temporary
from secli.run.run_dir import LoadedSkillset, load_skillset

AGENTS = ("trained", "untrained", "flat", "vic")
"""Agent names, in their seed-offset order (agent i trains with PRNG key seed + 1000·i)."""
OUTPUTS = ("policies", "curves.png", "summary.json")
"""What a call writes into its output folder."""


def hier_policy_run(
    target: str | Path,
    *,
    task: str | None = None,
    iterations: int | None = None,
    seed: int | list[int] = 0,
    vic: str | Path | None = None,
    out: str | Path | None = None,
    log: Any = print,
    force: bool = False,
) -> dict[str, Any]:
    """Train and compare the agents on a run's skillsets; returns the summary record.

    `task`/`iterations` default to the run's `hier_policy` section; `seed` is one PPO seed or a
    list of them; `vic` a VIC run directory of the same domain (adds the `vic` agent);
    `log(line)` reports progress.  Before anything trains, the output folder is refused if it
    holds a file of the result's names that secli did not write, or (unless `force`) an earlier
    result, or cannot be written.  The new result replaces the earlier one only once all its
    files are written whole; a failed or interrupted call leaves no partial file.
    """
    seeds = [seed] if isinstance(seed, int) else list(dict.fromkeys(seed))
    sk = load_skillset(target)
    cfg = sk.cfg
    hp = cfg.hier_policy
    chosen = resolve_task(cfg.env.id, hp.task if task is None else task)
    if chosen is None:
        known = known_tasks(cfg.env.id)
        raise UserError(f"--task {task or hp.task}: not a task of {cfg.env.id}; {known}")
    iterations = hp.iterations if iterations is None else iterations
    default = sk.run_dir / "hier" / chosen.name
    out = Path(out) if out is not None else default
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out}: is a file; give a directory")
    folder = OutputFolder(out, owned=out.resolve() == default.resolve())
    folder.check(OUTPUTS, replace_earlier=force, what="hier-policy")
    vic_sk = None if vic is None else _vic_skillset(vic, sk)
    skills = chosen.skills_per_episode or hp.skills_per_episode  # the task's, else the run's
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
    image_shape = sk.compiled.env.image_shape
    keypoint = hp.net == "keypoint" or (hp.net == "auto" and image_shape is not None)
    # A keypoint network reads the raw image (its convolution needs every pixel on one scale).
    normalize = _identity if keypoint else sk.state.norm
    envs = {
        "trained": _skill_env(sk, chosen, skills, normalize),
        "untrained": _skill_env(load_skillset(sk.run_dir, 0), chosen, skills, normalize),
        "flat": flat_agent_env(
            sk.compiled.env,
            sk.compiled.env_params,
            chosen,
            normalize,
            cfg.method.sigma0,
            skills,
        ),
    }
    if vic_sk is not None:
        envs["vic"] = _skill_env(vic_sk, chosen, skills, normalize)
    steps_per_iteration = hp.num_envs * hp.rollout_skills * n
    summary: dict[str, Any] = {
        "run_dir": str(sk.run_dir),
        "env": cfg.env.id,
        "method": cfg.method.id,
        "update": sk.update,
        "task": chosen.qualified_name,
        "seed": seeds[0],
        "seeds": seeds,
        "iterations": iterations,
        "primitive_steps": iterations * steps_per_iteration,
        "skills_per_episode": skills,
        "skill_steps": n,
        "vic_run_dir": None if vic_sk is None else str(vic_sk.run_dir),
        "vic_update": None if vic_sk is None else vic_sk.update,
        "agents": {},
    }
    policies: dict[str, Any] = {}
    for name, env in envs.items():
        flat = name == "flat"
        agent_settings = settings._replace(rollout_len=settings.rollout_len * (n if flat else 1))
        runs, params_of = [], {}
        actor = _keypoint_actor(cfg, env, image_shape, hp.hidden) if keypoint else None
        train = _trainer(
            env,
            agent_settings,
            iterations,
            hp.eval_episodes,
            skills * (n if flat else 1),
            actor_spec=actor,
        )
        for s in seeds:
            start = time.perf_counter()
            params, curve, final = train(jax.random.PRNGKey(s + 1000 * AGENTS.index(name)))
            params_of[f"seed-{s}"] = params
            runs.append(
                {"seed": s, **final, "train_s": time.perf_counter() - start, "curve": curve}
            )
            log(
                f"hier-policy: {name} agent, seed {s}: success {final['success']:.3f}"
                f" ({runs[-1]['train_s']:.0f} s)"
            )
        policies[name] = params_of[f"seed-{seeds[0]}"] if len(seeds) == 1 else params_of
        summary["agents"][name] = _agent_summary(runs, steps_per_iteration)
    summary["figure"] = str(out / "curves.png")
    text = json.dumps(summary, indent=1) + "\n"
    folder.write(
        {
            "policies": lambda tmp: _save_policies(tmp, policies),
            "curves.png": lambda tmp: _plot(summary, tmp),
            "summary.json": lambda tmp: tmp.write_text(text, encoding="utf-8"),
        }
    )
    summary["summary"] = str(out / "summary.json")
    return summary


def _vic_skillset(vic: str | Path, sk: LoadedSkillset) -> LoadedSkillset:
    """The VIC run's latest skillset, refused unless it is VIC on the same domain and n."""
    other = load_skillset(vic)
    if other.cfg.method.id != "vic":
        raise UserError(f"--vic {vic}: a {other.cfg.method.id} run; give a VIC run directory")
    same = (other.cfg.env.id, other.compiled.env_params) == (sk.cfg.env.id, sk.compiled.env_params)
    if not same:
        raise UserError(
            f"--vic {vic}: its environment ({other.cfg.env.id}, {other.compiled.env_params})"
            f" is not the run's ({sk.cfg.env.id}, {sk.compiled.env_params}); give a VIC run of"
            " the same domain"
        )
    return other


def _agent_summary(runs: list[dict[str, Any]], steps_per_iteration: int) -> dict[str, Any]:
    """Means over the seeds' `runs` (final success/return, the curve point by point), and the
    runs themselves (`per_seed`, curves included)."""

    def mean(values: list[float | None]) -> float | None:
        known = [v for v in values if v is not None]
        return float(np.mean(known)) if known else None

    curve = [
        {
            "primitive_steps": (k + 1) * steps_per_iteration,
            **{key: mean([r["curve"][k][key] for r in runs]) for key in ("return", "success")},
        }
        for k in range(len(runs[0]["curve"]))
    ]
    for r in runs:
        r["curve"] = [
            {"primitive_steps": (k + 1) * steps_per_iteration, **point}
            for k, point in enumerate(r["curve"])
        ]
    return {
        "success": float(np.mean([r["success"] for r in runs])),
        "return": float(np.mean([r["return"] for r in runs])),
        "train_s": float(sum(r["train_s"] for r in runs)),
        "curve": curve,
        "per_seed": runs,
    }


def _identity(obs: jax.Array) -> jax.Array:
    return obs


def _keypoint_actor(
    cfg: Any, env: DecisionEnv, image_shape: tuple[int, int, int], hidden: tuple[int, ...]
) -> KeypointSpec:
    """An agent's keypoint policy over its observation [image, goal, elapsed fraction]: the
    run's keypoint maps and sharpness, the image's keypoints and the rest fed to the head."""
    extra = env.obs_size - int(np.prod(image_shape))
    maps, sharpness = cfg.method.keypoint_maps, cfg.method.keypoint_sharpness
    return keypoint_spec(image_shape, maps, extra, hidden, env.action_size, "tanh", sharpness)


def _skill_env(
    sk: LoadedSkillset,
    task: Any,
    skills_per_episode: int,
    normalize: Callable[[jax.Array], jax.Array],
) -> DecisionEnv:
    """The skill agent's environment over skillset `sk`; `normalize` maps the domain's
    observation for the agent's policy and value."""
    algo, hp = sk.compiled.algo, sk.cfg.method

    def skill_action(obs: jax.Array, z: jax.Array) -> jax.Array:
        return algo.policy_mean(sk.pi, sk.state.norm, obs, z)

    return skill_agent_env(
        sk.compiled.env,
        sk.compiled.env_params,
        task,
        normalize,
        skill_action,
        sk.phi,
        hp.skill_dim,
        hp.sigma0,
        skills_per_episode,
    )


def _trainer(env, settings, iterations, episodes, max_steps, *, actor_spec=None):
    """`train(key) -> (params, curve [per iteration {return, success}], final {return,
    success})`, compiled once for all the seeds of one agent (policy network `actor_spec`, or
    PPO's MLP)."""
    ppo = PPO(env, settings, actor_spec)

    @jax.jit
    def run(key):
        k_init, k_train, k_eval = jax.random.split(key, 3)
        state, metrics = jax.lax.scan(
            ppo.iteration, ppo.init(k_init), jax.random.split(k_train, iterations)
        )
        return state.params, metrics, ppo.evaluate(state.params, k_eval, episodes, max_steps)

    def train(key):
        params, metrics, final = run(key)
        returns, successes = np.asarray(metrics["return"]), np.asarray(metrics["success"])
        curve = [
            {"return": _number(r), "success": _number(s)}
            for r, s in zip(returns, successes, strict=True)
        ]
        return params, curve, {k: float(v) for k, v in final.items() if k != "ended"}

    return train


def _number(x: Any) -> float | None:
    """A JSON-able float (None for NaN: no episode ended in that iteration)."""
    return None if math.isnan(float(x)) else float(x)


def _save_policies(path: Path, policies: dict[str, Any]) -> None:
    """Save `policies` (orbax) as the folder `path`, replacing an earlier one only once the new
    one is complete; a failed save leaves no temporary folder."""
    path = path.resolve()  # orbax needs an absolute path
    partial = temporary(path)
    try:
        checkpointer = ocp.StandardCheckpointer()
        try:
            checkpointer.save(partial, policies)
            checkpointer.wait_until_finished()
        finally:
            checkpointer.close()
        replace(partial, path)
    except BaseException:
        _remove_settled([partial.name, f"{partial.name}.orbax-checkpoint-tmp*"], partial.parent)
        # The other failed writes' futures, never read, would each log a traceback when
        # collected: the error raised here is the one the user sees.
        logging.getLogger("asyncio").setLevel(logging.CRITICAL)
        raise


def _remove_settled(patterns: list[str], folder: Path, quiet_s: float = 0.5) -> None:
    """Remove what matches `patterns` in `folder` until nothing has reappeared for `quiet_s`
    (at most 10 s): after one write of an orbax save failed, its other writes (tensorstore's,
    in threads of their own) still run for a moment and recreate their folders."""
    start = quiet = time.monotonic()
    while time.monotonic() - start < 10 and time.monotonic() - quiet < quiet_s:
        left = [p for pattern in patterns for p in folder.glob(pattern)]
        for found in left:
            with contextlib.suppress(OSError):  # a write that is still adding to it
                remove(found)
        if left:
            quiet = time.monotonic()
        time.sleep(0.05)


def _plot(summary: dict[str, Any], path: Path) -> None:
    """Draw the agents' training curves into the PNG file `path`."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 4), layout="constrained")
    axes = fig.subplots(1, 2)
    seeds = len(summary["seeds"])
    for name, agent in summary["agents"].items():
        x = [p["primitive_steps"] for p in agent["curve"]]
        for ax, key in zip(axes, ("success", "return"), strict=True):
            y = [np.nan if p[key] is None else p[key] for p in agent["curve"]]
            (line,) = ax.plot(x, y, label=f"{name} (deterministic eval {agent[key]:.2f})")
            if seeds > 1:
                per = np.array(
                    [
                        [np.nan if p[key] is None else p[key] for p in r["curve"]]
                        for r in agent["per_seed"]
                    ],
                    float,
                )
                with warnings.catch_warnings():  # a point where no seed's episode ended
                    warnings.simplefilter("ignore", RuntimeWarning)
                    low, high = np.nanmin(per, axis=0), np.nanmax(per, axis=0)
                ax.fill_between(x, low, high, color=line.get_color(), alpha=0.2)
    for ax, label in zip(axes, ("success rate", "episode return"), strict=True):
        ax.set_xlabel("primitive environment steps")
        ax.set_ylabel(f"{label} (training episodes)")
        ax.grid(alpha=0.3)
        ax.legend()
    over = f"mean of {seeds} PPO seeds (band: their range)" if seeds > 1 else "one PPO seed"
    vic = ", VIC" if "vic" in summary["agents"] else ""
    fig.suptitle(
        f"{summary['task']}: hierarchical agents (skillset update {summary['update']},"
        f" update 0{vic}) vs flat PPO\n{over}"
    )
    fig.savefig(path, dpi=100)
