"""Few-seed statistics for the results tables (numpy only), after rliable (Agarwal et al. 2021,
"Deep RL at the edge of the statistical precipice"): per-cell point estimates with percentile
stratified-bootstrap confidence intervals, and the probability of improvement P(X > Y).

A run that collapsed (reads within `COLLAPSE_MARGIN_NATS` of the no-information value) is
flagged by `collapsed`; the tables show it beside the estimate instead of averaging it away.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

COLLAPSE_MARGIN_NATS = 0.1
"""A run reading at most this far above the no-information value carries no information."""
BOOTSTRAP_SAMPLES = 2000
CONFIDENCE = 0.95


def collapsed(mi_nats: float, no_information_nats: float) -> bool:
    """Whether a held-out Ĩ (nats) reads at the no-information value (about -0.18 nats per skill
    dimension, e.g. -0.35 for d = 2)."""
    return mi_nats <= no_information_nats + COLLAPSE_MARGIN_NATS


def iqm(values: Sequence[float] | np.ndarray) -> Any:
    """Interquartile mean over the last axis: the mean of the middle half (an end value's share
    of the middle half weighted fractionally, so any n gives the mean of the 25th-75th
    percentile mass).  [..., n] -> [...] (a float for one dimension)."""
    x = np.sort(np.asarray(values, dtype=float), axis=-1)
    n = x.shape[-1]
    if n == 0:
        raise ValueError("iqm of no values")
    lo, hi = 0.25 * n, 0.75 * n
    edges = np.arange(n + 1)  # value i covers [i, i + 1) of the n-long ranked line
    weights = np.clip(np.minimum(edges[1:], hi) - np.maximum(edges[:-1], lo), 0.0, None)
    out = x @ weights / weights.sum()
    return float(out) if out.ndim == 0 else out


def median(values: Sequence[float] | np.ndarray) -> Any:
    """Median over the last axis: [..., n] -> [...] (a float for one dimension)."""
    out = np.median(np.asarray(values, dtype=float), axis=-1)
    return float(out) if out.ndim == 0 else out


@dataclasses.dataclass(frozen=True)
class Interval:
    """A point estimate with its percentile bootstrap interval (`lo`, `hi`) at `CONFIDENCE`."""

    point: float
    lo: float
    hi: float


def bootstrap_ci(
    strata: Sequence[Sequence[float]],
    statistic: Callable[..., float],
    *,
    samples: int = BOOTSTRAP_SAMPLES,
    seed: int = 0,
) -> Interval:
    """Stratified bootstrap: each of `strata` (e.g. the seeds of one cell, or of each method) is
    resampled with replacement within itself, `statistic` is taken on every resample, and the
    interval is the (1 ± CONFIDENCE)/2 percentiles.  `statistic` works over the last axis:
    given the strata as arrays [samples, n_i] it returns [samples].  Seeded: reproducible."""
    arrays = [np.asarray(s, dtype=float) for s in strata]
    if any(len(a) == 0 for a in arrays):
        raise ValueError("a stratum without values")
    rng = np.random.default_rng(seed)
    draws = [a[rng.integers(0, len(a), size=(samples, len(a)))] for a in arrays]
    stats = np.asarray(statistic(*draws))
    tail = 50 * (1 - CONFIDENCE)
    lo, hi = np.percentile(stats, [tail, 100 - tail])
    return Interval(float(statistic(*arrays)), float(lo), float(hi))


def probability_of_improvement(
    x: Sequence[float] | np.ndarray, y: Sequence[float] | np.ndarray
) -> Any:
    """P(X > Y) for one run of each drawn at random (ties count half): the Mann-Whitney U over
    n·m.  x [..., n], y [..., m] -> [...] (a float for one dimension)."""
    a = np.asarray(x, dtype=float)[..., :, None]
    b = np.asarray(y, dtype=float)[..., None, :]
    out = np.mean((a > b) + 0.5 * (a == b), axis=(-2, -1))
    return float(out) if out.ndim == 0 else out


def improvement(
    pairs: Sequence[tuple[Sequence[float], Sequence[float]]], *, seed: int = 0
) -> Interval:
    """The mean over tasks of P(X > Y), with its stratified-bootstrap interval (each method's
    runs resampled within each task), as rliable's `probability_of_improvement`."""
    strata = [s for pair in pairs for s in pair]

    def mean_poi(*resampled: np.ndarray) -> Any:
        its = zip(resampled[::2], resampled[1::2], strict=True)
        return np.mean([probability_of_improvement(a, b) for a, b in its], axis=0)

    return bootstrap_ci(strata, mean_poi, seed=seed)
