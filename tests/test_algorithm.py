"""Skillset Empowerment core: the MI estimator, the perturbed policy, critic signs, learning."""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax
import pytest

from secli.algos.skillset_empowerment import SkillsetEmpowerment
from secli.config import load_pipeline
from secli.core import posterior as post
from secli.core.evaluate import NO_INFORMATION_PER_DIM, EvalSettings, evaluate, held_out_mi
from secli.core.nets import MLPSpec, coordinates, init_mlp, mlp_apply, mlp_apply_perturbed
from secli.core.skillset import Skillset, fit_normalizer, rollout, sample_noise

FAST_EVAL = EvalSettings(samples=4096, repeats=1, max_steps=6000, eval_every=200, patience=5)


def test_perturbed_forward_equals_copied_parameters():
    spec = MLPSpec((4, 8, 6, 3))
    flat = init_mlp(jax.random.PRNGKey(0), spec)
    coords = coordinates(spec)
    index = jnp.arange(spec.num_params)  # every coordinate: weights and biases of all layers
    delta = jnp.linspace(-0.3, 0.3, spec.num_params)
    x = jax.random.normal(jax.random.PRNGKey(1), (spec.num_params, 5, 4))
    got = mlp_apply_perturbed(spec, flat, coords, index, delta, x)
    want = jax.vmap(lambda i, d, xx: mlp_apply(spec, flat.at[i].add(d), xx))(index, delta, x)
    np.testing.assert_allclose(got, want, atol=1e-5)


@pytest.mark.slow
def test_mi_estimator_known_answer():
    """s_n = z + N(0, σ²): I ≈ d·log(2e^φ) − (d/2)·log(2πe·σ²), φ = 0 (edges cost a little)."""
    d, sigma, n = 2, 0.05, 8192
    k_u, k_e, k_f = jax.random.split(jax.random.PRNGKey(0), 3)
    u = jax.random.uniform(k_u, (n, d), minval=-1.0, maxval=1.0)
    s_n = u + sigma * jax.random.normal(k_e, (n, d))
    want = d * np.log(2.0) - 0.5 * d * np.log(2 * np.pi * np.e * sigma**2)
    got = float(held_out_mi(k_f, s_n, u, FAST_EVAL))
    assert abs(got - want) < 0.1, (got, want)


@pytest.mark.slow
def test_mi_estimator_independent_noise_is_not_overstated():
    """s_n independent of z: the held-out estimate stays ≤ 0.05 even with a large posterior."""
    d, n = 2, 2048
    k_u, k_e, k_f = jax.random.split(jax.random.PRNGKey(1), 3)
    u = jax.random.uniform(k_u, (n, d), minval=-1.0, maxval=1.0)
    s_n = jax.random.normal(k_e, (n, 8))
    big = FAST_EVAL._replace(posterior_hidden=(256, 256))
    got = float(held_out_mi(k_f, s_n, u, big))
    assert got <= 0.05, got
    # The same posterior scored on its own training samples overfits: the reason for held-out.
    spec = post.posterior_spec(8, d, (256, 256))
    psi = post.init_posterior(jax.random.PRNGKey(2), spec)
    opt = optax.adam(1e-3)
    psi, _ = post.train_steps(spec, opt, psi, opt.init(psi), s_n[:256], u[:256], 2000)
    assert float(post.mi_estimate(spec, psi, s_n[:256], u[:256])) > 0.5


def _algo(smoke_pipeline, *overrides: str):
    cfg = load_pipeline(smoke_pipeline, list(overrides))
    env = cfg.env.make()
    return cfg, env, SkillsetEmpowerment(env, env.default_params, cfg.run_method)


def _score(algo, env, state):
    phi, pi = algo.greedy(state)
    r = evaluate(
        jax.random.PRNGKey(7),
        Skillset(
            env,
            env.default_params,
            lambda o, z: algo.policy_mean(pi, state.norm, o, z[None]),
            phi,
            algo.hp.sigma0,
            algo.hp.skill_dim,
        ),
        FAST_EVAL,
    )
    return r.mi_nats


@pytest.mark.slow
@pytest.mark.parametrize(
    ("mode", "critic", "fit"),
    [
        ("candidate", "linear", "head"),
        ("current", "linear", "head"),
        ("candidate", "mlp", "head"),
        ("candidate", "linear", "full"),
    ],
)
def test_critic_slopes_agree_with_finite_difference_gradient(smoke_pipeline, mode, critic, fit):
    """Sign agreement of the critics' slopes (actor frozen) with a finite-difference MI gradient.

    The reference gradient is a central difference of Ĩ under one posterior fitted to the greedy
    skillset (by the envelope theorem the gradient of the optimal-posterior bound), over 8192
    rollouts with common random numbers.  Checked on the coordinates whose reference gradient is
    in the largest half; the measured agreement is printed.
    """
    cfg, env, algo = _algo(
        smoke_pipeline,
        "method.actor_lr=0",
        "method.phi_actor_lr=0",
        "method.policy_hidden=[4]",
        f"method.posterior={mode}" if mode == "current" else f"method.candidate_fit={fit}",
        "method.critic_rate=0.02" if critic == "linear" else "method.critic=mlp",
        "method.batch=64",
    )
    state = jax.jit(algo.init)(jax.random.PRNGKey(0))
    step = jax.jit(algo.update)
    for i in range(300):
        state, _ = step(state, jax.random.PRNGKey(i))
    slope = np.asarray(algo._critic_slope(state.critic))

    phi, pi = algo.greedy(state)
    noise = sample_noise(jax.random.PRNGKey(99), 8192, 2, 5, env.action_size)
    z = jnp.exp(phi) * noise.u

    def obs_n(p):
        o, _ = rollout(
            env,
            env.default_params,
            lambda ob: algo.policy_mean(p, state.norm, ob, z[None]),
            noise,
            0.1,
            1,
        )
        return state.norm(o[0])

    psi = state.psi
    opt = optax.adam(1e-3)
    psi, _ = jax.jit(
        lambda q: post.train_steps(algo.post_spec, opt, q, opt.init(q), obs_n(pi), noise.u, 3000)
    )(psi)
    h = 0.05

    @jax.jit
    def fd(i):
        e = jnp.zeros_like(pi).at[i].set(h)
        plus = post.mi_estimate(algo.post_spec, psi, obs_n(pi + e), noise.u)
        minus = post.mi_estimate(algo.post_spec, psi, obs_n(pi - e), noise.u)
        return (plus - minus) / (2 * h)

    grad = np.array([float(fd(i)) for i in range(algo.num_params)])
    big = np.abs(grad) >= np.median(np.abs(grad))
    agree = float(np.mean(np.sign(grad[big]) == np.sign(slope[big])))
    print(
        f"{mode}/{critic}/{fit}: sign agreement on the largest half of |FD gradient|: {agree:.2f}"
    )
    assert agree >= 0.7


@pytest.mark.slow
def test_smoke_training_raises_mi(smoke_pipeline):
    cfg, env, algo = _algo(
        smoke_pipeline,
        "method.policy_hidden=[16]",
        "method.posterior_hidden=[32,32]",
        "method.batch=32",
        "method.warm_start_samples=1024",
    )
    state = jax.jit(algo.init)(jax.random.PRNGKey(0))
    before = _score(algo, env, state)
    step = jax.jit(algo.update)
    for i in range(1000):
        state, metrics = step(state, jax.random.PRNGKey(i))
    after = _score(algo, env, state)
    print(f"untrained {before:.2f} nats -> trained {after:.2f} nats")
    assert after > before + 0.5


@pytest.mark.slow
def test_candidate_chunking_does_not_change_the_update(smoke_pipeline):
    def one_update(chunk):
        _, _, algo = _algo(smoke_pipeline, f"method.candidate_chunk={chunk}")
        state = jax.jit(algo.init)(jax.random.PRNGKey(0))
        return jax.jit(algo.update)(state, jax.random.PRNGKey(1))

    (s1, m1), (s2, m2) = one_update(7), one_update(1000)
    for a, b in zip(jax.tree.leaves(s1), jax.tree.leaves(s2), strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-6)
    assert m1.keys() == m2.keys()


def test_posterior_current_is_the_candidate_scorer_without_a_refit(smoke_pipeline):
    """`posterior: current` scores candidates with the eq. 16 scorer refitting no step, which is
    the eq. 7 score: the base posterior's Ĩ (`mi_estimate`, the whole network) of each one.  The
    same scorer under `posterior: candidate` refits, and so scores each candidate higher."""
    _, _, current = _algo(smoke_pipeline, "method.posterior=current")
    _, _, candidate = _algo(smoke_pipeline)
    assert current.refit_steps == 0 and candidate.refit_steps == 2 and not current.refit_all
    state = jax.jit(current.init)(jax.random.PRNGKey(0))
    psi, (phi, pi) = state.psi, current.greedy(state)
    noise = sample_noise(jax.random.PRNGKey(1), 64, 2, current.horizon, current.env.action_size)
    u = noise.u
    x = current._greedy_rollouts(pi, state.norm, jnp.exp(phi) * u, noise)  # [B, obs]
    x = jnp.stack([x, x[::-1]])  # a pair: the rollouts of skills u, and of skills u reversed

    def score(algo):
        inputs = algo._posterior_inputs(psi, x)  # the base posterior's features
        return np.asarray(jax.jit(algo._score_pair)(psi, inputs, u))

    eq_7 = np.asarray(jax.vmap(lambda xc: post.mi_estimate(current.post_spec, psi, xc, u))(x))
    np.testing.assert_allclose(score(current), eq_7, rtol=0, atol=1e-6)
    assert np.all(score(candidate) > eq_7 + 1e-4), (score(candidate), eq_7)


@pytest.mark.slow
@pytest.mark.parametrize("critic", ["linear", "mlp"])
def test_a_coordinate_subset_fits_those_critics_as_the_full_update_does(smoke_pipeline, critic):
    """`coordinates_per_update`: the drawn coordinates' critics come out as in the full update
    (same key, so the same rollouts), the others' critics stay as they were."""

    def one_update(*overrides):
        _, _, algo = _algo(smoke_pipeline, f"method.critic={critic}", *overrides)
        state = jax.jit(algo.init)(jax.random.PRNGKey(0))
        return algo, state, jax.jit(algo.update)(state, jax.random.PRNGKey(1))[0]

    every, before, full = one_update()
    some, _, part = one_update("method.coordinates_per_update=5")
    np.testing.assert_array_equal(
        every._draw_coordinates(jax.random.PRNGKey(1)), np.arange(every.num_params)
    )
    drawn = np.asarray(some._draw_coordinates(jax.random.PRNGKey(1)))
    assert len(set(drawn.tolist())) == 5 and drawn.max() < some.num_params
    kept = np.setdiff1d(np.arange(some.num_params), drawn)
    for a, b, c in zip(*(jax.tree.leaves(s.critic) for s in (part, full, before)), strict=True):
        np.testing.assert_allclose(a[drawn], b[drawn], rtol=1e-5, atol=1e-6)
        np.testing.assert_array_equal(a[kept], c[kept])
    np.testing.assert_allclose(part.psi, full.psi, rtol=1e-5, atol=1e-6)


@pytest.mark.slow
def test_policy_skill_gain_scales_only_the_skill_rows(smoke_pipeline):
    (_, _, plain), (_, _, gained) = (
        _algo(
            smoke_pipeline,
        ),
        _algo(smoke_pipeline, "method.policy_skill_gain=4"),
    )
    pi_a = plain.greedy(jax.jit(plain.init)(jax.random.PRNGKey(0)))[1]
    pi_b = gained.greedy(jax.jit(gained.init)(jax.random.PRNGKey(0)))[1]
    spec = plain.policy_spec
    obs_size, hidden = spec.sizes[0] - 2, spec.sizes[1]  # inputs: [obs, z], d = 2
    ratio = np.ones(spec.num_params)
    ratio[obs_size * hidden : (obs_size + 2) * hidden] = 4.0
    np.testing.assert_allclose(pi_b, pi_a * ratio, rtol=1e-6)


def test_actor_lr_decay_follows_the_cosine_schedule(smoke_pipeline):
    """Under a constant gradient Adam steps by exactly its rate: decay 0 keeps `actor_lr`; decay K
    starts at `actor_lr` and holds `actor_lr_floor`·`actor_lr` from update K on, for both actors."""
    _, _, const = _algo(
        smoke_pipeline,
        "method.actor_lr=1e-3",
        "method.phi_actor_lr=2e-3",
        "method.actor_lr_decay=0",
    )
    _, _, decayed = _algo(
        smoke_pipeline,
        "method.actor_lr=1e-3",
        "method.phi_actor_lr=2e-3",
        "method.actor_lr_decay=10",
        "method.actor_lr_floor=0.1",
    )

    def steps(opt, n=14):
        g = jnp.ones(3)
        state = opt.init(g)
        sizes = []
        for _ in range(n):
            upd, state = opt.update(g, state, g)
            sizes.append(float(-upd[0]))
        return np.array(sizes)

    np.testing.assert_allclose(steps(const.lam_opt), 1e-3, rtol=1e-4)
    for opt, rate in [(decayed.lam_opt, 1e-3), (decayed.mu_opt, 2e-3)]:
        got = steps(opt)
        np.testing.assert_allclose(got[0], rate, rtol=1e-4)
        np.testing.assert_allclose(got[10:], 0.1 * rate, rtol=1e-4)
        assert np.all(np.diff(got[:11]) < 0)


def test_actor_lr_decay_defaults_to_the_runs_length(smoke_pipeline):
    """`actor_lr_decay: updates` (the default) is the run's train.updates when the algorithm is
    built, so the schedule stretches with --set train.updates and the config stays as written."""
    cfg = load_pipeline(smoke_pipeline, ["train.updates=37"])
    assert cfg.method.actor_lr_decay == "updates" and cfg.run_method.actor_lr_decay == 37
    pinned = load_pipeline(smoke_pipeline, ["train.updates=37", "method.actor_lr_decay=5"])
    assert pinned.run_method.actor_lr_decay == 5
    with pytest.raises(TypeError, match="needs the run.s length"):
        SkillsetEmpowerment(cfg.env.make(), cfg.env.make().default_params, cfg.method)


@pytest.mark.parametrize("rates", [("1e-3", "0"), ("0", "2e-3")], ids=["pi-only", "phi-only"])
@pytest.mark.slow
def test_each_actor_ascends_its_critic(smoke_pipeline, rates):
    """One update from init: Adam's first step is rate·sign(gradient), so Δλ must equal
    actor_lr·sign(J_λᵀ·slope) and Δμ phi_actor_lr·sign(∂φ/∂μ·slope_φ), with the critics this
    update fitted; a frozen actor (rate 0) does not move.  A flipped sign, a stale critic or a
    wrong Jacobian fails."""
    lam_lr, mu_lr = (float(r) for r in rates)
    _, _, algo = _algo(
        smoke_pipeline, f"method.actor_lr={rates[0]}", f"method.phi_actor_lr={rates[1]}"
    )
    state = jax.jit(algo.init)(jax.random.PRNGKey(0))
    new, _ = jax.jit(algo.update)(state, jax.random.PRNGKey(1))
    norm, hp = state.norm, algo.hp
    phi = algo._phi(state.mu, norm)
    slope = algo._critic_slope(new.critic) / hp.perturb_std
    (grad_lam,) = jax.vjp(lambda lam: algo._pi(lam, norm, phi), state.lam)[1](slope)
    slope_phi = algo._critic_slope(new.critic_phi)[0] / hp.phi_perturb_std
    grad_mu = jax.grad(lambda mu: algo._phi(mu, norm))(state.mu) * slope_phi
    for old, moved, grad, lr in (
        (state.lam, new.lam, grad_lam, lam_lr),
        (state.mu, new.mu, grad_mu, mu_lr),
    ):
        step = np.asarray(moved - old)
        if lr == 0:
            assert np.all(step == 0)
            continue
        clear = np.abs(np.asarray(grad)) > 1e-4  # Adam's eps (1e-8) blurs tinier gradients
        assert clear.sum() >= 5
        np.testing.assert_allclose(step[clear], lr * np.sign(grad)[clear], rtol=1e-3)


class _Echo:
    """A one-step environment whose observation is the action: s_1 = f_π(s0, z) + σ0·ε."""

    observation_size = underlying_size = action_size = 4
    image_shape = None

    class Params(NamedTuple):
        horizon: int = 1

    def reset(self, key, params):
        return jnp.zeros(4), jnp.zeros(4)

    def step(self, key, state, action, params):
        return action, action, jnp.float32(0), jnp.bool_(False), {}

    def underlying(self, state):
        return state


@pytest.mark.slow
def test_evaluate_known_answer_at_table_1_sizes():
    """s_1 = u + N(0, σ²) with u = z·e^-φ, d = 4: Ĩ ≈ d·log 2 − (d/2)·log(2πe·σ²) ≈ 8 nats
    whatever φ is (the estimator works on unit skills); the shipped protocol's sample size."""
    d, sigma, phi = 4, 0.065, 1.3
    want = d * np.log(2.0) - 0.5 * d * np.log(2 * np.pi * np.e * sigma**2)
    r = evaluate(
        jax.random.PRNGKey(3),
        Skillset(
            _Echo(),
            _Echo.Params(),
            lambda obs, z: z[None] * np.exp(-phi),
            jnp.float32(phi),
            sigma,
            d,
        ),
        EvalSettings(samples=16384, repeats=1),
    )
    print(f"phi {phi}: {r.mi_nats:.3f} nats, want {want:.3f}")
    assert abs(r.mi_nats - want) < 0.25
    assert r.h_z_nats == pytest.approx(d * (phi + np.log(2.0)), abs=1e-5)


class _Blind(_Echo):
    """_Echo observed through a blindfold: the observation is 0, the underlying state the action."""

    def step(self, key, state, action, params):
        return jnp.zeros(4), action, jnp.float32(0), jnp.bool_(False), {}


@pytest.mark.slow
def test_mi_underlying_is_fitted_on_the_state_when_the_observation_differs():
    """Same shapes, different values: the evaluation must fit the state, not reuse the
    observation's fit (which it does only where every observation equals its state)."""
    r = evaluate(
        jax.random.PRNGKey(3),
        Skillset(_Blind(), _Echo.Params(), lambda obs, z: z[None], jnp.float32(0.0), 0.1, 4),
        FAST_EVAL,
    )
    assert r.mi_nats < 0.0 < 4.0 < r.mi_underlying_nats, r


@pytest.mark.slow
def test_no_information_reads_minus_0_18_per_dimension():
    """s_n independent of z: the estimate sits at the estimator's floor −0.176·d from both sides
    (a diagonal Gaussian fitted to a uniform), not merely ≤ 0."""
    d, n = 4, 8192
    k_u, k_e, k_f = jax.random.split(jax.random.PRNGKey(5), 3)
    u = jax.random.uniform(k_u, (n, d), minval=-1.0, maxval=1.0)
    s_n = jax.random.normal(k_e, (n, 3))
    got = float(held_out_mi(k_f, s_n, u, FAST_EVAL))
    floor = NO_INFORMATION_PER_DIM * d
    assert floor - 0.05 <= got <= floor + 0.05, (got, floor)


@pytest.mark.slow
def test_phi_init_is_the_initial_phi(smoke_pipeline):
    """`phi_init` = 0.7: the initial state's greedy φ (f_μ's output bias through the squash) is
    0.7, and the first update's metric reads it.  Guards an init that ignores phi_init (the
    default 0 hides it)."""
    _, _, algo = _algo(smoke_pipeline, "method.phi_init=0.7")
    state = jax.jit(algo.init)(jax.random.PRNGKey(0))
    assert float(algo.phi(state)) == pytest.approx(0.7, abs=1e-5)
    _, metrics = jax.jit(algo.update)(state, jax.random.PRNGKey(1))
    assert float(metrics["phi"]) == pytest.approx(0.7, abs=1e-5)
    assert float(metrics["h_z"]) == pytest.approx(2 * (0.7 + np.log(2.0)), abs=1e-4)


class _Walk(_Echo):
    """s_{t+1} = s_t + a_t over 4 steps: after unit-Gaussian actions s_4 ~ N(0, 4·I)."""

    class Params(NamedTuple):
        horizon: int = 4

    def step(self, key, state, action, params):
        s = state + action
        return s, s, jnp.float32(0), jnp.bool_(False), {}


def test_fit_normalizer_is_the_spread_of_random_action_rollouts():
    """The normaliser is the mean / std of s_n over unit-Gaussian random-action rollouts of the
    full horizon: here N(0, 4), so mean 0 and std 2 per dimension.  Guards the action noise
    (σ0 in place of 1), the horizon (1 step) or the statistics themselves."""
    norm = fit_normalizer(jax.random.PRNGKey(0), _Walk(), _Walk.Params(), 8192)
    np.testing.assert_allclose(norm.mean, 0.0, atol=0.1)
    np.testing.assert_allclose(norm.std, 2.0, rtol=0.03)
