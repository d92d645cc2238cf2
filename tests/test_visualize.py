"""`secli.run.visualize`: the entropy figures of a run, trained or untrained, per domain.

Runs are tiny (a 4-update four-rooms run, a QR run of update 0 only) and the figures use few
skills; the other domains' drawings are checked on synthetic states.
"""

from __future__ import annotations

import json
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from matplotlib.image import imread
from PIL import Image
from rich.console import Console

from secli.config import load_pipeline
from secli.core import posterior as post
from secli.core.skillset import rollout, rollout_trajectory, sample_noise
from secli.envs import env_class, make
from secli.envs.qr import QR_JITTER
from secli.errors import UserError
from secli.run import visualize as vis
from secli.run.train import train

PIPELINES = Path(__file__).parents[1] / "pipelines"
TINY = ["method.batch=4", "method.warm_start_samples=16", "method.normalizer_samples=16"]
SKILLS = 32
ENTROPY = {"h_sn.png", "h_sn_given_z.png", "h_z.png"}


def _run(tmp_path_factory: pytest.TempPathFactory, pipeline: str, *overrides: str) -> Path:
    run_dir = tmp_path_factory.mktemp(pipeline) / "run"
    train(load_pipeline(PIPELINES / pipeline, overrides), run_dir, console=Console(quiet=True))
    return run_dir


def _assert_pngs(paths: list[Path], names: set[str]) -> None:
    assert {p.name for p in paths} == names
    for path in paths:
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", path
        pixels = imread(path)[..., :3]
        assert pixels.var() > 1e-3, f"{path} is blank"


def _points(fig) -> list[np.ndarray]:
    """The (x, y) points of each non-empty scatter of a figure's axes, in drawing order."""
    offsets = [np.asarray(c.get_offsets()) for c in fig.axes[0].collections]
    return [o for o in offsets if len(o)]


def _title(path: Path) -> str:
    with Image.open(path) as image:
        return image.text["Title"]


@pytest.fixture(scope="module")
def nav(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 4-update four-rooms run (checkpoints 0, 2, 4) with two eval records of update 4."""
    run_dir = _run(
        tmp_path_factory,
        "four_rooms_nav_smoke.yaml",
        *("train.updates=4", "train.checkpoint_every=2", "train.log_every=1"),
    )
    records = [{"update": 4, "mi_nats": 9.0, "mi_stderr": 0.5}]
    records.append({"update": 4, "mi_nats": 1.234, "mi_stderr": 0.056})  # the latest one counts
    (run_dir / "eval.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    return run_dir


@pytest.mark.slow
def test_trained_run_writes_every_figure(nav: Path) -> None:
    paths = vis.visualize_run(nav, skills=SKILLS)
    assert all(p.parent == nav / "figures" for p in paths)
    _assert_pngs(paths, ENTROPY | {"curve.png", "before_after.png"})
    title = _title(nav / "figures" / "h_sn.png")
    assert "four_rooms_nav" in title and "skillset_empowerment" in title
    assert "update 4, eval MI 1.23 ± 0.06 nats" in title


def test_untrained_figures_coexist(nav: Path, tmp_path: Path) -> None:
    paths = vis.visualize_run(nav, out=tmp_path / "figs", untrained=True, skills=SKILLS, seed=1)
    _assert_pngs(paths, {name.replace(".png", "_untrained.png") for name in ENTROPY})
    assert "update 0, eval MI: not evaluated" in _title(paths[0])
    # A checkpoint folder works as a target too.
    paths = vis.visualize_run(nav / "checkpoints" / "2", out=tmp_path / "figs", skills=SKILLS)
    assert {p.name for p in paths} >= ENTROPY | {"before_after.png"}
    assert len(list((tmp_path / "figs").glob("*.png"))) == len(ENTROPY) * 2 + 2


def test_bad_input_is_a_user_error(nav: Path, tmp_path: Path) -> None:
    (tmp_path / "file").write_text("x")
    with pytest.raises(UserError, match="is a file, not a directory"):
        vis.visualize_run(nav, out=tmp_path / "file", skills=SKILLS)
    with pytest.raises(UserError, match="need at least 16"):
        vis.visualize_run(nav, skills=4)
    with pytest.raises(UserError, match="no such directory"):
        vis.visualize_run(tmp_path / "missing")


@pytest.mark.slow
def test_qr_run_writes_the_rollout_strip(tmp_path_factory: pytest.TempPathFactory) -> None:
    run_dir = _run(tmp_path_factory, "qr_nav_quick.yaml", "train.updates=0", *TINY)
    paths = vis.visualize_run(run_dir, skills=SKILLS)
    # Update 0 only and no metrics: no curve and no before/after montage.
    _assert_pngs(paths, ENTROPY | {"rollout.png"})


@pytest.mark.parametrize("env_id", ["four_rooms_pnp", "qr_pnp", "mountain_car", "ant"])
def test_drawings_of_other_domains(env_id: str, tmp_path: Path) -> None:
    """The drawing functions take numpy arrays: synthetic states of the domains not run above
    (ant: its class only, so brax is not needed)."""
    env = env_class(env_id)()
    rng = np.random.default_rng(0)
    box = {"mountain_car": ([-1.2, -0.07], [0.6, 0.07])}.get(env_id, (0.0, 10.0))
    states = rng.uniform(*box, (48, env.underlying_size))
    data = vis._Data(
        start=states[0],
        state_n=states,
        rep_state_n=states.reshape(4, 12, -1),
        z=rng.uniform(-1, 1, (4, 3)),
        post_z=rng.normal(0, 0.3, (4, 5, 3)),
        frames=np.ones((4, 6, 3)),
        phi=np.float32(0.0),
    )
    layout = env.plot_layout(env.default_params)
    figures = {
        "h_sn.png": vis._draw_h_sn(layout, data, rng, "head"),
        "h_sn_given_z.png": vis._draw_h_sn_given_z(layout, data, rng, "head"),
        "h_z.png": vis._draw_h_z(data, "head"),
    }
    # What is plotted is the data: each body's (x, y) per skill-terminating state (QR: the 2x2
    # body's centre (col + 1, row + 1), jittered), the skills and the posterior samples.
    if env_id in ("mountain_car", "ant"):  # the car's (x, v); the torso's (x, y)
        bodies = [states[:, :2]]
    elif env_id == "qr_pnp":
        bodies = [states[:, [1, 0]] + 1.0, states[:, [3, 2]] + 1.0]
    else:
        bodies = [states[:, :2], states[:, 2:4]]
    jitter = QR_JITTER + 1e-6 if env_id.startswith("qr") else 1e-6
    plotted = _points(figures["h_sn.png"])
    assert len(plotted) == len(bodies)
    for got, want in zip(plotted, bodies, strict=True):
        assert got.shape == want.shape and np.all(np.abs(got - want) <= jitter)
    plotted = _points(figures["h_sn_given_z.png"])
    per_skill = [b.reshape(4, 12, 2) for b in bodies]
    repeated = [per_skill[j][i] for i in range(4) for j in range(len(bodies))]
    assert len(plotted) == len(repeated) + len(bodies)  # and the start, per body
    for got, want in zip(plotted, repeated, strict=False):
        assert got.shape == want.shape and np.all(np.abs(got - want) <= jitter)
    plotted = _points(figures["h_z.png"])
    for i in range(4):
        np.testing.assert_allclose(plotted[2 * i], data.z[i : i + 1, :2])
        np.testing.assert_allclose(plotted[2 * i + 1], data.post_z[i, :, :2])
    _assert_pngs([vis._save(fig, tmp_path / name) for name, fig in figures.items()], ENTROPY)


def test_rollout_trajectory_ends_where_rollout_does() -> None:
    env = make("four_rooms_pnp")  # stochastic: the environment keys must line up
    noise = sample_noise(jax.random.PRNGKey(1), 3, 2, env.horizon, env.action_size)

    def mean_action(obs):
        return jnp.tanh(obs[..., ::-1] - 1.0)

    obs, states = rollout_trajectory(env, env.default_params, mean_action, noise, 0.1)
    obs_n, state_n = rollout(env, env.default_params, mean_action, noise, 0.1, 1)
    obs0, state0 = env.reset(jax.random.PRNGKey(0), env.default_params)
    assert obs.shape == (env.horizon + 1, 3, env.observation_size)
    assert states.shape == (env.horizon + 1, 3, env.underlying_size)
    np.testing.assert_array_equal(obs[0], np.broadcast_to(obs0, obs[0].shape))
    np.testing.assert_array_equal(states[0], np.broadcast_to(env.underlying(state0), (3, 4)))
    np.testing.assert_array_equal(obs[-1], obs_n[0])
    np.testing.assert_array_equal(states[-1], state_n[0])
    assert not np.array_equal(states[1], states[-1])


def test_posterior_gaussian_matches_log_prob() -> None:
    spec = post.posterior_spec(3, 2, (8,))
    psi = jax.random.normal(jax.random.PRNGKey(0), (spec.num_params,))
    x, u = jax.random.normal(jax.random.PRNGKey(1), (5, 3)), jnp.full((5, 2), 0.3)
    mean, log_std = post.gaussian(spec, psi, x)
    want = -0.5 * ((u - mean) / jnp.exp(log_std)) ** 2 - log_std - 0.5 * np.log(2 * np.pi)
    np.testing.assert_allclose(post.log_prob(spec, psi, x, u), want.sum(-1), rtol=1e-5)
    assert bool(jnp.all((log_std >= post.LOG_STD_MIN) & (log_std <= post.LOG_STD_MAX)))
