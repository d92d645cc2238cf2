"""Bring your own environment: `module:Class` ids, `register`, entry points, the gymnax adapter,
env-agnostic figures, TensorBoard curves."""

from __future__ import annotations

import importlib.metadata
import json
import os
import struct
from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from PIL import Image

from secli import envs
from secli.cli import app
from secli.config import load_pipeline
from secli.envs import Env, make, register
from secli.errors import UserError
from secli.run import visualize as vis
from secli.run.run_dir import load_skillset

TINY = [
    "train.updates=4",
    "train.log_every=2",
    "train.checkpoint_every=2",
    "method.batch=4",
    "method.warm_start_samples=16",
    "method.normalizer_samples=16",
    "eval.samples=256",
    "eval.repeats=1",
    "visualize.skills=32",
]


class Walker(Env):
    """A test module's own environment: a 3-D random walk pushed by a 2-D action (no plot
    layout, no description: only what the interface requires)."""

    observation_size = 3
    action_size = 2
    underlying_size = 3

    class Params(NamedTuple):
        horizon: int = 3
        noise: float = 0.05

    def reset(self, key, params=None):
        state = jnp.zeros(3, jnp.float32)
        return state, state

    def step(self, key, state, action, params=None):
        p = self.default_params if params is None else params
        push = jnp.concatenate([jnp.clip(action, -1.0, 1.0), jnp.zeros(1)])
        state = state + 0.3 * push + p.noise * jax.random.normal(key, (3,))
        return state, state, jnp.float32(0.0), jnp.bool_(False), {}

    def underlying(self, state):
        return state


class NoStep(Env):
    observation_size = action_size = underlying_size = 1

    class Params(NamedTuple):
        horizon: int = 1

    def reset(self, key, params=None):
        return jnp.zeros(1), jnp.zeros(1)

    def underlying(self, state):
        return state


def _pipeline(tmp_path: Path, env_id: str, skill_dim: int = 2) -> Path:
    path = tmp_path / "user.yaml"
    path.write_text(
        f"name: user\nenv:\n  id: {env_id}\nmethod:\n  id: skillset_empowerment\n"
        f"  skill_dim: {skill_dim}\n  policy_hidden: [8]\n  posterior_hidden: [16]\n"
        "stages: [train, eval, visualize]\n",
        encoding="utf-8",
    )
    return path


@pytest.mark.slow
def test_an_env_in_a_test_module_runs_through_train_eval_visualize(runner, tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    sets = [f"--set={s}" for s in TINY]
    pipeline = _pipeline(tmp_path, f"{__name__}:Walker")
    result = runner.invoke(app, ["run", str(pipeline), "--run-dir", str(run_dir), *sets])
    assert result.exit_code == 0, result.output
    assert "trained to update 4/4" in result.stdout and "skillset size" in result.stdout
    figures = run_dir / "figures"
    for name in ("h_sn.png", "h_sn_given_z.png", "h_z.png", "curve.png", "before_after.png"):
        with Image.open(figures / name) as image:
            assert np.asarray(image.convert("L")).std() > 5, name  # not blank
    assert not (figures / "rollout.png").exists()  # no image_shape: no observation strip
    # The scatter of h_sn holds the skill-terminating states' first two underlying dims.
    sk = load_skillset(run_dir)
    data = vis._figure_data(jax.random.PRNGKey(0), sk, 32)
    layout = sk.compiled.env.plot_layout(sk.compiled.env_params)
    assert layout.xlabel == "underlying[0]" and layout.ylabel == "underlying[1]"
    fig = vis._draw_h_sn(layout, data, np.random.default_rng(0), "head")
    [plotted] = [np.asarray(c.get_offsets()) for c in fig.axes[0].collections]
    np.testing.assert_allclose(plotted, data.state_n[:, :2])
    assert np.ptp(plotted, axis=0).min() > 0.01  # the skills end in different places


def test_import_path_errors_are_one_line(runner, tmp_path: Path) -> None:
    cases = {
        "no_such_module_xyz:Env": "cannot import no_such_module_xyz (ModuleNotFoundError",
        f"{__name__}:Missing": f"module {__name__} has no Missing",
        f"{__name__}:NoStep": "NoStep is not a secli environment: needs step",
        f"{__name__}:TINY": "is not a subclass of secli.envs.Env",
    }
    for env_id, message in cases.items():
        result = runner.invoke(app, ["validate", str(_pipeline(tmp_path, env_id))])
        assert result.exit_code == 2, (env_id, result.output)
        [line] = result.stderr.splitlines()
        assert line.startswith("secli: error: ") and "env.id: " in line and message in line, line


def test_register_refuses_a_duplicate_id_and_sees_the_class(monkeypatch) -> None:
    monkeypatch.setattr(envs, "_REGISTERED", {})
    monkeypatch.setattr(envs, "_SOURCES", {})
    register("walker", Walker)
    assert "walker" in envs.list_envs() and envs.param_defaults("walker") == {
        "horizon": 3,
        "noise": 0.05,
    }
    assert make("walker", noise=0.5).default_params.noise == 0.5
    for taken in ("walker", "four_rooms_nav"):
        with pytest.raises(UserError, match=f"env id '{taken}' is already registered"):
            register(taken, Walker)


def test_an_entry_point_env_is_listed_by_secli_envs(runner, monkeypatch) -> None:
    point = importlib.metadata.EntryPoint("walker-ep", f"{__name__}:Walker", "secli.envs")
    monkeypatch.setattr(envs, "_entry_points", lambda: [point])
    monkeypatch.setattr(envs, "_REGISTERED", {})
    monkeypatch.setattr(envs, "_SOURCES", {})
    result = runner.invoke(app, ["envs"], env={"COLUMNS": "250"})
    assert result.exit_code == 0, result.output
    [row] = [line for line in result.stdout.splitlines() if "walker-ep" in line]
    assert f"entry point {__name__}:Walker" in row and "2 continuous" in row


def test_gymnax_adapter_steps_as_gymnax_does() -> None:
    env = make("gymnax:Pendulum-v1")
    inner, inner_params = env.gymnax_env, env.gymnax_params
    assert (env.observation_size, env.action_size) == (3, 1)
    obs, state = env.reset(jax.random.PRNGKey(7))  # the key is ignored: one start state
    want_obs, want = inner.reset_env(jax.random.PRNGKey(0), inner_params)
    np.testing.assert_array_equal(obs, want_obs)
    step = jax.jit(env.step)
    inner_step = jax.jit(lambda k, s, a: inner.step_env(k, s, a, inner_params))
    keys = jax.random.split(jax.random.PRNGKey(1), 120)
    actions = jax.random.uniform(jax.random.PRNGKey(2), (120, 1), minval=-1.5, maxval=1.5)
    for key, action in zip(keys, actions, strict=True):
        obs, state, reward, _, _ = step(key, state, action)
        # Pendulum's torque is [-2, 2]: secli's [-1, 1] is clipped, then scaled by 2.
        want_obs, want, want_reward, _, _ = inner_step(key, want, 2.0 * jnp.clip(action, -1, 1))
        np.testing.assert_allclose(obs, want_obs, rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(reward, want_reward, rtol=1e-6, atol=1e-6)


@pytest.mark.slow
def test_gymnax_env_trains_and_evaluates(runner, tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    pipeline = _pipeline(tmp_path, "gymnax:Pendulum-v1")
    sets = [f"--set={s}" for s in TINY] + ["--set=stages=[train, eval]"]
    result = runner.invoke(app, ["run", str(pipeline), "--run-dir", str(run_dir), *sets])
    assert result.exit_code == 0, result.output
    assert "trained to update 4/4" in result.stdout and "skillset size" in result.stdout


def test_gymnax_discrete_actions_are_refused_in_one_line(runner, tmp_path: Path) -> None:
    result = runner.invoke(app, ["validate", str(_pipeline(tmp_path, "gymnax:CartPole-v1"))])
    assert result.exit_code == 2
    [line] = result.stderr.splitlines()
    assert "its actions are Discrete" in line and "Box action space" in line


def test_hier_policy_says_an_unknown_env_has_no_task(tmp_path: Path) -> None:
    path = _pipeline(tmp_path, f"{__name__}:Walker")
    with pytest.raises(UserError, match="secli has no downstream task for it"):
        load_pipeline(path, ["stages=[train, hier_policy]"])


def _events(path: Path) -> list:
    """The events of one TensorBoard event file (TFRecord: length u64, its crc u32, the record,
    its crc u32)."""
    from tensorboardX.proto.event_pb2 import Event

    data, events = path.read_bytes(), []
    while data:
        (length,) = struct.unpack("<Q", data[:8])
        events.append(Event.FromString(data[12 : 12 + length]))
        data = data[16 + length :]
    return events


def test_tensorboard_events_hold_the_logged_metrics(smoke_cli, tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    result = smoke_cli(run_dir, "--set", "train.tensorboard=true", "--set", "train.updates=4")
    assert result.exit_code == 0, result.output
    [events] = list((run_dir / "tensorboard").glob("events.out.tfevents.*"))
    scalars = {
        (value.tag, event.step): value.simple_value
        for event in _events(events)
        for value in event.summary.value
    }
    lines = [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]
    assert [r["update"] for r in lines] == [2, 4]
    for record in lines:
        for name, value in record.items():
            if name != "update":
                assert scalars[(name, record["update"])] == pytest.approx(value, rel=1e-6)


def test_tensorboard_resume_purges_events_past_the_checkpoint(smoke_cli, tmp_path: Path) -> None:
    """A resumed session's event file opens with TensorBoard's purge marker at the update after
    the checkpoint it resumed from, so the reader drops what a killed session logged past it."""
    run_dir = tmp_path / "run"
    board = ("--set", "train.tensorboard=true")
    assert smoke_cli(run_dir, *board, "--set", "train.updates=4").exit_code == 0
    result = smoke_cli(run_dir, *board, "--set", "train.updates=6", "--resume")
    assert result.exit_code == 0, result.output
    files = list((run_dir / "tensorboard").glob("events.out.tfevents.*"))
    # Each session writes its own file, even when both open within the same second.
    [first] = [f for f in files if f.name.endswith(f".from0.pid{os.getpid()}")]
    [second] = [f for f in files if f.name.endswith(f".from4.pid{os.getpid()}")]
    [marker] = [e for e in _events(second) if e.HasField("session_log")]
    assert marker.session_log.status == marker.session_log.START and marker.step == 5
    assert {e.step for e in _events(second) if e.summary.value} == {6}
    assert {e.step for e in _events(first) if e.summary.value} == {2, 4}
