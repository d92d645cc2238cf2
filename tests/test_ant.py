"""Ant: MuJoCo's C simulator through the host callback against MuJoCo stepped directly, a Brax
backend's step, the goal space, and a few Skillset Empowerment updates with an evaluation and
reaching (needs the brax extra)."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from typer.testing import CliRunner

from secli.cli import app

pytestmark = pytest.mark.slow  # every test here starts processes or compiles for long

pytest.importorskip("brax", reason="the brax extra is not installed: pip install -e '.[brax]'")
warnings.filterwarnings("ignore", message="Brax System")

SMOKE = Path(__file__).parents[1] / "pipelines" / "ant_smoke.yaml"
TORQUES = np.random.default_rng(0).uniform(-1.0, 1.0, (20, 8)).astype(np.float32)


def _mujoco_reference(torques: np.ndarray, frames: int = 5) -> np.ndarray:
    """qpos, qvel after each step of one MjData stepped directly, its solver's warm start cleared
    at each step as the host callback's is: float64 [steps, 29]."""
    import importlib.util

    import mujoco

    [brax_dir] = importlib.util.find_spec("brax").submodule_search_locations
    model = mujoco.MjModel.from_xml_path(str(Path(brax_dir) / "envs" / "assets" / "ant.xml"))
    data = mujoco.MjData(model)
    data.qpos[:] = model.numeric("init_qpos").data  # Brax's start pose
    mujoco.mj_forward(model, data)
    out = []
    for ctrl in torques:
        data.qacc_warmstart[:] = 0.0
        data.ctrl[:] = ctrl
        for _ in range(frames):
            mujoco.mj_step(model, data)
        out.append(np.concatenate([data.qpos, data.qvel]))
    return np.array(out)


def _host_ant():
    from secli.envs.ant import Ant

    return Ant(Ant.Params(backend="mujoco"))


def test_the_host_callback_is_mujoco_stepped_directly() -> None:
    """20 steps of the jitted env (scan, vmap over a batch of 3 with the torques in the middle
    row) follow one MjData stepped 5 frames per step to float32 precision: the float64 state
    survives JAX, the frames and the start are Brax's, the physics MuJoCo's."""
    env = _host_ant()
    obs0, state = env.reset(jax.random.PRNGKey(0))
    batch = jax.tree.map(lambda x: jnp.broadcast_to(x, (3, *x.shape)), state)
    torques = jnp.stack([-jnp.asarray(TORQUES), jnp.asarray(TORQUES), 0 * jnp.asarray(TORQUES)], 1)

    def rollout(state, torques):
        def body(s, a):
            obs, s, *_ = jax.vmap(lambda s, a: env.step(None, s, a))(s, a)
            return s, obs

        return jax.lax.scan(body, state, torques)[1]

    traj = np.asarray(jax.jit(rollout)(batch, torques))[:, 1]
    reference = _mujoco_reference(TORQUES)
    np.testing.assert_allclose(np.asarray(obs0)[:3], [0.0, 0.0, 0.55], atol=1e-7)
    np.testing.assert_allclose(traj, reference, rtol=0, atol=1e-5)
    assert float(np.abs(reference[-1, :2]).max()) > 0.05  # the torso moved: the test can fail


def test_the_ant_goal_space_is_the_torso_position() -> None:
    """Goals are reachable torso (x, y) points; each goal's observations stand there."""
    from secli.core import reach as rc

    env = _host_ant()
    space, p = env.goal_space(), env.default_params
    goals = jax.jit(lambda k: rc.sample_goals(k, space, p, 32))(jax.random.PRNGKey(1))
    obs = jax.jit(lambda k, g: rc.goal_observations(k, space, p, g))(jax.random.PRNGKey(2), goals)
    assert goals.shape == (32, 2) and obs.shape[::2] == (32, 29)
    np.testing.assert_allclose(space.goal_of(obs, p), np.broadcast_to(goals[:, None], (32, 8, 2)))
    assert 0.05 < float(goals.std()) < 2.0  # one second of random torques: tens of centimetres
    step = jnp.asarray([0.09, 0.0])
    assert bool(space.success(goals, goals + step, p).all())
    assert not bool(space.success(goals, goals + 2 * step, p).any())


def test_a_brax_backend_steps_the_same_body() -> None:
    """Brax's spring backend: the 29-dim state starts where the mujoco backend does (Brax's
    start pose) and moves."""
    from secli.envs.ant import Ant

    env = Ant(Ant.Params(backend="spring"))
    obs, state = env.reset(jax.random.PRNGKey(0))
    obs2 = jax.jit(lambda s, a: env.step(None, s, a)[0])(state, jnp.asarray(TORQUES[0]))
    assert obs.shape == obs2.shape == (29,)
    host_obs, _ = _host_ant().reset(jax.random.PRNGKey(0))
    np.testing.assert_allclose(obs, host_obs, atol=1e-6)
    assert float(jnp.abs(obs2 - obs).max()) > 0


def test_ant_trains_and_evaluates(tmp_path: Path) -> None:
    """Train and eval on the real physics; its torso drawing is tested on synthetic states
    (tests/test_visualize.py), since each Brax rollout function compiles for 12–27 s here."""
    run_dir = tmp_path / "ant"
    args = ["run", str(SMOKE), "--run-dir", str(run_dir), "--set", "stages=[train, eval]"]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    [record] = [json.loads(line) for line in (run_dir / "eval.jsonl").read_text().splitlines()]
    assert record["env"] == "ant" and record["update"] == 3
    metrics = (run_dir / "metrics.jsonl").read_text().splitlines()
    assert len(metrics) == 3 and all(json.loads(m)["update"] for m in metrics)


def test_the_ant_quick_pipelines_share_one_simulator_and_body() -> None:
    """Skillset Empowerment and VIC on Ant at a CPU budget: the same env, d, policy and noise."""
    from secli.config import load_pipeline

    root = Path(__file__).parents[1] / "pipelines"
    se, vic = (load_pipeline(root / f"{name}.yaml") for name in ("ant_quick", "vic_ant_quick"))
    assert se.env == vic.env and se.env.params["backend"] == "mujoco"
    for key in ("skill_dim", "policy_hidden", "sigma0"):
        assert getattr(se.method, key) == getattr(vic.method, key), key


def test_reach_xy_rewards_the_torso_distance_to_a_goal_in_the_disc() -> None:
    """ant:reach_xy: goals fill the 1.5 m disc; a skill end's reward is minus the torso's
    distance, success within the torso's radius, for the host simulator's state."""
    from secli.core.tasks import ANT_GOAL_RADIUS, TASKS

    task, env = TASKS["ant:reach_xy"], _host_ant()
    p = env.default_params
    goals = jax.vmap(lambda k: task.sample_goal(k, p))(
        jax.random.split(jax.random.PRNGKey(0), 4000)
    )
    radius = np.linalg.norm(np.asarray(goals), axis=1)
    assert radius.max() <= ANT_GOAL_RADIUS + 1e-6 and 0.45 < np.mean(radius < 1.06) < 0.55
    _, state = env.reset(jax.random.PRNGKey(0))  # the torso at (0, 0)
    reward, success, _ = task.skill_end_reward(state, jnp.asarray([0.3, 0.4]), p)
    np.testing.assert_allclose(reward, -0.5, rtol=1e-6)
    assert not bool(success)
    assert bool(task.skill_end_reward(state, jnp.asarray([0.2, 0.0]), p)[1])
