"""The paper's mechanism, checked against computations made here, not by the algorithm's helpers.

One update from init with `critic: linear` and `critic_rate: 1` leaves each critic at the least-
squares line through this update's targets: (a, b) = (mean, half-difference) of its pair, so the
targets are a ± b.  Those targets are compared with the base posterior's scores of candidates
rolled out here from parameter copies (eq. 16 against eq. 7); the slopes b/σ with a finite
difference of the MI estimate over many rollouts; and the actors' steps with Adam applied by
hand to the Jacobians of f_λ and f_μ taken from the network definitions.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from secli.algos.skillset_empowerment import SEState, SkillsetEmpowerment
from secli.config import load_pipeline
from secli.core import posterior as post
from secli.core.nets import mlp_apply
from secli.core.skillset import rollout, sample_noise

pytestmark = pytest.mark.slow  # each case compiles a full update (about 30 s here)

KEY = jax.random.PRNGKey(1)  # the key of the first update
# The π actor's and φ actor's rates; the linear critic copies this update's targets.
ONE_UPDATE = [
    "method.critic={form: linear, rate: 1}",
    "method.actor_lr=1e-3",
    "method.phi_actor_lr=2e-3",
    "method.actor_lr_decay=0",
]
# Keypoint networks on qr_nav: the layered candidates (`SkillsetEmpowerment.layered`).
LAYERED = [
    "env.id=qr_nav",
    "method.net=keypoint",
    "method.policy_hidden=[4]",
    "method.posterior_hidden=[5]",
    "method.skill_dim=2",
    "method.batch=32",
]


class Run(NamedTuple):
    """An algorithm, its initial state and the states after one and two updates."""

    algo: SkillsetEmpowerment
    init: SEState
    first: SEState
    second: SEState


def _run(pipeline, *overrides: str) -> Run:
    cfg = load_pipeline(pipeline, [*ONE_UPDATE, *overrides])
    env = cfg.env.make()
    algo = SkillsetEmpowerment(env, env.default_params, cfg.run_method)
    init = jax.jit(algo.init)(jax.random.PRNGKey(0))
    step = jax.jit(algo.update)
    first, _ = step(init, KEY)
    second, _ = step(first, jax.random.PRNGKey(2))
    return Run(algo, init, first, second)


def _targets(critic) -> np.ndarray:
    """The (+, -) targets [K, 2] a linear critic with rate 1 was fitted to: a ± b."""
    a, b = np.asarray(critic.params).T
    return np.stack([a + b, a - b], 1)


def _greedy(algo: SkillsetEmpowerment, state: SEState, mu=None, lam=None, phi=None):
    """(φ, π) from the actor networks' definitions: φ = bound·tanh(f_μ(s0)/bound),
    π = f_λ([s0, φ]) on the normalised start observation."""
    s0 = state.norm(algo.env.reset(jax.random.PRNGKey(0), algo.env_params)[0])
    mu = state.mu if mu is None else mu
    lam = state.lam if lam is None else lam
    bound = algo.hp.phi_bound
    if phi is None:
        phi = bound * jnp.tanh(mlp_apply(algo.mu_spec, mu, s0)[0] / bound)
    return phi, mlp_apply(algo.lam_spec, lam, jnp.concatenate([s0, phi[None]]))


def _scorer(algo: SkillsetEmpowerment, state: SEState, psi, noise):
    """score(φ, π): Ĩ under the fixed posterior `psi` of the skillset (φ, π) rolled out with
    `noise` (a parameter copy per candidate: no rank-one shortcut, no layered features)."""
    env, hp, norm = algo.env, algo.hp, state.norm

    def score(phi, pi):
        z = jnp.exp(phi) * noise.u

        def mean(obs):
            return algo.policy_spec.apply(pi, jnp.concatenate([norm(obs), z[None]], -1))

        obs, _ = rollout(env, algo.env_params, mean, noise, hp.sigma0, 1)
        return post.mi_estimate(algo.post_spec, psi, norm(obs[0]), noise.u)

    return score


def _base_scores(run: Run) -> tuple[np.ndarray, np.ndarray]:
    """The base posterior's (the one the first update leaves) Ĩ of that update's candidates,
    on the update's own rollouts: π pairs [|π|, 2] and the φ pair [2]."""
    algo, hp = run.algo, run.algo.hp
    noise = sample_noise(KEY, hp.batch, hp.skill_dim, algo.horizon, algo.env.action_size)
    score = _scorer(algo, run.init, run.first.psi, noise)
    phi, pi = _greedy(algo, run.init)
    eye = hp.perturb_std * jnp.eye(algo.num_params)
    pairs = jax.jit(
        lambda: jnp.stack(
            [
                jax.lax.map(lambda e: score(phi, pi + e), eye),
                jax.lax.map(lambda e: score(phi, pi - e), eye),
            ],
            1,
        )
    )()
    phis = phi + hp.phi_perturb_std * jnp.array([1.0, -1.0])
    phi_pair = [score(f, _greedy(algo, run.init, phi=f)[1]) for f in phis]
    return np.asarray(pairs), np.asarray(phi_pair)


RENDERED = ["method.batch=1024"]  # four_rooms_nav_smoke, |π| = 58: many rollouts per candidate
_CASES = {
    "rendered-current": RENDERED,
    "rendered-head": RENDERED,
    "rendered-full": [*RENDERED, "method.candidate_fit=full"],
    "layered-head": LAYERED,
    "layered-full": [*LAYERED, "method.candidate_fit=full"],
    # MLP critics fitted to convergence in one update: their chord is the targets' half-difference.
    "rendered-mlp": [
        *RENDERED,
        "method.critic={form: mlp, steps: 300, lr: 0.03}",
    ],
}


def _slopes(algo: SkillsetEmpowerment, state: SEState) -> tuple[np.ndarray, float]:
    """The critics' slopes in nats per unit of π_i and of φ, from the critics' definitions: b of
    a linear critic, the chord (Q(+1) - Q(-1))/2 of an MLP critic, over σ_p or σ_φ."""
    hp = algo.hp

    def slope(critic) -> np.ndarray:
        if hp.critic.form == "linear":
            return np.asarray(critic.params[:, 1])

        def chord(w):
            q = mlp_apply(algo.critic_spec, w, jnp.array([[1.0], [-1.0]]))[:, 0]
            return 0.5 * (q[0] - q[1])

        return np.asarray(jax.vmap(chord)(critic.params))

    return slope(state.critic) / hp.perturb_std, float(
        slope(state.critic_phi)[0]
    ) / hp.phi_perturb_std


@pytest.fixture(scope="module")
def runs(smoke_pipeline):
    """One `Run` per case, made when first asked for."""
    made: dict[str, Run] = {}

    def get(case: str) -> Run:
        if case not in made:
            mode = "current" if case.endswith("current") else "candidate"
            made[case] = _run(smoke_pipeline, f"method.posterior={mode}", *_CASES[case])
        return made[case]

    return get


def test_eq_7_scores_every_candidate_with_the_base_posterior(runs) -> None:
    """`posterior: current` (eq. 7): the targets are exactly the base posterior's scores of
    π̄ ± σ_p·e_i and of (φ̄ ± σ_φ, f_λ(φ̄ ± σ_φ)) — guards the candidates themselves (a swapped
    pair, a wrong coordinate, a wrong rank-one correction) and the base posterior used."""
    run = runs("rendered-current")
    assert not run.algo.layered
    pairs, phi_pair = _base_scores(run)
    np.testing.assert_allclose(_targets(run.first.critic), pairs, atol=2e-4)
    np.testing.assert_allclose(_targets(run.first.critic_phi)[0], phi_pair, atol=2e-4)


@pytest.mark.parametrize("case", ["rendered-head", "rendered-full", "layered-head", "layered-full"])
def test_eq_16_scores_each_candidate_with_its_own_refitted_posterior(runs, case: str) -> None:
    """`posterior: candidate` (eq. 16): each candidate's score is its refitted posterior's on its
    own rollouts, so it differs from the base posterior's score and is on average higher; the
    pairs' differences still follow the base scores' (the same candidates).  Guards against
    candidates scored by the base posterior (head or weights not refitted: eq. 7 in disguise)."""
    run = runs(case)
    assert run.algo.layered == case.startswith("layered")
    pairs, phi_pair = _base_scores(run)
    targets = np.concatenate([_targets(run.first.critic), _targets(run.first.critic_phi)])
    base = np.concatenate([pairs, phi_pair[None]])
    gain = targets - base
    print(f"{case}: refit gain mean {gain.mean():.4f}, min {gain.min():.4f}, max {gain.max():.4f}")
    assert gain.mean() > 0.01 and np.mean(gain > 0) >= 0.9, gain
    half = lambda t: t[:, 0] - t[:, 1]  # noqa: E731
    assert np.corrcoef(half(targets), half(base))[0, 1] > 0.9


@pytest.fixture(scope="module")
def reference_gradient(runs):
    """dĨ/dπ_i [|π|] and dĨ/dφ at the initial skillset of the rendered-head run: central
    differences (step σ_p, σ_φ) of Ĩ under the first update's base posterior over 8192 rollouts
    with common random numbers (by the envelope theorem, the gradient of the refitted bound)."""
    run = runs("rendered-head")
    algo, hp = run.algo, run.algo.hp
    noise = sample_noise(
        jax.random.PRNGKey(99), 8192, hp.skill_dim, algo.horizon, algo.env.action_size
    )
    score = jax.jit(_scorer(algo, run.init, run.first.psi, noise))
    phi, pi = _greedy(algo, run.init)
    h = hp.perturb_std
    eye = h * jnp.eye(algo.num_params)
    grad = np.array([float(score(phi, pi + e) - score(phi, pi - e)) / (2 * h) for e in eye])
    hf = hp.phi_perturb_std
    up, down = (_greedy(algo, run.init, phi=phi + s * hf)[1] for s in (1.0, -1.0))
    grad_phi = float(score(phi + hf, up) - score(phi - hf, down)) / (2 * hf)
    return grad, grad_phi


@pytest.mark.parametrize("case", ["rendered-head", "rendered-mlp"])
def test_critic_slopes_match_a_finite_difference_of_the_mi(
    runs, reference_gradient, case: str
) -> None:
    """The π critics' slopes dQ_i/dπ_i (b_i/σ_p, or an MLP critic's chord) and the φ critic's
    agree with the reference gradient in direction and size: correlation ≥ 0.9 and relative
    error ≤ 0.4 over all coordinates (measured 0.99 and 0.22 with B = 1024), the φ slope within
    35 % (measured 18 %).  A random-sign, zero, stale or sign-flipped critic fails, and so does
    a swapped φ pair (the φ actor would descend the MI)."""
    grad, grad_phi = reference_gradient
    run = runs(case)
    slope, slope_phi = _slopes(run.algo, run.first)
    corr = float(np.corrcoef(grad, slope)[0, 1])
    rel = float(np.linalg.norm(slope - grad) / np.linalg.norm(grad))
    print(
        f"{case}: corr {corr:.3f}, rel. error {rel:.3f}; φ slope {slope_phi:.3f} vs {grad_phi:.3f}"
    )
    assert corr >= 0.9 and rel <= 0.4, (corr, rel)
    assert grad_phi > 0.5  # a wider skill cube is more informative here: the sign is clear
    assert abs(slope_phi - grad_phi) <= 0.35 * abs(grad_phi), (slope_phi, grad_phi)


def _adam(grads: list[np.ndarray], lr: float, b1=0.9, b2=0.999, eps=1e-8) -> list[np.ndarray]:
    """Parameter steps of Adam (optax.adam's defaults) ascending gradients g_1, g_2, ..."""
    m = v = 0.0
    steps = []
    for t, g in enumerate(grads, 1):
        m, v = b1 * m + (1 - b1) * g, b2 * v + (1 - b2) * g**2
        steps.append(lr * (m / (1 - b1**t)) / (np.sqrt(v / (1 - b2**t)) + eps))
    return steps


@pytest.mark.parametrize("case", ["rendered-head", "rendered-mlp", "layered-head"])
def test_each_actor_steps_up_its_critic_as_adam_says(runs, case: str) -> None:
    """Two updates: Δλ and Δμ are Adam's steps (written here) on J_λᵀ·(b/σ_p) and
    (∂φ/∂μ)·(b_φ/σ_φ), with b this update's fitted critics read from the state and the Jacobians
    taken through the actor networks' definitions at the update's own parameters.  Guards a
    flipped sign, a stale critic, a wrong Jacobian or φ, an optimiser state not carried over."""
    run = runs(case)
    algo, hp = run.algo, run.algo.hp
    states = [run.init, run.first, run.second]
    grads_lam, grads_mu = [], []
    for old, new in zip(states[:-1], states[1:], strict=True):
        phi_of = lambda mu: _greedy(algo, old, mu=mu)[0]  # noqa: B023, E731
        phi = phi_of(old.mu)
        pi_of = lambda lam: _greedy(algo, old, lam=lam, phi=phi)[1]  # noqa: B023, E731
        jac = np.asarray(jax.jacobian(pi_of)(old.lam))  # [|π|, |λ|]
        slope, slope_phi = _slopes(algo, new)
        grads_lam.append(jac.T @ slope)
        grads_mu.append(np.asarray(jax.grad(phi_of)(old.mu)) * slope_phi)
    for got, grads, lr in (
        ([s.lam for s in states], grads_lam, hp.actor_lr),
        ([s.mu for s in states], grads_mu, hp.phi_actor_lr),
    ):
        want = _adam(grads, lr)
        for t in range(2):
            step = np.asarray(got[t + 1] - got[t])
            clear = np.abs(grads[0]) > 1e-4  # Adam's eps (1e-8) blurs tinier gradients
            assert clear.sum() >= 5
            np.testing.assert_allclose(step[clear], want[t][clear], rtol=2e-3, atol=1e-7)
