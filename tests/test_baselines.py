"""Baselines: each trains on its own objective and goes through the common train/eval stages."""

from __future__ import annotations

import json
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from secli.algos import make_algorithm
from secli.algos.rig import latent_goal
from secli.cli import app
from secli.config import load_pipeline
from secli.core.vae import train_vae

PIPELINES = Path(__file__).parents[1] / "pipelines"
VIC = PIPELINES / "vic_four_rooms_nav_quick.yaml"
GCRL = PIPELINES / "gcrl_four_rooms_nav_quick.yaml"
RIG = PIPELINES / "rig_qr_nav_quick.yaml"
TINY_VAE = ["method.vae_samples=512", "method.vae_steps=300", "method.vae_hidden=[16]"]
SMALL = ["method.batch=32", "method.normalizer_samples=256", "method.posterior_hidden=[32]"]


def _train_bound(pipeline: Path, overrides: list[str], updates: int = 600):
    """(final state, mi_train of every update) of a short in-process training run."""
    cfg = load_pipeline(pipeline, overrides)
    env = cfg.env.make()
    algo = make_algorithm(env, env.default_params, cfg.method)
    state = jax.jit(algo.init)(jax.random.PRNGKey(0))
    update = jax.jit(algo.update)
    bound = []
    for i in range(updates):
        state, metrics = update(state, jax.random.PRNGKey(i))
        bound.append(float(metrics["mi_train"]))
    return state, np.mean(bound[:20]), np.mean(bound[-50:])


@pytest.mark.slow
def test_vic_raises_its_own_objective() -> None:
    state, first, last = _train_bound(VIC, SMALL)
    assert first < 0.0 < 1.0 < last, (first, last)  # no information at first (≈ -0.35 for d = 2)
    assert jnp_max_abs(state.policy.log_std - np.log(0.1)) < 1e-6  # std stays sigma0


def jnp_max_abs(x) -> float:
    return float(np.max(np.abs(np.asarray(x))))


@pytest.mark.slow
@pytest.mark.parametrize("pipeline", [VIC, GCRL, RIG], ids=["vic", "gcrl", "rig"])
def test_run_trains_and_evaluates(runner, tmp_path: Path, pipeline: Path) -> None:
    run_dir = tmp_path / "run"
    overrides = [*SMALL, "train.updates=30", "train.checkpoint_every=10", "eval.samples=512"]
    overrides += ["eval.repeats=2"]
    if pipeline != VIC:
        overrides.remove("method.posterior_hidden=[32]")
    if pipeline == RIG:
        overrides += TINY_VAE
    args = ["run", str(pipeline), "--run-dir", str(run_dir), *(f"--set={o}" for o in overrides)]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    [record] = [json.loads(line) for line in (run_dir / "eval.jsonl").read_text().splitlines()]
    assert record["method"] == pipeline.stem.split("_")[0] and record["update"] == 30
    assert np.isfinite(record["mi_nats"]) and record["phi"] == 0.0
    metrics = [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]
    assert {"mi_train", "phi", "value_loss"} <= set(metrics[-1])
    assert ("vae_loss" in metrics[-1]) == (pipeline == RIG)


def test_gcrl_goals_are_uniform_over_the_reachable_states() -> None:
    env = load_pipeline(PIPELINES / "gcrl_four_rooms_pnp_quick.yaml").env.make()
    p = env.default_params  # rooms centred at (±6, ±6), offsets within ±5
    u = jax.random.uniform(jax.random.PRNGKey(0), (100_000, 4), minval=-1.0, maxval=1.0)
    g = np.asarray(env.reachable_goal(u, p))
    centre = np.sign(g[:, :2]) * 6.0
    assert np.all(np.abs(g[:, :2] - centre) <= 5.0 + 1e-5)
    assert np.all(np.abs(g[:, 2:] - centre) <= 5.0 + 1e-5)  # the object shares the agent's room
    rooms = np.unique(np.sign(g[:, :2]), axis=0, return_counts=True)[1]
    np.testing.assert_allclose(rooms / len(g), 0.25, atol=0.01)
    offsets = (g[:, :2] - centre).ravel()
    np.testing.assert_allclose(
        np.histogram(offsets, bins=10, range=(-5, 5))[0] / offsets.size, 0.1, atol=0.01
    )
    nav = load_pipeline(PIPELINES / "gcrl_four_rooms_nav_quick.yaml").env.make()
    assert nav.log_goal_density(nav.default_params) == pytest.approx(-np.log(4 * 10**2))
    assert env.log_goal_density(p) == pytest.approx(-np.log(4 * 10**4))


@pytest.mark.slow
def test_gcrl_raises_its_own_objective() -> None:
    _, first, last = _train_bound(GCRL, SMALL[:2])
    assert last > first + 5.0, (first, last)


def test_rig_latent_goals_are_the_probit_of_the_skill() -> None:
    """RIG's goal in the VAE's latent space is Φ⁻¹((u + 1)/2): the prior's quantile of the
    unit skill (its update runs in test_run_trains_and_evaluates[rig])."""
    u = jnp.array([[-1.0, -0.5, 0.0, 1.0]])
    np.testing.assert_allclose(latent_goal(u)[0, 1:3], [-0.6745, 0.0], atol=1e-3)
    assert np.all(np.isfinite(latent_goal(u)))


@pytest.mark.slow
def test_policy_skill_gain_scales_only_the_condition_rows() -> None:
    """The baselines' initial policy takes the same skill-input gain as Skillset Empowerment's."""

    def actor(*overrides: str):
        cfg = load_pipeline(VIC, [*SMALL, *overrides])
        env = cfg.env.make()
        algo = make_algorithm(env, env.default_params, cfg.method)
        return algo, jax.jit(algo.init)(jax.random.PRNGKey(0)).policy.actor

    (algo, plain), (_, gained) = actor(), actor("method.policy_skill_gain=4")
    obs, hidden = algo.env.observation_size, algo.policy_spec.sizes[1]
    ratio = np.ones(algo.policy_spec.num_params)
    ratio[obs * hidden : (obs + algo.condition_size) * hidden] = 4.0
    np.testing.assert_allclose(gained, plain * ratio, rtol=1e-6)


@pytest.mark.slow
@pytest.mark.parametrize("net", ["keypoint", "mlp"])
def test_rig_encoder_carries_the_agents_cell(net: str) -> None:
    """A linear probe from the VAE's latent means to the agent's cell, on held-out reachable
    observations: R² ≥ 0.95 for the keypoint encoder (the shipped one, the posteriors' keypoint
    network; measured 0.99 against 0.90 untrained), ≥ 0.15 for the MLP encoder (measured 0.19
    against 0.10; 0.46 with the shipped VAE sizes), and clearly above the untrained encoder's;
    an encoder that ignores its input reads 0."""
    overrides = ["method.vae_samples=2048", "method.vae_steps=800", f"method.net={net}"]
    cfg = load_pipeline(RIG, overrides)
    env = cfg.env.make()
    algo = make_algorithm(env, env.default_params, cfg.method)

    def observations(key, n):  # as env.reachable_observation draws them, with their cells
        keys = jax.random.split(key, n)
        obs = jax.vmap(env.reachable_observation, (0, None))(keys, env.default_params)
        cells = jax.vmap(lambda k: jax.random.randint(jax.random.split(k)[0], (1, 2), 0, 11))(keys)
        return obs, cells[:, 0].astype(jnp.float32)

    def probe_r2(params) -> float:
        x, cells = observations(jax.random.PRNGKey(7), 2048)
        mean, _ = algo.vae.encode(params, x)
        a = jnp.concatenate([mean, jnp.ones((len(x), 1))], 1)
        w = jnp.linalg.lstsq(a[:1024], cells[:1024])[0]
        residual = cells[1024:] - a[1024:] @ w
        return 1.0 - float(
            jnp.sum(residual**2) / jnp.sum((cells[1024:] - cells[1024:].mean(0)) ** 2)
        )

    hp = cfg.method
    data, _ = observations(jax.random.PRNGKey(1), hp.vae_samples)
    params, losses = train_vae(
        algo.vae, jax.random.PRNGKey(2), data, hp.vae_steps, hp.vae_batch, hp.vae_lr
    )
    assert float(losses[-20:].mean()) < float(losses[:20].mean()) - 50.0  # the ELBO improves
    untrained = algo.vae.init(jax.random.PRNGKey(2))
    trained_r2, untrained_r2 = probe_r2(params), probe_r2(untrained)
    print(f"linear probe R² of the agent's cell: {trained_r2:.2f} (untrained {untrained_r2:.2f})")
    assert trained_r2 >= {"keypoint": 0.95, "mlp": 0.15}[net]
    assert trained_r2 > untrained_r2 + 0.05


@pytest.mark.slow
def test_rig_raises_its_latent_goal_objective() -> None:
    """300 PPO updates on qr_nav with a tiny VAE: RIG's objective, computed here from the
    encoder's means (E[log N(Φ⁻¹((u+1)/2); μ_enc(s_n), σ_g²) − log N(Φ⁻¹((u+1)/2); 0, 1)] over
    2048 fixed skills), rises by more than 15 nats (measured −211 → −182).  Guards a reward with
    its sign flipped (PPO would then push the goals away) or read from the wrong state."""
    from scipy.stats import norm

    from secli.core.skillset import rollout, sample_noise

    cfg = load_pipeline(RIG, [*TINY_VAE, *SMALL[:2]])
    env, hp = cfg.env.make(), cfg.method
    algo = make_algorithm(env, env.default_params, hp)
    state = jax.jit(algo.init)(jax.random.PRNGKey(0))
    horizon = int(env.default_params.horizon)
    noise = sample_noise(jax.random.PRNGKey(5), 2048, hp.skill_dim, horizon, env.action_size)
    goal = norm.ppf(np.clip((np.asarray(noise.u, np.float64) + 1) / 2, 1e-6, 1 - 1e-6))

    @jax.jit
    def encoded(state):  # μ_enc(s_n) [2048, d] of the policy's rollouts
        phi, pi = algo.greedy(state)
        z = jnp.exp(phi) * noise.u
        policy = lambda o: algo.policy_mean(pi, state.norm, o, z[None])  # noqa: E731
        obs, _ = rollout(env, env.default_params, policy, noise, hp.sigma0, 1)
        return algo.vae.encode(state.extra[0], obs[0])[0]

    def objective(state) -> float:
        mean = np.asarray(encoded(state), np.float64)
        log_q, log_p = norm.logpdf(goal, mean, hp.goal_std), norm.logpdf(goal)
        return float(np.mean(np.sum(log_q - log_p, -1)))

    before = objective(state)
    step = jax.jit(algo.update)
    for i in range(300):
        state, _ = step(state, jax.random.PRNGKey(i))
    after = objective(state)
    print(f"RIG objective {before:.1f} -> {after:.1f} nats")
    assert after > before + 15.0, (before, after)
