"""Downstream tasks, PPO and the hierarchical agent (`secli hier-policy`)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import yaml

from secli.cli import app
from secli.core.hier import flat_agent_env, skill_agent_env, skill_from_action
from secli.core.ppo import PPO, DecisionEnv, Learner, PPOSettings, Transition
from secli.core.tasks import TASKS, resolve_task, tasks_of
from secli.envs import make


def test_skills_are_tanh_scaled_by_e_phi() -> None:
    a = jnp.array([[-50.0, 0.0], [0.5, 50.0]])
    z = skill_from_action(a, jnp.float32(0.7))
    np.testing.assert_allclose(z, np.exp(0.7) * np.tanh(np.asarray(a)), rtol=1e-6)
    assert float(jnp.max(jnp.abs(z))) <= np.exp(0.7) * (1 + 1e-6)


def test_task_names_resolve() -> None:
    assert resolve_task("four_rooms_nav", "auto") is TASKS["four_rooms_nav:reach_offset"]
    assert resolve_task("four_rooms_nav", "four_rooms_nav:reach_offset") is not None
    assert resolve_task("four_rooms_nav", "qr_nav:reach_cell") is None
    assert resolve_task("qr_pnp", "auto") is TASKS["qr_pnp:place_object_cell"]
    assert resolve_task("ant", "auto") is TASKS["ant:reach_xy"]
    assert resolve_task("my_env", "auto") is None
    assert tasks_of("mountain_car") == ["reach_flag"]


def test_reach_offset_rewards_in_room_distance() -> None:
    env = make("four_rooms_nav")
    task = TASKS["four_rooms_nav:reach_offset"]
    _, state = env.reset(jax.random.PRNGKey(0))
    state = state._replace(agent=jnp.array([1.0, 2.0]), centre=jnp.array([6.0, -6.0]))
    reward, success, _ = task.skill_end_reward(state, jnp.array([1.3, 2.4]), env.default_params)
    assert float(reward) == pytest.approx(-0.5) and bool(success)
    reward, success, _ = task.skill_end_reward(state, jnp.array([1.0, 3.0]), env.default_params)
    assert float(reward) == pytest.approx(-1.0) and not bool(success)
    goals = jax.vmap(task.sample_goal, (0, None))(
        jax.random.split(jax.random.PRNGKey(1), 1000), env.default_params
    )
    assert goals.shape == (1000, 2) and float(jnp.max(jnp.abs(goals))) <= 5.0


def test_reach_flag_is_gymnasiums_reward() -> None:
    """Step by step against Gymnasium's MountainCarContinuous (one physics step per primitive
    step), with actions beyond ±1 (Gymnasium penalises the unclipped action) and a run that
    reaches the flag."""
    gym = pytest.importorskip("gymnasium")
    gym_env = gym.make("MountainCarContinuous-v0").unwrapped
    gym_env.reset(seed=0)
    env = make("mountain_car", action_repeat=1)
    task = TASKS["mountain_car:reach_flag"]
    start = (0.3, 0.04)
    gym_env.state = np.array(start, np.float32)
    _, state = env.reset(jax.random.PRNGKey(0))
    state = state._replace(position=jnp.float32(start[0]), velocity=jnp.float32(start[1]))
    rewards, gym_rewards = [], []
    for a in (2.0, -1.7, 0.5, 3.0, 1.2, 1.5, 1.0, 1.0):
        action = np.array([a], np.float32)
        _, gym_reward, terminated, *_ = gym_env.step(action)
        _, state, *_ = env.step(
            jax.random.PRNGKey(1), state, jnp.asarray(action), env.default_params
        )
        reward, success, _ = task.step_reward(
            jnp.asarray(action), state, jnp.zeros(0), env.default_params
        )
        rewards.append(float(reward))
        gym_rewards.append(gym_reward)
        assert bool(success) == terminated
        if terminated:
            break
    assert terminated  # the run reached the flag: the +100 is compared too
    np.testing.assert_allclose(rewards, gym_rewards, rtol=1e-5)


@pytest.mark.slow
def test_ppo_learns_a_contextual_bandit() -> None:
    def reset(key):
        goal = jax.random.uniform(key, (2,), minval=-1, maxval=1)
        return goal, goal

    def step(key, goal, action):
        reward = -jnp.linalg.norm(action - goal)
        return goal, goal, reward, jnp.bool_(True), reward > -0.2

    ppo = PPO(DecisionEnv(2, 2, reset, step), PPOSettings(num_envs=32, learning_rate=1e-3))
    state = ppo.init(jax.random.PRNGKey(0))
    before = ppo.evaluate(state.params, jax.random.PRNGKey(1), 500, 1)
    iteration = jax.jit(ppo.iteration)
    for k in jax.random.split(jax.random.PRNGKey(2), 40):
        state, metrics = iteration(state, k)
    after = ppo.evaluate(state.params, jax.random.PRNGKey(1), 500, 1)
    assert float(metrics["episodes"]) == 32 * 8
    assert float(before["return"]) < -0.7 and float(after["return"]) > -0.3


def test_agents_share_episode_length_and_observation() -> None:
    env = make("four_rooms_nav")
    p = env.default_params
    task = TASKS["four_rooms_nav:reach_offset"]
    hier = skill_agent_env(
        env, p, task, lambda o: o / 6, lambda o, z: z, jnp.float32(0.0), 2, 0.1, 3
    )
    flat = flat_agent_env(env, p, task, lambda o: o / 6, 0.1, 3)
    assert hier.obs_size == flat.obs_size == 2 + 2 + 1
    assert (hier.action_size, flat.action_size) == (2, 2)

    def episode_length(denv, action):
        obs, st = denv.reset(jax.random.PRNGKey(0))
        st = st._replace(goal=jnp.array([5.0, 5.0]))  # far: no early success
        for t in range(100):
            obs, st, _, done, _ = denv.step(jax.random.PRNGKey(t), st, action)
            if done:
                return t + 1
        return None

    assert episode_length(hier, jnp.array([-1.0, -1.0])) == 3
    assert episode_length(flat, jnp.array([-1.0, -1.0])) == 3 * 5


@pytest.fixture(scope="module")
def run_dir(reference: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A copy of the shared smoke run (hier-policy writes into it)."""
    run_dir = tmp_path_factory.mktemp("hier") / "run"
    shutil.copytree(reference, run_dir)
    return run_dir


@pytest.mark.slow
def test_hier_policy_smoke(runner, run_dir: Path) -> None:
    result = runner.invoke(app, ["hier-policy", str(run_dir), "--iterations", "12"])
    assert result.exit_code == 0, result.output
    out = run_dir / "hier" / "reach_offset"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["task"] == "four_rooms_nav:reach_offset" and summary["update"] == 20
    assert summary["primitive_steps"] == 12 * 64 * 8 * 5
    assert set(summary["agents"]) == {"trained", "untrained", "flat"}
    for agent in summary["agents"].values():
        assert 0.0 <= agent["success"] <= 1.0 and len(agent["curve"]) == 12
        first, last = agent["curve"][0]["return"], agent["curve"][-1]["return"]
        assert last > first  # PPO improves the return over its first iteration
    assert (out / "curves.png").stat().st_size > 10_000
    assert (out / "policies").is_dir()
    assert "trained" in result.stdout and "success" in result.stdout


def test_hier_policy_out_must_not_be_a_file(runner, run_dir: Path, tmp_path: Path) -> None:
    (tmp_path / "afile").write_text("")
    args = ["hier-policy", str(run_dir), "--out", str(tmp_path / "afile"), "--iterations", "1"]
    result = runner.invoke(app, args)
    assert result.exit_code == 2
    [line] = result.stderr.splitlines()
    assert "--out" in line and "is a file; give a directory" in line


def test_hier_policy_keeps_an_earlier_result_without_force(runner, run_dir: Path, tmp_path) -> None:
    out = tmp_path / "hier"
    out.mkdir()
    (out / "summary.json").write_text('{"earlier": true}')
    result = runner.invoke(
        app, ["hier-policy", str(run_dir), "--out", str(out), "--iterations", "1"]
    )
    assert result.exit_code == 2
    [line] = result.stderr.splitlines()
    assert f"{out / 'summary.json'}: not written by secli" in line  # the user's, not secli's
    assert (out / "summary.json").read_text() == '{"earlier": true}'
    assert sorted(p.name for p in out.iterdir()) == ["summary.json"]


def test_saved_policies_are_replaced_only_once_the_new_ones_are_saved(
    tmp_path, monkeypatch
) -> None:
    import orbax.checkpoint as ocp

    from secli.run.hier_policy import _save_policies

    path = tmp_path / "policies"
    _save_policies(path, {"a": jnp.ones(2)})
    _save_policies(path, {"a": jnp.full(2, 2.0)})  # replaces
    restored = ocp.StandardCheckpointer().restore(path.resolve())
    assert np.asarray(restored["a"]).tolist() == [2.0, 2.0]

    def crash(self, *args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(ocp.StandardCheckpointer, "save", crash)
    with pytest.raises(KeyboardInterrupt):
        _save_policies(path, {"a": jnp.zeros(2)})
    monkeypatch.undo()
    restored = ocp.StandardCheckpointer().restore(path.resolve())
    assert np.asarray(restored["a"]).tolist() == [2.0, 2.0]  # the earlier policies are intact


def test_hier_policy_rejects_a_task_of_another_domain(runner, run_dir: Path) -> None:
    result = runner.invoke(app, ["hier-policy", str(run_dir), "--task", "reach_cell"])
    assert result.exit_code == 2
    assert "not a task of four_rooms_nav; its tasks: reach_offset" in result.stderr


@pytest.mark.parametrize("name", sorted(TASKS))
@pytest.mark.slow
def test_every_task_steps_both_agents(name: str) -> None:
    task = TASKS[name]
    env = make(task.env_id)
    p = env.default_params
    hier = skill_agent_env(
        env,
        p,
        task,
        lambda o: o,
        lambda o, z: jnp.zeros(env.action_size) + z[0],
        jnp.float32(0.0),
        2,
        0.1,
        2,
    )
    flat = flat_agent_env(env, p, task, lambda o: o, 0.1, 2)
    for denv, action in ((hier, jnp.ones(2)), (flat, jnp.ones(env.action_size))):
        obs, st = jax.jit(denv.reset)(jax.random.PRNGKey(0))
        assert obs.shape == (denv.obs_size,)
        obs, st, reward, done, success = jax.jit(denv.step)(jax.random.PRNGKey(1), st, action)
        assert obs.shape == (denv.obs_size,) and np.isfinite(float(reward))
        assert done.dtype == jnp.bool_ and success.dtype == jnp.bool_


def test_hierarchical_and_flat_agents_see_the_same_returns() -> None:
    """The same primitive actions give the same return, success and length to both agents: a
    skill that holds 1.5·tanh(a) for its n steps against the flat agent holding it itself, on
    mountain car pumped to the flag (unclipped actions: the penalty counts too)."""
    env = make("mountain_car", horizon=3)  # skills of 3 primitive steps: pumping reaches the flag
    p, task, skills = env.default_params, TASKS["mountain_car:reach_flag"], 80
    n = int(p.horizon)
    hold = lambda o, z: 1.5 * z[:1]  # noqa: E731 - the skill's primitive action, φ = 0
    hier = skill_agent_env(env, p, task, lambda o: o, hold, jnp.float32(0.0), 1, 0.0, skills)
    flat = flat_agent_env(env, p, task, lambda o: o, 0.0, skills)
    hier_step, flat_step = jax.jit(hier.step), jax.jit(flat.step)

    def pump(st):  # the next skill's decision: push the way the car moves
        return jnp.where(st.env_state.velocity >= 0, 3.0, -3.0)[None]

    _, st = hier.reset(jax.random.PRNGKey(0))
    hier_return, hier_steps = 0.0, 0
    for k in range(skills):
        _, st, reward, done, hier_success = hier_step(jax.random.PRNGKey(k), st, pump(st))
        hier_return, hier_steps = hier_return + float(reward), hier_steps + n
        if done:
            break
    _, st = flat.reset(jax.random.PRNGKey(0))
    flat_return, flat_steps = 0.0, 0
    for _ in range(skills):
        primitive = 1.5 * jnp.tanh(pump(st))
        for j in range(n):
            _, st, reward, done, flat_success = flat_step(jax.random.PRNGKey(j), st, primitive)
            flat_return, flat_steps = flat_return + float(reward), flat_steps + 1
            if done:
                break
        if done:
            break
    assert bool(hier_success) and bool(flat_success)  # the flag was reached: +100 compared too
    assert hier_return == pytest.approx(flat_return, rel=1e-5)
    assert hier_steps - n < flat_steps <= hier_steps  # the flat agent stops mid-skill


def test_gae_against_a_hand_computed_example() -> None:
    """T = 3, one env, an episode ending after step 1; γ = 0.9, λ = 0.8, V(last obs) = 2:
    δ2 = 3 + 0.9·2 − 1.5 = 3.3;  δ1 = 2 − 1 = 1 (no bootstrap past the end);
    δ0 = 1 + 0.9·1 − 0.5 = 1.4;  A = (1.4 + 0.72·1, 1, 3.3) = (2.12, 1, 3.3);  targets A + V."""
    learner = Learner(2, 1, PPOSettings(gamma=0.9, gae_lambda=0.8))
    learner.value = lambda params, obs: jnp.full(obs.shape[:-1], 2.0)  # V(last obs)
    column = lambda *v: jnp.array(v, jnp.float32)[:, None]  # noqa: E731 - [T, E = 1]
    batch = Transition(
        obs=jnp.zeros((3, 1, 2)),
        action=jnp.zeros((3, 1, 1)),
        log_prob=column(0, 0, 0),
        value=column(0.5, 1.0, 1.5),
        reward=column(1, 2, 3),
        done=column(0, 1, 0).astype(bool),
        episode_return=column(0, 0, 0),
        success=column(0, 0, 0).astype(bool),
    )
    advantages, targets = learner._gae(None, batch, jnp.zeros((1, 2)))
    np.testing.assert_allclose(advantages[:, 0], [2.12, 1.0, 3.3], rtol=1e-6)
    np.testing.assert_allclose(targets[:, 0], [2.62, 2.0, 4.8], rtol=1e-6)


def test_reach_flag_at_the_shipped_action_repeat_is_ten_gymnasium_steps() -> None:
    """The shipped mountain car (`action_repeat` = 10): each primitive step moves the car as 10
    Gymnasium steps with that action do, and its reward is theirs summed — ten times the
    -0.1·a² penalty of the unclipped action — with the +100 in the step whose physics reached
    the flag, where success is reported.  Guards a penalty (or a dynamics) that ignores
    action_repeat: at action_repeat = 1 both agree whatever it does."""
    gym = pytest.importorskip("gymnasium")
    gym_env = gym.make("MountainCarContinuous-v0").unwrapped
    gym_env.reset(seed=0)
    env = make("mountain_car")
    p, task = env.default_params, TASKS["mountain_car:reach_flag"]
    assert p.action_repeat == 10
    _, state = env.reset(jax.random.PRNGKey(0))
    gym_env.state = np.array([state.position, state.velocity], np.float32)
    step = jax.jit(lambda s, a: env.step(jax.random.PRNGKey(1), s, a, p)[1])
    reward_of = jax.jit(lambda a, s: task.step_reward(a, s, jnp.zeros(0), p))
    for k in range(40):  # energy pumping with actions beyond ±1: reaches the flag
        action = np.array([1.6 if gym_env.state[1] >= 0 else -1.3], np.float32)
        gym_reward, reached = 0.0, False
        for _ in range(p.action_repeat):
            _, r, terminated, *_ = gym_env.step(action)
            reached = reached or terminated
            gym_reward += r - 100.0 * terminated  # Gymnasium pays the +100 at every step there
        gym_reward += 100.0 * reached
        state = step(state, jnp.asarray(action))
        reward, success, _ = reward_of(jnp.asarray(action), state)
        np.testing.assert_allclose(
            [state.position, state.velocity], gym_env.state, rtol=0, atol=1e-5, err_msg=str(k)
        )
        assert bool(success) == reached, k
        np.testing.assert_allclose(float(reward), gym_reward, rtol=1e-5, err_msg=str(k))
        if reached:
            break
    assert reached and k > 3  # the flag was reached, after some pumping


def test_the_untrained_agent_gets_the_update_0_skillset(run_dir: Path, monkeypatch) -> None:
    """`trained` chooses skills of the latest checkpoint, `untrained` of update 0, and the two
    skillsets differ.  Guards an untrained baseline that runs the trained skillset (the
    comparison would then measure nothing); stops before any agent trains."""
    from secli.run import hier_policy

    seen, real = [], hier_policy._skill_env

    def spy(sk, *args):
        seen.append(sk)
        if len(seen) == 2:
            raise KeyboardInterrupt  # both skill agents' environments are built: stop here
        return real(sk, *args)

    monkeypatch.setattr(hier_policy, "_skill_env", spy)
    with pytest.raises(KeyboardInterrupt):
        hier_policy.hier_policy_run(run_dir, iterations=1, force=True)
    trained, untrained = seen
    assert (trained.update, untrained.update) == (20, 0)
    assert float(jnp.abs(trained.pi - untrained.pi).max()) > 1e-4


@pytest.mark.slow
def test_hier_policy_reads_images_with_keypoint_networks(runner, tmp_path: Path, monkeypatch):
    """On QR (an image domain) every agent's policy is a keypoint network over the raw image,
    its head fed the goal and elapsed time; `hier_policy.net: mlp` keeps PPO's MLP.  Guards an
    image agent that flattens pixels into an MLP, or one that reads normalised pixels."""
    from secli.core.nets import KeypointSpec
    from secli.run import hier_policy

    run_dir = tmp_path / "qr"
    # Update 0 only (the agents' networks are checked, not what they learn): no update compiles.
    sets = ["train.updates=0", "method.batch=4", "method.warm_start_samples=64"]
    # An MLP skill policy: its normaliser is fitted, and the agents must not read through it.
    sets += ["method.net=mlp", "method.policy_hidden=[2]", "method.posterior_hidden=[4]"]
    sets += ["stages=[train]"]
    sets += ["hier_policy.num_envs=4", "hier_policy.rollout_skills=2"]
    sets += ["hier_policy.eval_episodes=4", "hier_policy.hidden=[8]"]
    args = ["train", "pipelines/qr_nav_quick.yaml", "--run-dir", str(run_dir)]
    result = runner.invoke(app, [*args, *[x for s in sets for x in ("--set", s)]])
    assert result.exit_code == 0, result.output
    seen, real = [], hier_policy._trainer

    def spy(env, *args, actor_spec):
        seen.append((env, actor_spec))
        return real(env, *args, actor_spec=actor_spec)

    monkeypatch.setattr(hier_policy, "_trainer", spy)
    summary = hier_policy.hier_policy_run(run_dir, iterations=1, log=lambda line: None)
    assert set(summary["agents"]) == {"trained", "untrained", "flat"}
    image = 12 * 12 * 3
    for env, actor in seen:
        assert isinstance(actor, KeypointSpec) and actor.image_shape == (12, 12, 3)
        assert actor.maps == 2 and actor.head.sizes == (
            2 * 2 + env.obs_size - image,
            8,
            env.action_size,
        )
        obs, _ = env.reset(jax.random.PRNGKey(0))
        assert set(np.unique(np.asarray(obs[:image])).tolist()) <= {0.0, 1.0}  # raw pixels
    assert [env.action_size for env, _ in seen] == [4, 4, 2]  # skills of d = 4; 2-D actions

    seen.clear()
    monkeypatch.setattr(
        hier_policy, "_trainer", lambda env, *a, actor_spec: seen.append(actor_spec) or 1 / 0
    )
    config = yaml.safe_load((run_dir / "config.yaml").read_text())
    config["hier_policy"]["net"] = "mlp"
    (run_dir / "config.yaml").write_text(yaml.safe_dump(config))
    with pytest.raises(ZeroDivisionError):
        hier_policy.hier_policy_run(run_dir, iterations=1, log=lambda line: None, force=True)
    assert seen == [None]
