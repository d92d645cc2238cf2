"""Ceilings: how large I(Z; S_n) can be for ANY skillset of n steps on a domain, under its noise.

A skillset's size is bounded by what the domain lets any closed-loop policy transmit from its
skill to its skill-terminating state.  This module computes such bounds (and values some explicit
skillset reaches, so that each bound comes with how far it can be from the truth), in nats, in
float64 NumPy, with no file I/O; docs/ceilings.md derives every one.

- `blahut_arimoto`: the capacity of a finite channel, bracketed from both sides.
- `ClippedStep`: one action dimension, a = clip(μ + σ0·ε, −1, 1), on a grid of `m` cells per unit.
  Saturated actions (|μ| ≫ 1) move exactly ±1: they carry no noise.
- `shtarkov_walk`: an upper bound on I(Z; X_n) for X_n = X_0 + a_1 + ... + a_n with closed-loop
  control, log Σ_x sup_π P_π(X_n = x), each sup by backward dynamic programming over the grid
  (the bound is valid for policies that know the step index, so also for those that do not).
- `lane_design`: a stationary closed-loop skillset (the action a function of the position and
  the skill only, as secli's f_π(s, z)) that rejects a noisy step's outcome unless it lands
  within a window of an integer lane of its goal point, and then carries it there with
  saturated, noise-free steps; its exact channel on the grid, and its capacity by
  Blahut-Arimoto: a value some skillset reaches.  `window_design`: the same for a policy that
  knows the step index.
- `qr_nav_bounds`, `qr_pnp_bounds`: the discrete QR domains, where the bound is the log of the
  number of reachable cells and a skillset within 0.03 nats of it is exhibited.
- `saturating_step_mi`: the exact I(U; S) of one saturating step, a known answer for tests.
- `action_sequence_bound`: I(Z; S_n) ≤ n·k·C₁ when S_n is a deterministic function of the n
  clipped k-dimensional actions (mountain car, Ant).

Positions and actions are in units of one full step (the four-rooms step_size), grids in cells
of 1/m units; every grid computation converges as m grows (docs/ceilings.md gives the tables).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

_ERFC = np.vectorize(math.erfc, otypes=[np.float64])


def normal_cdf(x: np.ndarray | float) -> np.ndarray:
    """Φ(x), the standard normal CDF, in float64 (math.erfc, accurate in the far tails)."""
    return 0.5 * _ERFC(-np.asarray(x, np.float64) / math.sqrt(2.0))


def binary_entropy(p: float) -> float:
    """h(p) in nats (0 at p = 0 or 1)."""
    if p <= 0.0 or p >= 1.0:
        return 0.0
    return float(-p * math.log(p) - (1.0 - p) * math.log1p(-p))


# ---------------------------------------------------------------------------------------------
# Blahut-Arimoto


class Capacity(NamedTuple):
    """A channel's capacity bracketed: lower ≤ C ≤ upper (nats); p: the input distribution
    reached; iterations: how many updates it took."""

    lower: float
    upper: float
    p: np.ndarray
    iterations: int


def _divergences(w: np.ndarray, logw: np.ndarray, q: np.ndarray) -> np.ndarray:
    """D(W_x || q) for every row x of the channel w [X, Y] (0·log 0 = 0), nats."""
    logq = np.log(np.where(q > 0, q, 1.0))
    return np.sum(np.where(w > 0, w * (logw - logq[None, :]), 0.0), axis=1)


def blahut_arimoto(channel: np.ndarray, tol: float = 1e-6, max_iter: int = 20000) -> Capacity:
    """The capacity of the discrete memoryless channel `channel` [X, Y] (rows: P(y | x), each
    renormalised to sum to 1), by Blahut-Arimoto.

    Stops when the bracket log Σ_x p(x)·e^{D_x} ≤ C ≤ max_x D_x (D_x = D(W_x || p·W), Blahut
    1972) is narrower than `tol` nats, or after `max_iter` updates; both ends are returned."""
    w = np.asarray(channel, np.float64)
    w = w / w.sum(axis=1, keepdims=True)
    logw = np.log(np.where(w > 0, w, 1.0))
    p = np.full(w.shape[0], 1.0 / w.shape[0])
    lower, upper, iterations = -np.inf, np.inf, 0
    for iterations in range(1, max_iter + 1):  # noqa: B007 (returned)
        d = _divergences(w, logw, p @ w)
        top = float(d.max())
        lower = max(lower, top + float(np.log(np.sum(p * np.exp(d - top)))))
        upper = min(upper, top)
        if upper - lower < tol:
            break
        p = p * np.exp(d - top)
        p /= p.sum()
    return Capacity(float(lower), float(upper), p, iterations)


def mutual_information(channel: np.ndarray, p: np.ndarray) -> float:
    """I(X; Y) in nats for input distribution p [X] over the channel [X, Y]."""
    w = np.asarray(channel, np.float64)
    w = w / w.sum(axis=1, keepdims=True)
    logw = np.log(np.where(w > 0, w, 1.0))
    p = np.asarray(p, np.float64)
    return float(np.sum(p * _divergences(w, logw, p @ w)))


# ---------------------------------------------------------------------------------------------
# One clipped action dimension on a grid


@dataclass(frozen=True)
class ClippedStep:
    """The move a = clip(μ + σ·ε, −1, 1) of one action dimension, on cells of 1/m units.

    Means μ run over the cell lattice from −(m + K) to m + K cells (K covers 7σ, beyond which a
    step saturates with probability > 1 − 1e-12), then +∞ and −∞ (exactly saturated: the last
    two rows).  Outcomes j = −m..m cells: `cont[i, j]` the probability of a continuous move
    into cell j (cell [j − ½, j + ½) ∩ (−1, 1): the two end cells are half cells), `plus[i]`
    and `minus[i]` of the saturated moves ±1 exactly.  `merged` adds the saturated moves into
    the end cells, for a position that is already continuous (a move of exactly +1 from a
    continuous point lands on a continuous point)."""

    sigma: float
    m: int
    mu: np.ndarray = field(init=False, repr=False)
    cont: np.ndarray = field(init=False, repr=False)
    plus: np.ndarray = field(init=False, repr=False)
    minus: np.ndarray = field(init=False, repr=False)
    merged: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.sigma <= 0 or self.m < 1:
            raise ValueError(f"need sigma > 0 and m >= 1, got {self.sigma}, {self.m}")
        m, s = self.m, self.sigma * self.m  # s: the noise std in cells
        k = int(math.ceil(7.0 * s))
        mu = np.arange(-(m + k), m + k + 1, dtype=np.float64)
        j = np.arange(-m, m + 1, dtype=np.float64)
        hi = np.minimum(j + 0.5, m)[None, :]
        lo = np.maximum(j - 0.5, -m)[None, :]
        cont = normal_cdf((hi - mu[:, None]) / s) - normal_cdf((lo - mu[:, None]) / s)
        plus = 1.0 - normal_cdf((m - mu) / s)
        minus = normal_cdf((-m - mu) / s)
        zeros = np.zeros((2, 2 * m + 1))
        cont = np.concatenate([cont, zeros])
        plus = np.concatenate([plus, [1.0, 0.0]])
        minus = np.concatenate([minus, [0.0, 1.0]])
        merged = cont.copy()
        merged[:, -1] += plus
        merged[:, 0] += minus
        for name, value in (
            ("mu", np.concatenate([mu, [np.inf, -np.inf]])),
            ("cont", cont),
            ("plus", plus),
            ("minus", minus),
            ("merged", merged),
        ):
            object.__setattr__(self, name, value)

    @property
    def width(self) -> int:
        """Number of move cells, 2m + 1."""
        return 2 * self.m + 1

    def row(self, mu_cells: np.ndarray) -> np.ndarray:
        """Row indices of means `mu_cells` (in cells; ±inf allowed; others rounded to a cell and
        clipped into the lattice)."""
        mu_cells = np.asarray(mu_cells, np.float64)
        top = (len(self.mu) - 3) // 2  # the largest finite mean, in cells
        finite = np.nan_to_num(mu_cells, posinf=0.0, neginf=0.0)
        rows = (np.clip(np.rint(finite), -top, top) + top).astype(np.int64)
        rows = np.where(mu_cells == np.inf, 2 * top + 1, rows)
        return np.where(mu_cells == -np.inf, 2 * top + 2, rows)

    def channel(self) -> np.ndarray:
        """The single step as a channel: rows the means, columns the continuous cells then the
        saturated moves −1 and +1 (exact, distinguishable from every continuous move)."""
        return np.concatenate([self.cont, self.minus[:, None], self.plus[:, None]], axis=1)


def single_step_capacity(sigma: float, m: int = 200, tol: float = 1e-6) -> Capacity:
    """C₁(σ): the capacity of one clipped action dimension a = clip(μ + σ·ε, −1, 1), μ free, by
    Blahut-Arimoto on a grid of m cells per unit (the grid reads a little below the continuous
    channel's capacity and converges from below as m grows)."""
    return blahut_arimoto(ClippedStep(sigma, m).channel(), tol=tol)


def single_step_shtarkov(sigma: float) -> float:
    """A closed-form upper bound on C₁(σ): log ∫ sup_μ p(a | μ) da = log(2 + 2/(σ·√(2π))) (two
    saturated atoms, each with probability up to 1, and a continuous density up to φ(0)/σ on
    (−1, 1))."""
    return float(math.log(2.0 + 2.0 / (sigma * math.sqrt(2.0 * math.pi))))


def saturating_step_mi(gain: float, sigma: float, points: int = 1001) -> float:
    """I(U; S) in nats for S = clip(gain·U + σ·ε, −1, 1), U ~ U[−1, 1]: one step with a
    deterministic skill-to-mean map, by midpoint quadrature over u and s.  S is mixed: a
    density on (−1, 1) and atoms at ±1 (where gain > 1 most skills beyond 1/gain saturate and
    land there exactly), so I = E_u[∫ p(s|u) log(p(s|u)/p(s)) ds + Σ_± P(±|u) log(P(±|u)/P(±))]
    with differential and discrete parts kept apart."""
    u = -1.0 + (np.arange(points) + 0.5) * 2.0 / points
    s = -1.0 + (np.arange(2 * points) + 0.5) * 2.0 / (2 * points)
    mean = gain * u
    dens = np.exp(-0.5 * ((s[None, :] - mean[:, None]) / sigma) ** 2) / (
        sigma * math.sqrt(2.0 * math.pi)
    )
    marg = dens.mean(axis=0)
    ds = 2.0 / (2 * points)
    cont = np.sum(dens * np.log(np.maximum(dens, 1e-300) / marg[None, :]), axis=1) * ds
    total = cont.mean()
    for atom in (1.0 - normal_cdf((1.0 - mean) / sigma), normal_cdf((-1.0 - mean) / sigma)):
        pa = atom.mean()
        total += np.mean(np.where(atom > 0, atom * np.log(np.maximum(atom, 1e-300) / pa), 0.0))
    return float(total)


def gaussian_heuristic(length: float, sigma: float) -> float:
    """log(L / (σ·√(2πe))): uniform outcomes on an interval of length L minus the differential
    entropy of one N(0, σ²) step, the additive-Gaussian-noise estimate per dimension.  Not a
    bound here: saturated steps carry no noise and a closed loop can reject noisy outcomes."""
    return float(math.log(length / (sigma * math.sqrt(2.0 * math.pi * math.e))))


def action_sequence_bound(steps: int, action_dims: int, c1: float) -> float:
    """I(Z; S_n) ≤ I(Z; A_1..A_n) ≤ n·k·C₁ nats when S_n is a deterministic function of the n
    clipped k-dimensional actions (each step's action, given the past, reaches the skill only
    through its mean, a channel of capacity k·C₁).  `c1`: an upper value of C₁(σ0)
    (`single_step_capacity`, or `single_step_shtarkov` for a closed form)."""
    return float(steps * action_dims * c1)


# ---------------------------------------------------------------------------------------------
# n clipped steps summed: the Shtarkov bound by dynamic programming


def _window(values: np.ndarray, m: int) -> np.ndarray:
    """M [L, 2m+1] with M[d, c] = values[d − (c − m)] (zero outside): row d holds the values a
    move of j = c − m cells reaches from relative position d (d − j)."""
    padded = np.pad(values, m)
    view = np.lib.stride_tricks.sliding_window_view(padded, 2 * m + 1)
    return view[:, ::-1]


def _shift(values: np.ndarray, cells: int) -> np.ndarray:
    """out[d] = values[d − cells], zero outside."""
    out = np.zeros_like(values)
    if cells >= 0:
        out[cells:] = values[: len(values) - cells]
    else:
        out[:cells] = values[-cells:]
    return out


class WalkBound(NamedTuple):
    """The Shtarkov bound of one coordinate: `nats` = log `total`, `total` = Σ over continuous
    cells of sup_π P(cell) + `atoms` (exact end points, each reachable with probability 1);
    `sup_density` [cells] the continuous sup P(cell)·m per relative cell; `m` cells per unit."""

    nats: float
    total: float
    atoms: int
    sup_density: np.ndarray
    m: int


def shtarkov_walk(
    step: ClippedStep,
    horizon: int,
    exact_stay: bool = False,
    span: tuple[float, float] | None = None,
) -> WalkBound:
    """Upper bound on I(Z; X_n), X_n = X_0 + Σ_t a_t (a_t clipped noisy moves, X_0 exact), over
    closed-loop policies that may even know t: log Σ_x sup_π P_π(X_n = x) (I(Z; X) ≤
    E log(sup_z p(x|z) / p(x)) ≤ log ∫ sup_z p(x|z) dx, by Jensen).

    Outcomes: the continuous cells and the exact points (integers reached by saturated moves
    only).  Each continuous cell's sup P is one backward DP over relative positions d = x* − x,
    with two value functions: W for a continuous position (a saturated move from it stays
    continuous) and U for an exact one.  `exact_stay`: each step may also keep the coordinate
    exactly where it is (a pick-and-place object out of the agent's reach).  `span`: the
    outcome range relative to X_0 (default ±n); walls are not modelled, so this is for a
    coordinate whose walls no continuous position can reach before the last step."""
    m, n = step.m, horizon
    big = (n + 1) * m
    size = 2 * big + 1
    w_val = np.zeros(size)
    w_val[big] = 1.0  # continuous position in the cell itself
    u_val = np.zeros(size)  # an exact position is never a continuous outcome
    for _ in range(n):
        reach = _window(w_val, m)
        w_new = (reach @ step.merged.T).max(axis=1)
        u_opts = (
            reach @ step.cont.T
            + _shift(u_val, m)[:, None] * step.plus[None, :]
            + _shift(u_val, -m)[:, None] * step.minus[None, :]
        )
        u_new = u_opts.max(axis=1)
        if exact_stay:
            w_new, u_new = np.maximum(w_new, w_val), np.maximum(u_new, u_val)
        w_val, u_val = w_new, u_new
    lo, hi = span if span is not None else (-float(n), float(n))
    rel = np.arange(-big, big + 1) / m
    inside = (rel >= lo - 1e-9) & (rel <= hi + 1e-9)
    ints = np.arange(math.ceil(lo - 1e-9), math.floor(hi + 1e-9) + 1)
    parity_ok = np.ones(len(ints), bool) if exact_stay else (ints - n) % 2 == 0
    atoms = int(np.sum(parity_ok & (np.abs(ints) <= n)))
    total = float(u_val[inside].sum()) + atoms
    return WalkBound(float(np.log(total)), total, atoms, u_val * m, m)


# ---------------------------------------------------------------------------------------------
# A stationary lane design: a value some closed-loop skillset reaches


def lane_policy(d_cells: np.ndarray, m: int, window_cells: float) -> np.ndarray:
    """The lane design's mean action (cells; ±inf = saturated) at relative positions d = x* − x
    (cells) for goal point x*.  Lanes are the points x* − k (k integer); δ = x − (x* − k) is the
    offset from the nearest lane k.  Every step moves one lane (a saturated step exactly, an
    aimed step to the next lane's centre), so the lane's parity follows the step count.

    - |δ| ≤ `window_cells` (accepted): saturate toward x* (k ≥ 0: +, k < 0: −; at k = 0 the
      position alternates with lane −1, ending on lane 0 when the steps left are even);
    - rejected on the far side of its lane (δ pointing away from x*, k ≠ 0): saturate toward x*
      as well (it keeps its δ: no new noise);
    - rejected otherwise: a fresh noisy step aimed at the centre of lane k − sign(δ), which lies
      1 − |δ| units away."""
    d = np.asarray(d_cells, np.float64)
    k = np.rint(d / m)
    delta = k * m - d
    toward = np.where(k >= 0, np.inf, -np.inf)
    saturate = (np.abs(delta) <= window_cells) | ((k != 0) & (np.sign(delta) == -np.sign(k)))
    aim = np.sign(delta) * m - delta
    return np.where(saturate, toward, aim)


def lane_start(goal_cells: np.ndarray, m: int, horizon: int) -> np.ndarray:
    """The lane design's mean at the exact start 0 (cells): aim at the lane whose parity leaves
    an even number of steps after it (the integer k ≡ n − 1 (mod 2) nearest the goal point)."""
    g = np.asarray(goal_cells, np.float64) / m
    k = 2.0 * np.rint((g - (horizon - 1)) / 2.0) + (horizon - 1)
    return (g - k) * m


class Design(NamedTuple):
    """A designed skillset's channel: `capacity` its Blahut-Arimoto bracket (nats) over goal
    points; `channel` [goals, outcomes] (continuous cells, then exact points); `goals` the goal
    points and `outcome` each column's position (units); `exact` marks the exact points."""

    capacity: Capacity
    channel: np.ndarray
    goals: np.ndarray
    outcome: np.ndarray
    exact: np.ndarray

    def _mean(self, per_goal: np.ndarray, weights: np.ndarray | None) -> float:
        w = np.full(len(self.goals), 1.0 / len(self.goals)) if weights is None else weights
        return float(np.sum(w * per_goal) / np.sum(w))

    def exact_mass(self, weights: np.ndarray | None = None) -> float:
        """The probability of ending on an exact point, goal points weighted by `weights`
        (default uniform)."""
        return self._mean(self.channel[:, self.exact].sum(axis=1), weights)

    def uniform_mi(self) -> float:
        """I(goal; X_n) for goal points uniform over `goals`, nats."""
        return mutual_information(self.channel, np.full(len(self.goals), 1.0 / len(self.goals)))

    def error_within(self, radius: float, weights: np.ndarray | None = None) -> float:
        """P(|X_n − x*| ≤ radius) (continuous cells at their centres), goals by `weights`."""
        near = np.abs(self.outcome[None, :] - self.goals[:, None]) <= radius + 1e-12
        return self._mean((self.channel * near).sum(axis=1), weights)

    def mean_abs_error(self, weights: np.ndarray | None = None) -> float:
        """E|X_n − x*| (continuous cells at their centres), goals by `weights`."""
        err = np.abs(self.outcome[None, :] - self.goals[:, None])
        return self._mean((self.channel * err).sum(axis=1), weights)

    def posterior_log(self, goal_index: np.ndarray, column: np.ndarray, prior: np.ndarray):
        """log q(goal | outcome) of this channel's own posterior under `prior` [goals], for
        pairs (goal_index [N], outcome column [N]; −1: an outcome the channel never reaches),
        mixed with 1e-6 of the uniform posterior so that every pair has a finite value: the
        decoder of a variational lower bound H(G) + E log q(G | X) on another channel."""
        joint = prior[:, None] * self.channel / self.channel.sum(axis=1, keepdims=True)
        post = joint / np.maximum(joint.sum(axis=0, keepdims=True), 1e-300)
        q = np.where(column >= 0, post[goal_index, np.maximum(column, 0)], 0.0)
        return np.log((1.0 - 1e-6) * q + 1e-6 / len(self.goals))


def _propagate(step: ClippedStep, horizon: int, goals: np.ndarray, big: int, cont_rows, exact_rows):
    """The end-position channel [goals, outcomes] of a closed-loop policy from the exact start 0.

    `cont_rows(t)` -> [2·big + 1] mean rows at each continuous relative cell d = x* − x (index
    d + big); `exact_rows(t, k)` -> [goals] mean rows at exact integer position k.  Continuous
    mass is carried relative to each goal point (the dynamics are translation invariant away
    from walls), exact mass by absolute position.  Outcomes: the continuous cells of [−n, n],
    then the exact points (the columns nothing reaches dropped); also returns each column's
    position (units) and whether it is an exact point."""
    m, n = step.m, horizon
    g_count, size = len(goals), 2 * big + 1
    q = np.zeros((g_count, size))  # continuous mass at relative cell d (index d + big)
    ex = np.zeros((g_count, 2 * n + 1))  # exact mass at integer position k (index k + n)
    ex[:, n] = 1.0
    ks, offsets = np.arange(-n, n + 1), np.arange(-m, m + 1)
    everyone = np.arange(g_count)[:, None]
    for t in range(n):
        kernel = step.merged[cont_rows(t)]  # [size, 2m+1]
        q_new = np.zeros_like(q)
        for c, j in enumerate(offsets):  # a move of j cells takes d to d − j
            moved = q * kernel[None, :, c]
            if j >= 0:
                q_new[:, : size - j] += moved[:, j:]
            else:
                q_new[:, -j:] += moved[:, : size + j]
        ex_new = np.zeros_like(ex)
        for ki, k in enumerate(ks):
            mass = ex[:, ki]
            if not mass.any():
                continue
            rows = exact_rows(t, k)
            cols = (goals - k * m + big)[:, None] - offsets[None, :]
            np.add.at(q_new, (everyone, cols), mass[:, None] * step.cont[rows])
            if ki + 1 < len(ks):
                ex_new[:, ki + 1] += mass * step.plus[rows]
            if ki > 0:
                ex_new[:, ki - 1] += mass * step.minus[rows]
        q, ex = q_new, ex_new
    rel = np.arange(-big, big + 1)
    x_cells = goals[:, None] - rel[None, :]  # absolute continuous cell x = x* − d
    ok = np.abs(x_cells) <= n * m
    out = np.zeros((g_count, 2 * n * m + 1))
    np.add.at(out, (np.broadcast_to(everyone, x_cells.shape)[ok], x_cells[ok] + n * m), q[ok])
    channel = np.concatenate([out, ex], axis=1)
    lost = float(np.abs(channel.sum(axis=1) - 1.0).max())
    if lost > 1e-9:
        raise ValueError(f"probability mass left the outcome range ({lost:.2e}): a wider grid")
    where = np.concatenate([np.arange(-n * m, n * m + 1) / m, ks.astype(np.float64)])
    exact = np.concatenate([np.zeros(2 * n * m + 1, bool), np.ones(2 * n + 1, bool)])
    hit = channel.sum(axis=0) > 0
    return channel[:, hit], where[hit], exact[hit]


def lane_design(
    step: ClippedStep, horizon: int, window_cells: float, goal_stride: int = 2, tol: float = 1e-4
) -> Design:
    """The exact channel (on the grid) of the stationary lane design (`lane_policy`, with
    `lane_start` at the exact start) for goal points every `goal_stride` cells in [−n, n], and
    its capacity.  The policy reads only the position and the goal point, so it is a stationary
    f(s, z): its capacity is a value a skillset of secli's kind reaches, up to the grid's
    discretisation of the dynamics."""
    m, n = step.m, horizon
    goals = np.arange(-n * m, n * m + 1, goal_stride)
    big = 2 * n * m + m
    rows = step.row(lane_policy(np.arange(-big, big + 1), m, window_cells))
    start = step.row(lane_start(goals, m, n))

    def exact_rows(t: int, k: int) -> np.ndarray:
        return start if k == 0 else step.row(lane_policy(goals - k * m, m, window_cells))

    channel, where, exact = _propagate(step, n, goals, big, lambda t: rows, exact_rows)
    return Design(blahut_arimoto(channel, tol=tol), channel, goals / m, where, exact)


def window_design(
    step: ClippedStep, horizon: int, window_cells: float, goal_stride: int = 2, tol: float = 1e-4
) -> Design:
    """As `lane_design` for a policy that knows the step index t: at each (t, position) the
    mean that maximises P(|X_n − x*| ≤ window), by backward DP (an exact end point inside the
    window counts).  Not a stationary f(s, z): what knowing t would add."""
    m, n = step.m, horizon
    goals = np.arange(-n * m, n * m + 1, goal_stride)
    big = 2 * n * m + m
    rel = np.arange(-big, big + 1)
    w_val = (np.abs(rel) <= window_cells).astype(np.float64)
    u_val = w_val.copy()
    cont_rows: list[np.ndarray] = [np.empty(0, np.int64)] * n
    exact_tab: list[np.ndarray] = [np.empty(0, np.int64)] * n
    for t in reversed(range(n)):
        reach = _window(w_val, m)
        opts = reach @ step.merged.T
        u_opts = (
            reach @ step.cont.T
            + _shift(u_val, m)[:, None] * step.plus[None, :]
            + _shift(u_val, -m)[:, None] * step.minus[None, :]
        )
        cont_rows[t], exact_tab[t] = opts.argmax(axis=1), u_opts.argmax(axis=1)
        w_val, u_val = opts.max(axis=1), u_opts.max(axis=1)

    def exact_rows(t: int, k: int) -> np.ndarray:
        return exact_tab[t][goals - k * m + big]

    channel, where, exact = _propagate(step, n, goals, big, lambda t: cont_rows[t], exact_rows)
    return Design(blahut_arimoto(channel, tol=tol), channel, goals / m, where, exact)


# ---------------------------------------------------------------------------------------------
# QR: discrete moves through thresholds


def threshold_misfire(sigma: float, threshold: float) -> float:
    """P(a zero move misfires): a mean of 0 crosses ±threshold with probability 2·Φ(−t/σ)."""
    return float(2.0 * normal_cdf(-threshold / sigma))


def qr_axis_channel(sigma: float, threshold: float, horizon: int, size: int, start: int):
    """One QR axis (cells 0..size−2, from `start`, moves −1/0/+1 through the ±threshold of the
    clipped noisy action): the stationary design's exact channel [goal cells, end cells].

    Policy for goal cell c, at cell x: saturate toward c if x ≠ c; at c, if the displacement
    c − start and the horizon have the same parity, alternate (saturate toward the side that
    keeps inside the grid: the walls return it), else keep still with mean 0 (a noisy zero
    move, which misfires with `threshold_misfire`; a misfire before the last step is corrected
    by the saturated move back)."""
    top = size - 2
    cells = np.arange(top + 1)
    stay = 1.0 - threshold_misfire(sigma, threshold)
    side = threshold_misfire(sigma, threshold) / 2.0
    channel = []
    goals = [c for c in cells if abs(c - start) <= horizon]
    for c in goals:
        moves = np.zeros((top + 1, 3))  # P(−1), P(0), P(+1) at each cell
        for x in cells:
            if x < c:
                moves[x] = (0, 0, 1)
            elif x > c:
                moves[x] = (1, 0, 0)
            elif (c - start - horizon) % 2 == 0:
                moves[x] = (0, 0, 1) if c < top else (1, 0, 0)
            else:
                moves[x] = (side, stay, side)
        p = np.zeros(top + 1)
        p[start] = 1.0
        for _ in range(horizon):
            nxt = np.zeros_like(p)
            for x in cells:
                for dx, prob in zip((-1, 0, 1), moves[x], strict=True):
                    nxt[min(max(x + dx, 0), top)] += p[x] * prob
            p = nxt
        channel.append(p)
    return np.asarray(channel), np.asarray(goals)


class QRBounds(NamedTuple):
    """QR domain ceiling: upper = log(reachable underlying states) ≥ C ≥ lower (nats)."""

    upper: float
    lower: float
    reachable: int
    detail: dict


def qr_nav_bounds(sigma: float, threshold: float, horizon: int, size: int, start: tuple[int, int]):
    """qr_nav: C ≤ log(reachable cells) (H(S_n) ≤ log of its support); C ≥ the two axes'
    stationary designs' capacities added (each axis's policy reads its own coordinate only)."""
    lower, reach, caps = 0.0, 1, []
    for s in start:
        ch, goals = qr_axis_channel(sigma, threshold, horizon, size, s)
        cap = blahut_arimoto(ch, tol=1e-10)
        caps.append(cap)
        lower += cap.lower
        reach *= len(goals)
    detail = {
        "axis_capacity": [c.lower for c in caps],
        "misfire": threshold_misfire(sigma, threshold),
    }
    return QRBounds(float(np.log(reach)), lower, reach, detail)


def _qr_pnp_moves(state: np.ndarray, top: int, reach: float):
    """Every effective move of the qr_pnp states [N, 4] (agent row, col, object row, col): for
    each of the 81 requested move combinations, the next states [81, N, 4] and the number of
    noisy zero moves it needs [81, N] (a zero move on a dimension where neither saturated move
    gives the same result: not at a wall, and for the object only while within reach)."""
    combos = np.array(np.meshgrid(*([(-1, 0, 1)] * 4), indexing="ij")).reshape(4, -1).T
    near = np.sum((state[:, :2] - state[:, 2:]) ** 2, axis=1) <= reach**2
    nxt, cost = [], []
    for move in combos:
        agent = np.clip(state[:, :2] + move[:2], 0, top)
        obj = np.where(near[:, None], np.clip(state[:, 2:] + move[2:], 0, top), state[:, 2:])
        nxt.append(np.concatenate([agent, obj], axis=1))
        at_wall = (state == 0) | (state == top)
        zero = (move == 0)[None, :] & ~at_wall
        zero[:, 2:] &= near[:, None]
        cost.append(zero.sum(axis=1))
    return combos, np.asarray(nxt), np.asarray(cost)


def qr_pnp_bounds(
    sigma: float,
    threshold: float,
    horizon: int,
    size: int,
    agent_start: tuple[int, int],
    object_start: tuple[int, int],
    reach: float,
) -> QRBounds:
    """qr_pnp: C ≤ log(reachable (agent, object) cell pairs).  Lower: for each reachable state a
    fewest-noisy-zero-moves action sequence (DP over the 11⁴ states); kept where a stationary
    policy can follow it (no state met twice before the end with different moves); a uniform
    skill over the kept states, decoded as the end state, errs with probability Pe ≤ mean
    (1 − (1 − p₀)^zeros), so by Fano I ≥ log N − h(Pe) − Pe·log(N − 1)."""
    top = size - 2
    side = top + 1
    idx = lambda s: ((s[..., 0] * side + s[..., 1]) * side + s[..., 2]) * side + s[..., 3]  # noqa: E731
    grid = np.array(np.meshgrid(*([np.arange(side)] * 4), indexing="ij")).reshape(4, -1).T
    _, nxt, cost = _qr_pnp_moves(grid, top, reach)
    nxt_idx = idx(nxt)  # [81, S]
    total = side**4
    inf = 10**6
    best = np.full(total, inf)
    start = idx(np.array([*agent_start, *object_start]))
    best[start] = 0
    back = []  # per step: the previous state of each state on a cheapest path
    for _ in range(horizon):
        live = np.flatnonzero(best < inf)
        cand = best[live][None, :] + cost[:, live]  # [81, live]
        dest = nxt_idx[:, live]
        new = np.full(total, inf)
        np.minimum.at(new, dest.ravel(), cand.ravel())
        prev = np.full(total, -1)
        for c in range(len(cost)):
            hit = (cand[c] == new[dest[c]]) & (prev[dest[c]] < 0)
            prev[dest[c][hit]] = live[hit]  # any of equal-cost predecessors will do
        back.append(prev)
        best = new
    reachable = np.flatnonzero(best < inf)
    p0 = threshold_misfire(sigma, threshold)
    kept, fail = [], []
    for s in reachable:
        path = [s]
        for prev in reversed(back):
            path.append(prev[path[-1]])
        path = path[::-1]  # s_0 .. s_n
        following: dict[int, int] = {}  # a stationary policy: one next state per state
        ok = all(following.setdefault(a, b) == b for a, b in zip(path[:-1], path[1:], strict=True))
        (kept if ok else fail).append(s)
    kept = np.asarray(kept)
    errors = 1.0 - (1.0 - p0) ** best[kept]
    pe = float(errors.mean())
    count = len(kept)
    lower = math.log(count) - binary_entropy(pe) - pe * math.log(count - 1)
    detail = {
        "misfire": p0,
        "kept": count,
        "not_stationary": len(fail),
        "mean_noisy_zeros": float(best[kept].mean()),
        "error_bound": pe,
    }
    return QRBounds(float(np.log(len(reachable))), float(lower), int(len(reachable)), detail)


def qr_pnp_reachable(size: int, agent_start, object_start, reach: float, horizon: int) -> int:
    """How many (agent, object) cell pairs qr_pnp reaches in exactly `horizon` moves."""
    top = size - 2
    states = np.array([[*agent_start, *object_start]])
    for _ in range(horizon):
        _, nxt, _ = _qr_pnp_moves(states, top, reach)
        states = np.unique(nxt.reshape(-1, 4), axis=0)
    return len(states)
