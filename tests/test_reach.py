"""Zero-shot goal reaching (`secli reach`): goal spaces, the core against a skillset whose answer
is known, and the command on a smoke run."""

from __future__ import annotations

import json
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from typer.testing import CliRunner

from secli.cli import app
from secli.core import reach as rc
from secli.core.evaluate import EvalSettings
from secli.core.skillset import Skillset, sample_skillset
from secli.core.tasks import GOAL_TOLERANCE, TASKS
from secli.envs import make
from secli.envs.four_rooms import FourRoomsNavState, FourRoomsPnPState

DOMAINS = ("four_rooms_nav", "four_rooms_pnp", "qr_nav", "qr_pnp", "mountain_car")
KEY = jax.random.PRNGKey(0)


def _goals(env_id: str, num: int = 64):
    env = make(env_id)
    space = env.goal_space()
    goals = jax.jit(lambda k: rc.sample_goals(k, space, env.default_params, num))(KEY)
    return env, space, goals


@pytest.mark.parametrize(
    "env_id", [pytest.param(e, marks=pytest.mark.slow) if e == "qr_pnp" else e for e in DOMAINS]
)
@pytest.mark.slow
def test_a_goal_observation_achieves_its_goal(env_id: str) -> None:
    """Every observation a goal denotes is an end state that achieves exactly that goal."""
    env, space, goals = _goals(env_id)
    p = env.default_params
    obs = jax.jit(lambda k, g: rc.goal_observations(k, space, p, g))(KEY, goals)
    assert goals.shape == (64, space.size) and obs.shape[::2] == (64, env.observation_size)
    if env.image_shape is None:  # the observation is the underlying state
        achieved = space.goal_of(obs, p)
    else:  # the 2x2 bodies' top-left cells, read back off the image: black agent, yellow object
        img = obs.reshape(*obs.shape[:2], *env.image_shape)
        black = jnp.all(img == 0.0, axis=-1)
        yellow = jnp.all(img == jnp.asarray([1.0, 1.0, 0.0]), axis=-1)
        first = [jnp.argmax(m.reshape(*m.shape[:2], -1), axis=-1) for m in (black, yellow)]
        size = env.image_shape[1]
        cells = [jnp.stack([f // size, f % size], -1) for f in first]
        achieved = cells[0] if space.size == 2 else jnp.concatenate(cells, -1)
        # (only goals whose bodies do not overlap show the object's top-left cell)
        free = (
            jnp.ones(goals.shape[0], bool)
            if space.size == 2
            else (jnp.abs(goals[:, :2] - goals[:, 2:]).max(-1) >= 2)
        )
        goals, achieved = goals[free], achieved[free]
        assert goals.shape[0] > 10
    np.testing.assert_allclose(achieved, jnp.broadcast_to(goals[:, None], achieved.shape), 0, 1e-5)
    assert bool(space.success(goals, goals, p).all())


@pytest.mark.parametrize("env_id", ("qr_pnp", "mountain_car"))
def test_random_goals_are_end_states_of_one_skill(env_id: str) -> None:
    """Goals drawn as end states lie where n steps can reach: the object moves only near the
    agent, the car stays in the state box and moves."""
    _, _, goals = _goals(env_id, 256)
    if env_id == "qr_pnp":
        assert float(jnp.abs(goals[:, :2] - 5.0).max()) <= 5.0  # agent: n = 5 moves
        assert float(jnp.abs(goals[:, 2:] - jnp.asarray([5.0, 7.0])).max()) <= 5.0
    else:
        x = goals[:, 0]
        assert bool(x.min() >= jnp.float32(-1.2)) and bool(x.max() <= jnp.float32(0.6))
        assert float(x.std()) > 0.05 and bool(jnp.abs(goals[:, 1]).max() <= jnp.float32(0.07))


@pytest.mark.parametrize(
    ("task", "env_id", "state"),
    [
        ("four_rooms_nav:reach_offset", "four_rooms_nav", "nav"),
        ("four_rooms_pnp:place_object", "four_rooms_pnp", "pnp"),
        ("qr_nav:reach_cell", "qr_nav", "qr"),
    ],
)
@pytest.mark.slow
def test_the_downstream_tasks_and_the_goal_space_agree(task: str, env_id: str, state: str):
    """The task draws the goal space's goals (same key, same goal) and succeeds exactly where
    the goal space says the end state reaches the goal."""
    env, space, goals = _goals(env_id, 512)
    p, t = env.default_params, TASKS[task]
    keys = jax.random.split(KEY, 512)
    np.testing.assert_array_equal(jax.vmap(t.sample_goal, (0, None))(keys, p), goals)
    k1, k2 = jax.random.split(jax.random.PRNGKey(1))
    if state == "qr":
        agent = jax.random.randint(k1, (512, 2), 0, 11)
        states = env.State(agent)
        achieved = space.goal_of(agent.astype(jnp.float32), p)
        goals = jnp.where(jax.random.bernoulli(k2, 0.3, (512, 1)), agent, goals)
    else:
        near = goals + jax.random.normal(k1, goals.shape) * 0.5
        rooms = jax.random.randint(k2, (512,), 0, 4)
        centre = jnp.stack([rooms % 2, rooms // 2], -1).astype(jnp.float32) * 12.0 - 6.0
        if state == "nav":
            states = FourRoomsNavState(centre, near)
        else:
            states = FourRoomsPnPState(centre, jnp.zeros_like(near), near)
        achieved = space.goal_of(jax.vmap(env.underlying)(states), p)
    _, task_success, _ = jax.vmap(t.skill_end_reward, (0, 0, None))(states, goals, p)
    space_success = space.success(goals, achieved, p)
    assert 0.1 < float(space_success.mean()) < 0.9
    np.testing.assert_array_equal(task_success, space_success)
    assert space.tolerance == (GOAL_TOLERANCE if state != "qr" else 0.0)


def test_gcrl_reachable_skill_inverts_reachable_goal() -> None:
    for env_id in ("four_rooms_nav", "four_rooms_pnp"):
        env = make(env_id)
        p = env.default_params
        u = jax.random.uniform(KEY, (256, env.underlying_size), jnp.float32, -1.0, 1.0)
        np.testing.assert_allclose(env.reachable_skill(env.reachable_goal(u, p), p), u, atol=1e-5)


# A skillset whose answer is known: on four rooms the action is the unit skill itself (φ = 0),
# so a skill u ends at the in-room offset 5·u (n = 5 steps of step size 1, never clipped), and
# the exact posterior mean of an end state is its offset / 5.
ENV = make("four_rooms_nav")
P = ENV.default_params
SPACE = ENV.goal_space()
SIGMA0 = 0.02  # small action noise: 5 steps move the end by ~0.045 (std), well inside 0.5
PHI = jnp.float32(0.0)


def _identity_policy(obs: jax.Array, z: jax.Array) -> jax.Array:
    return jnp.broadcast_to(z, obs.shape[:-1] + z.shape[-1:])


SKILLSET = Skillset(ENV, P, _identity_policy, PHI, SIGMA0, 2)


def _exact_posterior(obs: jax.Array) -> jax.Array:
    """The exact posterior means [N, K, 2] of end observations [N, K, 2]."""
    return SPACE.goal_of(obs, P) / 5.0


@jax.jit
def _known_answer(key: jax.Array):
    k_goal, k_obs, k_rand, k_oracle, k_exec = jax.random.split(key, 5)
    goals = rc.sample_goals(k_goal, SPACE, P, 400)
    skills = {
        "posterior": rc.mixture_mean(
            _exact_posterior(rc.goal_observations(k_obs, SPACE, P, goals))
        ),
        "random": rc.random_skills(k_rand, 400, 2),
        "shuffled": rc.mixture_mean(  # the mutation: each goal gets another goal's skill
            _exact_posterior(rc.goal_observations(k_obs, SPACE, P, goals[::-1]))
        ),
        "oracle": rc.oracle_skills(k_oracle, SKILLSET, SPACE, goals, 1024, 4),
    }
    return {
        name: rc.score(SPACE, P, goals, rc.execute(k_exec, SKILLSET, u))
        for name, u in skills.items()
    }


def test_a_perfect_posterior_reaches_every_goal_and_random_skills_do_not() -> None:
    out = _known_answer(KEY)
    assert float(out["posterior"].success.mean()) >= 0.99
    assert float(out["posterior"].distance.mean()) < 0.1
    # random: P(|5u - g| <= 0.5) = π·0.5² / 10² ≈ 0.008 for g inside the room
    assert float(out["random"].success.mean()) < 0.04
    assert float(out["shuffled"].success.mean()) < 0.04  # a wrong map is caught
    # the oracle's 1024 skills end ~0.31 apart: one lies within 0.5 of almost every goal
    assert float(out["oracle"].success.mean()) >= 0.95


def test_the_mixture_mean_averages_the_rooms_and_stays_in_the_cube() -> None:
    means = jnp.asarray([[[0.2, -0.4], [0.4, -0.4], [0.0, 2.0], [0.2, 3.6]]])
    np.testing.assert_allclose(rc.mixture_mean(means), [[0.2, 1.0]], atol=1e-6)


def test_the_oracle_picks_the_skill_that_reaches_most_often(monkeypatch) -> None:
    """Of two skills, one always ends 0.4 from the goal, one alternates between 0.0 and 0.6:
    the first reaches the goal (0.5) in every rollout, the second in half, though its mean
    distance (0.3) is smaller."""
    achieved = jnp.asarray([[[0.4], [0.4]], [[0.0], [0.6]]])  # [M = 2, R = 2, g = 1]
    space = SPACE._replace(
        goal_of=lambda s, p: s,
        distance=lambda g, a, p: jnp.abs(g - a)[..., 0],
    )

    def fake_execute(key, skillset, u):
        return achieved.reshape(4, 1)

    monkeypatch.setattr(rc, "execute", fake_execute)
    skillset = Skillset(ENV, P, None, PHI, 0.0, 2)
    u = rc.oracle_skills(KEY, skillset, space, jnp.zeros((1, 1)), 2, 2)
    skills = rc.random_skills(jax.random.split(KEY)[0], 2, 2)
    np.testing.assert_array_equal(u[0], skills[0])


@pytest.mark.slow
def test_a_fresh_goal_posterior_recovers_the_known_answer() -> None:
    """The evaluation protocol's early-stopped fit on (g(s_n), u) of the identity skillset
    maps goals to skills that reach them."""
    k_s, k_f, k_g, k_e = jax.random.split(KEY, 4)
    settings = EvalSettings(samples=4096, max_steps=6000)
    smp = sample_skillset(k_s, SKILLSET, 4096)
    goals = rc.sample_goals(k_g, SPACE, P, 400)

    @jax.jit
    def skills(k, smp, goals):
        return rc.fit_goal_posterior(k, SPACE, P, smp, settings).skills(goals)

    u = skills(k_f, smp, goals)
    out = rc.score(SPACE, P, goals, rc.execute(k_e, SKILLSET, u))
    assert float(out.success.mean()) >= 0.9


@pytest.mark.slow
def test_reach_json_on_a_smoke_run(runner: CliRunner, reference: Path) -> None:
    result = runner.invoke(
        app, ["reach", str(reference), "--goals", "64", "--oracle-skills", "64", "--json"]
    )
    assert result.exit_code == 0, result.output
    r = json.loads(result.stdout)
    for key in ("success_rate", "random_success_rate", "oracle_success_rate", "mean_distance"):
        assert 0.0 <= r[key] <= (1.0 if "rate" in key else 20.0), key
    assert r["goals"] == 64 and r["default"] == "training" and r["update"] == 20
    assert r["success_rate"] == r["success_rate_training_posterior"]
    assert r["success_rate_fresh_posterior"] is not None
    text = runner.invoke(app, ["reach", str(reference), "--goals", "16", "--oracle-skills", "16"])
    assert text.exit_code == 0 and "fresh posterior" in text.stdout


def test_reach_of_a_missing_run_is_one_line(runner: CliRunner, tmp_path: Path) -> None:
    result = runner.invoke(app, ["reach", str(tmp_path / "missing")])
    assert result.exit_code == 2
    assert result.stderr.startswith("secli: error: ") and len(result.stderr.splitlines()) == 1


@pytest.mark.slow
def test_reach_refuses_an_env_without_a_goal_space(
    runner: CliRunner, reference: Path, monkeypatch
) -> None:
    monkeypatch.setattr(type(ENV), "goal_space", lambda self: None)
    result = runner.invoke(app, ["reach", str(reference)])
    assert result.exit_code == 2 and "Traceback" not in result.output
    assert result.stderr.startswith("secli: error: four_rooms_nav declares no goal space")
    assert len(result.stderr.splitlines()) == 1


def test_reach_help_has_an_example(runner: CliRunner) -> None:
    result = runner.invoke(app, ["reach", "--help"])
    assert result.exit_code == 0 and "Example: secli reach" in result.stdout
