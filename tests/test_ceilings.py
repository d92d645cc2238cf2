"""The ceilings of I(Z; S_n) (`secli.core.ceilings`, docs/ceilings.md) against answers known in
closed form, computed another way here, or measured through the environments themselves."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.stats import norm

from secli.core import ceilings as c
from secli.core.evaluate import EvalSettings, held_out_mi
from secli.core.skillset import Skillset, sample_skillset
from secli.envs.four_rooms import FourRoomsNav

LN2 = math.log(2.0)


# --- Blahut-Arimoto on channels whose capacity is known ---------------------------------------


@pytest.mark.parametrize("flip", [0.0, 0.11, 0.3])
def test_blahut_arimoto_binary_symmetric_channel(flip: float) -> None:
    """C = log 2 − h(p) nats; the bracket holds it and is tight."""
    cap = c.blahut_arimoto(np.array([[1 - flip, flip], [flip, 1 - flip]]), tol=1e-10)
    want = LN2 - c.binary_entropy(flip)
    assert cap.lower - 1e-9 <= want <= cap.upper + 1e-9
    assert cap.upper - cap.lower < 1e-8
    np.testing.assert_allclose(cap.p, [0.5, 0.5], atol=1e-6)


@pytest.mark.parametrize("k", [1, 2, 7, 121])
def test_blahut_arimoto_noiseless_channel_is_log_k(k: int) -> None:
    cap = c.blahut_arimoto(np.eye(k))
    assert cap.lower == pytest.approx(math.log(k), abs=1e-9)
    assert cap.upper == pytest.approx(math.log(k), abs=1e-9)


def test_blahut_arimoto_erasure_channel_and_a_useless_input() -> None:
    """Erasure ε: C = (1 − ε)·log 2.  A third input whose row mixes the other two adds nothing
    (D(·||q) is strictly convex) and gets no weight."""
    e = 0.25
    ch = np.array([[1 - e, 0.0, e], [0.0, 1 - e, e], [(1 - e) / 2, (1 - e) / 2, e]])
    cap = c.blahut_arimoto(ch, tol=1e-10)
    assert cap.lower == pytest.approx((1 - e) * LN2, abs=1e-8)
    assert cap.p[2] < 1e-6
    assert c.mutual_information(ch, cap.p) == pytest.approx(cap.lower, abs=1e-8)


# --- one clipped action step ------------------------------------------------------------------


def test_clipped_step_rows_are_distributions_and_saturate_exactly() -> None:
    step = c.ClippedStep(0.1, 20)
    totals = step.cont.sum(axis=1) + step.plus + step.minus
    np.testing.assert_allclose(totals, 1.0, atol=1e-12)
    np.testing.assert_allclose(step.merged.sum(axis=1), 1.0, atol=1e-12)
    inf, neg = step.row(np.array([np.inf, -np.inf]))
    assert step.plus[inf] == 1.0 and step.minus[neg] == 1.0 and not step.cont[inf].any()
    centre = step.row(np.array([0.0]))[0]
    assert step.plus[centre] < 1e-12  # a mean of 0 never reaches ±1 at σ = 0.1
    # a mean at the edge saturates half the time: the atom the docs' argument rests on
    edge = step.row(np.array([20.0]))[0]
    assert step.plus[edge] == pytest.approx(0.5, abs=1e-12)


def test_one_step_shtarkov_bound_is_the_hand_computed_value() -> None:
    """n = 1 from an exact start: sup density φ(0)/σ on (−1, 1) plus two atoms of probability
    up to 1: log(2 + 2/(σ√2π)) = 2.3005 nats at σ = 0.1.  The DP reproduces it (a bound that
    dropped the atoms would read log(7.98) = 2.077)."""
    want = math.log(2.0 + 2.0 / (0.1 * math.sqrt(2.0 * math.pi)))
    assert c.single_step_shtarkov(0.1) == pytest.approx(want, abs=1e-12)
    got = c.shtarkov_walk(c.ClippedStep(0.1, 100), 1)
    assert got.atoms == 2
    assert got.nats == pytest.approx(want, abs=2e-3)
    assert got.sup_density.max() == pytest.approx(1.0 / (0.1 * math.sqrt(2.0 * math.pi)), rel=2e-3)


def test_one_step_capacity_sits_under_its_shtarkov_bound() -> None:
    """C₁(0.1) = 1.8994 on a 50-cell grid (docs/ceilings.md): above the Gaussian-noise estimate
    log(2/(σ√2πe)) = 1.577 (saturation adds two noise-free outcomes), under log(9.98)."""
    cap = c.single_step_capacity(0.1, 50, tol=1e-4)
    assert 1.89 < cap.lower <= cap.upper < 1.91
    assert c.gaussian_heuristic(2.0, 0.1) < cap.lower < c.single_step_shtarkov(0.1)


def test_saturating_step_mi_agrees_with_the_grid_channel() -> None:
    """The mixed (density + atoms) quadrature against the ClippedStep grid channel fed the same
    skill-to-mean map; below 1 nat of gain-1/2 skills nothing saturates."""
    step = c.ClippedStep(0.1, 200)
    u = np.linspace(-1, 1, 801)
    for gain in (0.5, 1.5):
        grid = c.mutual_information(step.channel()[step.row(gain * u * 200)], np.full(801, 1 / 801))
        assert c.saturating_step_mi(gain, 0.1) == pytest.approx(grid, abs=5e-3)
    # gain 0.5: no atom; the Gaussian-channel value log(1/(σ√2πe)) plus edge effects
    assert c.saturating_step_mi(0.5, 0.1) == pytest.approx(1.07, abs=0.02)


# --- the four-rooms walk ----------------------------------------------------------------------


def test_walk_bounds_order_and_fall_with_noise() -> None:
    """Upper (Shtarkov) ≥ time-aware design ≥ stationary design > the Gaussian estimate, and the
    bounds fall as σ0 grows (coarse grid: m = 25)."""
    upper, lower = [], []
    for sigma in (0.05, 0.1, 0.2):
        step = c.ClippedStep(sigma, 25)
        upper.append(c.shtarkov_walk(step, 5).nats)
        lower.append(c.lane_design(step, 5, 1.0, tol=1e-3).capacity.lower)
        timed = c.window_design(step, 5, 1.0, tol=1e-3).capacity.lower
        assert upper[-1] > timed > lower[-1] - 0.05
        assert lower[-1] > c.gaussian_heuristic(10.0, sigma)
    assert upper[0] > upper[1] > upper[2]
    assert lower[0] > lower[1] > lower[2]


def test_walk_bound_counts_the_noise_free_end_points() -> None:
    """n saturated steps from 0 end on the n + 1 integers of n's parity (6 for n = 5); with
    exact stays (an object out of reach) on every integer in reach and span."""
    step = c.ClippedStep(0.1, 10)
    assert c.shtarkov_walk(step, 5).atoms == 6
    assert c.shtarkov_walk(step, 5, exact_stay=True).atoms == 11
    assert c.shtarkov_walk(step, 5, exact_stay=True, span=(-5.0, 4.0)).atoms == 10
    assert c.shtarkov_walk(step, 4).atoms == 5


def test_lane_policy_rules() -> None:
    """Lane k = round(d), δ = k − d (units): accept within the window, carry a far-side reject,
    re-aim a near-side reject at lane k − sign δ (1 − |δ| away)."""
    m = 100
    d = np.array([2.01, 2.2, 1.8, -0.3, 0.0, -1.0]) * m
    mean = c.lane_policy(d, m, 2.0)
    assert mean[0] == np.inf  # |δ| = 0.01 ≤ 0.02: accepted, toward +
    assert mean[1] == np.inf  # δ = −0.2: left of its lane, x* to the right: carried
    assert mean[2] == pytest.approx((1 - 0.2) * m)  # δ = +0.2 points toward x*: re-aim
    assert mean[3] == pytest.approx(0.7 * m)  # k = 0, δ = 0.3: aim at lane −1
    assert mean[4] == np.inf and mean[5] == -np.inf  # lane 0 alternates with lane −1
    # the start aims at the lane that leaves an even number of steps
    np.testing.assert_allclose(
        c.lane_start(np.array([0.3, 1.2, -3.9]) * m, m, 5) / m, [0.3, -0.8, 0.1]
    )


# --- QR ---------------------------------------------------------------------------------------


def test_qr_nav_bounds() -> None:
    b = c.qr_nav_bounds(0.1, 1 / 3, 5, 12, (5, 5))
    assert b.reachable == 121 and b.upper == pytest.approx(math.log(121), abs=1e-12)
    assert b.upper - 0.01 < b.lower < b.upper
    assert b.detail["misfire"] == pytest.approx(2 * norm.cdf(-10 / 3), rel=1e-9)
    noiseless = c.qr_nav_bounds(1e-3, 1 / 3, 5, 12, (5, 5))
    assert noiseless.lower == pytest.approx(math.log(121), abs=1e-9)
    noisy = c.qr_nav_bounds(0.3, 1 / 3, 5, 12, (5, 5))
    assert noisy.lower < b.lower


def test_qr_axis_channel_rows_and_a_wall() -> None:
    ch, goals = c.qr_axis_channel(0.1, 1 / 3, 5, 12, 5)
    assert list(goals) == list(range(11))
    np.testing.assert_allclose(ch.sum(axis=1), 1.0, atol=1e-12)
    odd = [g for g in goals if (g - 5) % 2 == 1]
    assert all(ch[g, g] == 1.0 for g in odd)  # saturated moves only: exact
    assert all(ch[g, g] < 1.0 for g in goals if g not in odd)  # one noisy stay at the end


def test_qr_pnp_reachable_states_and_bounds() -> None:
    """7213 reachable (agent, object) pairs from the shipped start (docs/experiments/
    qr_domains.md counts the same through the env's transition)."""
    assert c.qr_pnp_reachable(12, (5, 5), (5, 7), 2.0, 5) == 7213
    b = c.qr_pnp_bounds(0.1, 1 / 3, 5, 12, (5, 5), (5, 7), 2.0)
    assert b.reachable == 7213 and b.upper == pytest.approx(math.log(7213), abs=1e-12)
    assert b.upper - 0.05 < b.lower < b.upper
    assert b.detail["kept"] + b.detail["not_stationary"] == 7213


# --- the action-sequence bound ----------------------------------------------------------------


def test_action_sequence_bound_scales() -> None:
    assert c.action_sequence_bound(10, 1, 1.9) == pytest.approx(19.0)
    assert c.action_sequence_bound(20, 8, 2.0) == pytest.approx(320.0)


# --- known true values through the real evaluation and the real environment -----------------


def _posterior_moments(gain: float, sigma: float, points: int = 2001) -> float:
    """E_s[½·log(2πe·Var(u | s))] for s = clip(gain·u + σε, −1, 1), u ~ U[−1, 1]: what the best
    diagonal Gaussian posterior (the true posterior's moments) pays per dimension."""
    u = -1 + (np.arange(points) + 0.5) * 2 / points
    s = -1 + (np.arange(points) + 0.5) * 2 / points
    lik = norm.pdf(s[:, None], gain * u[None, :], sigma)  # [s, u]
    atoms = [1 - norm.cdf((1 - gain * u) / sigma), norm.cdf((-1 - gain * u) / sigma)]
    rows = [lik * (2 / points), *[a[None, :] for a in atoms]]  # p(s-cell | u), p(±1 | u)
    out = 0.0
    for row in rows:
        w = row.sum(axis=1)  # p(s) · 2 (u uniform density ½ cancels in the posterior)
        mean = (row * u).sum(axis=1) / w
        var = (row * u**2).sum(axis=1) / w - mean**2
        out += np.sum(w / points * 0.5 * np.log(2 * np.pi * np.e * np.maximum(var, 1e-12)))
    return float(out)


@pytest.mark.slow
def test_held_out_mi_reads_under_the_known_saturating_channel() -> None:
    """s = clip(1.5·u + σε, −1, 1) per dimension, d = 2, σ = 0.1: a third of the skills saturate
    and land exactly on ±1.  True I = 2 × 1.8585 = 3.717 nats (mixed quadrature); the best
    diagonal Gaussian posterior reads 2 × (log 2 − E ½ log 2πe·Var(u|s)) = 3.649, 0.07 below it
    (the posterior of a saturated skill is near-uniform on (0.6, 1], which a Gaussian fits
    with a loss).  The protocol's fresh posterior reads under the truth: 3.49 here, 0.16 under
    that best bound too, since a smooth network cannot give s = 1 exactly (u anywhere in
    (0.6, 1]) a posterior unlike s = 0.99's (u ≈ 0.66).  A quadrature that dropped the atoms
    (1.32 per dimension) would put the truth under the estimate; one in bits (2.68) fails the
    known value."""
    gain, sigma, d, n = 1.5, 0.1, 2, 8192
    true = d * c.saturating_step_mi(gain, sigma)
    best = d * (LN2 - _posterior_moments(gain, sigma))
    assert true == pytest.approx(3.717, abs=0.005)
    assert 0.03 < true - best < 0.12, (true, best)
    k_u, k_e, k_f = jax.random.split(jax.random.PRNGKey(0), 3)
    u = jax.random.uniform(k_u, (n, d), minval=-1.0, maxval=1.0)
    s = jnp.clip(gain * u + sigma * jax.random.normal(k_e, (n, d)), -1.0, 1.0)
    settings = EvalSettings(samples=n)  # the shipped protocol's fitting settings
    got = float(held_out_mi(k_f, s, u, settings))
    print(f"saturating channel: Ĩ {got:.3f}, best Gaussian {best:.3f}, true {true:.3f}")
    assert best - 0.25 < got < best + 0.05
    assert got < true


def _lane_mean(window: float, horizon: int = 5, room_centre: float = 6.0):
    """The lane skillset as a secli policy mean on four_rooms_nav (z: the goal offset)."""

    def mean(obs, z):
        off = obs[0] - jnp.where(obs[0] >= 0, 1.0, -1.0) * room_centre
        d = z - off
        k = jnp.round(d)
        delta = k - d
        sat = (jnp.abs(delta) <= window) | ((k != 0) & (jnp.sign(delta) == -jnp.sign(k)))
        rule = jnp.where(sat, jnp.where(k >= 0, 1e3, -1e3), jnp.sign(delta) - delta)
        lane0 = 2.0 * jnp.round((z - (horizon - 1)) / 2.0) + (horizon - 1)
        return jnp.where(off == 0.0, z - lane0, rule)[None]

    return mean


@pytest.mark.slow
def test_lane_skillset_through_the_real_environment_matches_its_grid_model() -> None:
    """The stationary lane skillset rolled out through FourRoomsNav.step: the variational bound
    H(G) + E log q(G | S_n) with the grid model's posterior as q is a lower bound on the env's
    own I(G; S_n) (whatever the model's errors) and lands on the model's I (per axis, m = 50:
    3.87 nats), far above the Gaussian-noise estimate 3.19.  A model that got the clipping,
    the saturation atoms or the room redraw wrong would not."""
    m, n, count = 50, 5, 16384
    design = c.lane_design(c.ClippedStep(0.1, m), n, 2.0, goal_stride=2, tol=1e-4)
    prior = design.capacity.p
    env = FourRoomsNav()
    params = env.default_params
    skillset = Skillset(env, params, _lane_mean(0.04 + 0.5 / m), jnp.float32(np.log(5.0)), 0.1, 2)
    rng = np.random.default_rng(0)
    idx = rng.choice(len(prior), size=(count, 2), p=prior)
    u = jnp.asarray(design.goals[idx] / 5.0, jnp.float32)
    smp = sample_skillset(jax.random.PRNGKey(0), skillset, count, u=u)
    pos = np.asarray(smp.obs_n, np.float64)
    off = pos - np.where(pos >= 0, 1.0, -1.0) * 6.0
    exact = off == np.rint(off)
    assert 0.005 < exact.mean() < 0.06  # some skills end exactly on an odd integer
    assert set(np.unique(off[exact]).astype(int)) <= {-5, -3, -1, 1, 3, 5}
    columns = {
        (bool(e), round(float(x) * m)): i
        for i, (x, e) in enumerate(zip(design.outcome, design.exact, strict=True))
    }
    h_g = float(-np.sum(prior[prior > 0] * np.log(prior[prior > 0])))
    for axis in range(2):
        col = np.array(
            [
                columns.get((bool(e), round(x * m)), -1)
                for x, e in zip(off[:, axis], exact[:, axis], strict=True)
            ]
        )
        bound = h_g + design.posterior_log(idx[:, axis], col, prior).mean()
        print(f"axis {axis}: env bound {bound:.3f}, model {design.capacity.lower:.3f}")
        assert abs(bound - design.capacity.lower) < 0.05
        assert bound > c.gaussian_heuristic(10.0, 0.1) + 0.5
