"""The evaluation protocol (`secli.core.evaluate.evaluate`) against answers computed here."""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.stats import norm, truncnorm

from secli.core.evaluate import EvalSettings, evaluate
from secli.core.skillset import Skillset

SETTINGS = EvalSettings(
    samples=4096, repeats=5, max_steps=6000, eval_every=200, patience=5, posterior_hidden=(32, 32)
)


class _Walk:
    """A random walk in the plane: s_{t+1} = s_t + a_t, observed exactly, from s_0 = 0."""

    observation_size = underlying_size = action_size = 2
    image_shape = None

    class Params(NamedTuple):
        horizon: int = 4

    def reset(self, key, params):
        return jnp.zeros(2), jnp.zeros(2)

    def step(self, key, state, action, params):
        s = state + action
        return s, s, jnp.float32(0), jnp.bool_(False), {}

    def underlying(self, state):
        return state


def _walk_bounds(tau: float, d: int) -> tuple[float, float]:
    """For s = u + N(0, τ²·I), u ~ U[-1, 1]^d: the true I(u; s) and the best bound a diagonal-
    Gaussian posterior can reach (q(u | s) with the moments of the truncated-normal p(u | s)),
    nats, by quadrature over s per dimension."""
    s = np.linspace(-1 - 10 * tau, 1 + 10 * tau, 40001)
    ds = s[1] - s[0]
    p = 0.5 * (norm.cdf((s + 1) / tau) - norm.cdf((s - 1) / tau))
    h_s = -np.sum(p * np.log(np.maximum(p, 1e-300))) * ds
    true = d * (h_s - 0.5 * np.log(2 * np.pi * np.e * tau**2))
    var = truncnorm.var((-1 - s) / tau, (1 - s) / tau, loc=s, scale=tau)
    best = d * (np.log(2) - np.sum(p * 0.5 * np.log(2 * np.pi * np.e * var)) * ds)
    return float(true), float(best)


@pytest.mark.slow
def test_random_walk_known_answer_with_repeats() -> None:
    """A skill carried over n = 4 steps, σ0 noise each: s_n = u + N(0, n·σ0²).  The estimate
    sits just under the best diagonal-Gaussian bound (3.287 nats; the true MI is 3.334);
    the repeats differ (guards one key for every repeat) by about the sampling error of a
    test split (≈ 0.035 nats: guards repeats sharing their samples), and the standard error is
    their spread / √repeats (guards a wrong formula).  A rollout of fewer steps, a φ not
    cancelled or a posterior scored on the wrong skills reads far from 3.29."""
    horizon, sigma0, phi, d = 4, 0.05, 0.7, 2
    true, best = _walk_bounds(sigma0 * np.sqrt(horizon), d)
    policy = lambda obs, z: z[None] * np.exp(-phi) / horizon  # noqa: E731 (reaches u after n steps)
    skillset = Skillset(_Walk(), _Walk.Params(horizon), policy, jnp.float32(phi), sigma0, d)
    r = evaluate(jax.random.PRNGKey(0), skillset, SETTINGS)
    values = np.array(r.per_repeat)
    print(f"walk: {r.mi_nats:.3f} ± {r.mi_stderr:.3f} nats; best {best:.3f}, true {true:.3f}")
    assert best - 0.1 < r.mi_nats < best + 0.03, (r.mi_nats, best)
    assert r.mi_nats < true
    assert len(values) == SETTINGS.repeats and len(set(values.tolist())) == SETTINGS.repeats
    assert r.mi_nats == pytest.approx(values.mean(), abs=1e-6)
    assert r.mi_stderr == pytest.approx(values.std(ddof=1) / np.sqrt(len(values)), rel=1e-5)
    # Each repeat's error is mostly its test split's sampling error: per-sample log-likelihood
    # of a Gaussian fit has variance ≈ d/2, over 20 % of the samples.
    sampling = np.sqrt(d / 2 / (0.2 * SETTINGS.samples))
    assert 0.35 * sampling < values.std(ddof=1) < 2.5 * sampling, (values, sampling)
    assert r.mi_underlying_nats == r.mi_nats  # observation = state: the same fit reused


class _Cluttered(_Walk):
    """One step: s_1 = [a, ε] with ε fresh noise in 60 dimensions that carries nothing."""

    observation_size = underlying_size = 62

    def reset(self, key, params):
        return jnp.zeros(62), jnp.zeros(62)

    def step(self, key, state, action, params):
        s = jnp.concatenate([action, jax.random.normal(key, (60,))])
        return s, s, jnp.float32(0), jnp.bool_(False), {}


@pytest.mark.slow
def test_the_posterior_is_scored_on_held_out_rows_only() -> None:
    """512 samples of u + N(0, 0.3²) among 60 noise inputs, a large posterior: it learns its
    training rows' noise before its validation loss stops improving.  Measured on these seeds:
    0.36-0.42 nats on the held-out rows, 0.96-1.57 on its own training rows (the best
    diagonal-Gaussian bound is 1.36).  Guards scoring on the training rows."""
    settings = EvalSettings(
        samples=512,
        repeats=2,
        max_steps=4000,
        eval_every=20,
        patience=20,
        posterior_hidden=(256, 256),
    )
    policy = lambda obs, z: z[None]  # noqa: E731 (φ = 0: the action mean is u)
    skillset = Skillset(_Cluttered(), _Cluttered.Params(1), policy, jnp.float32(0.0), 0.3, 2)
    r = evaluate(jax.random.PRNGKey(0), skillset, settings)
    print(f"cluttered: {r.per_repeat}")
    assert 0.1 < r.mi_nats < 0.7, r.per_repeat


@pytest.mark.slow
def test_the_test_rows_play_no_part_in_fitting_or_selecting_the_posterior(monkeypatch) -> None:
    """Two sample sets that differ only in the rows the protocol holds out for scoring give the
    posterior the same normalised training and validation rows, the same early stopping and the
    same parameters: the held-out rows reach the posterior only when it is scored.  Guards a
    normaliser fitted on every row, and training or early stopping on the test rows."""
    from secli.core import evaluate as ev

    settings = EvalSettings(samples=200, max_steps=60, eval_every=20, patience=2)
    key, n = jax.random.PRNGKey(3), 200
    obs = jax.random.normal(jax.random.PRNGKey(4), (n, 3))
    u = jax.random.uniform(jax.random.PRNGKey(5), (n, 2), minval=-1, maxval=1)
    perm = np.asarray(jax.random.permutation(jax.random.fold_in(key, 1), n))
    test_rows = perm[int(n * settings.train_fraction) + int(n * settings.val_fraction) :]
    obs_b = obs.at[test_rows].set(100.0 * obs[test_rows] + 7.0)
    u_b = u.at[test_rows].set(-u[test_rows])
    seen: list[tuple] = []
    real_fit, real_score = ev.post.fit_early_stopping, ev.post.mi_estimate

    def fit(key, spec, *rows, **kw):
        seen.append(tuple(np.asarray(r) for r in rows))
        result = real_fit(key, spec, *rows, **kw)
        seen.append((np.asarray(result.psi),))
        return result

    def score(spec, psi, x, z):
        seen.append((np.asarray(psi),))
        return real_score(spec, psi, x, z)

    monkeypatch.setattr(ev.post, "fit_early_stopping", fit)
    monkeypatch.setattr(ev.post, "mi_estimate", score)
    mi_a = float(ev.held_out_mi(key, obs, u, settings))
    mi_b = float(ev.held_out_mi(key, obs_b, u_b, settings))
    half = len(seen) // 2
    assert half == 3
    for a, b in zip(seen[:half], seen[half:], strict=True):
        for x, y in zip(a, b, strict=True):
            np.testing.assert_array_equal(x, y)
    assert mi_a != mi_b  # the test rows do reach the score: the check above could fail
