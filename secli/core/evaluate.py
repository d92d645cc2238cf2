"""The evaluation protocol (DESIGN.md §4): the size of a skillset in nats, honestly measured.

From the single start state, draw N skills from the greedy skillset (φ, π) and roll them out; split
the (u, s_n) samples into train / validation / test; fit a FRESH diagonal-Gaussian posterior
q(z | s_n) on the train split with early stopping on the validation split; report Ĩ (eq. 8) on the
held-out test split.  Repeats use independent samples and posteriors; the mean and its standard
error are reported.  Held-out scoring keeps Ĩ a lower bound: a posterior scored on its own training
samples can overfit and overstate the size.

Estimator bias to know: a diagonal Gaussian fitted to u uniform on a box loses ½·log(2πe/12) ≈
0.176 nats per skill dimension, so a skillset with no information reads about -0.18·d
(`NO_INFORMATION_PER_DIM`).
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from secli.core import posterior as post
from secli.core.skillset import Normalizer, Samples, Skillset, entropy_z, sample_skillset

NO_INFORMATION_PER_DIM = -0.5 * float(np.log(2 * np.pi * np.e / 12.0))


class EvalSettings(NamedTuple):
    """Protocol settings (the pipeline's `eval` section)."""

    samples: int = 8192
    repeats: int = 5
    train_fraction: float = 0.6
    val_fraction: float = 0.2
    posterior_hidden: tuple[int, ...] = (64, 64)
    learning_rate: float = 1e-3
    batch_size: int = 256
    max_steps: int = 20000
    eval_every: int = 250
    patience: int = 8
    # A keypoint posterior's (image_shape, maps, sharpness) for image observations; None: an MLP.
    image: tuple[tuple[int, int, int], int, float] | None = None


KEYPOINT_SHARPNESS = 10.0  # the evaluation posterior's, the same for every method


def posterior_image(
    env: Any, net: str = "auto", maps: int = 8
) -> tuple[tuple[int, int, int], int, float] | None:
    """`EvalSettings.image` for posterior network `net`: auto is a keypoint posterior with `maps`
    maps on an env that declares an image_shape, else an MLP (None)."""
    if net == "auto":
        net = "mlp" if env.image_shape is None else "keypoint"
    return None if net == "mlp" else (env.image_shape, maps, KEYPOINT_SHARPNESS)


def fit_posterior(
    key: jax.Array, obs_n: jax.Array, u: jax.Array, s: EvalSettings, train: slice, val: slice
) -> tuple[Any, jax.Array, Normalizer]:
    """A fresh posterior fitted with early stopping to rollouts obs_n [N, o], u [N, d]: trained on
    the `train` rows, validated on the `val` rows, inputs normalised by the train rows' mean and
    std (a keypoint posterior, `s.image`, reads raw pixels).  Returns (its network spec, its
    parameters, the normaliser)."""
    if s.image is None:
        norm = Normalizer(obs_n[train].mean(0), jnp.maximum(obs_n[train].std(0), 1e-3))
    else:
        norm = Normalizer(jnp.zeros(obs_n.shape[1]), jnp.ones(obs_n.shape[1]))
    x = norm(obs_n)
    spec = post.posterior_spec(x.shape[1], u.shape[1], s.posterior_hidden, s.image)
    fit = post.fit_early_stopping(
        key,
        spec,
        x[train],
        u[train],
        x[val],
        u[val],
        learning_rate=s.learning_rate,
        batch_size=s.batch_size,
        max_steps=s.max_steps,
        eval_every=s.eval_every,
        patience=s.patience,
    )
    return spec, fit.psi, norm


def held_out_mi(key: jax.Array, obs_n: jax.Array, u: jax.Array, s: EvalSettings) -> jax.Array:
    """Ĩ in nats on the test split of one sample set, with a fresh early-stopped posterior."""
    n = obs_n.shape[0]
    perm = jax.random.permutation(jax.random.fold_in(key, 1), n)
    obs_n, u = obs_n[perm], u[perm]
    n_train, n_val = int(n * s.train_fraction), int(n * s.val_fraction)
    tr, va, te = slice(0, n_train), slice(n_train, n_train + n_val), slice(n_train + n_val, n)
    spec, psi, norm = fit_posterior(key, obs_n, u, s, tr, va)
    return post.mi_estimate(spec, psi, norm(obs_n[te]), u[te])


class EvalResult(NamedTuple):
    """Mean and standard error of the held-out Ĩ over repeats, plus the skillset's φ and H(Z).

    `mi_underlying_*`: the same protocol on the same samples with an MLP posterior on the
    underlying state s_n (agent / object cells, positions) instead of the observation.
    """

    mi_nats: float
    mi_stderr: float
    per_repeat: list[float]
    phi: float
    h_z_nats: float
    mi_underlying_nats: float
    mi_underlying_stderr: float


def evaluate(key: jax.Array, skillset: Skillset, settings: EvalSettings) -> EvalResult:
    """Run the protocol on `skillset`: `settings.repeats` independent sample sets and posteriors.

    Compiled once per (env, env_params, sigma0, skill_dim, settings, policy function, shapes):
    a `policy_mean` that is a `jax.tree_util.Partial` (its arrays, e.g. π and the normaliser,
    as arguments) and φ are traced, so every checkpoint of a run shares the compiled code; any
    other callable is compiled again for each call."""
    if not isinstance(skillset.policy_mean, jax.tree_util.Partial):
        partial = jax.tree_util.Partial(skillset.policy_mean)
        skillset = dataclasses.replace(skillset, policy_mean=partial)
    phi, skill_dim = skillset.phi, skillset.skill_dim
    pairs = []
    for k in jax.random.split(key, settings.repeats):
        mi, k_f, smp = _observed_mi(k, skillset, settings)
        # Where every observation is its state (four rooms, mountain car) the state's fit would
        # repeat the observation's on the same rows with the same key: reuse it.
        same = (
            settings.image is None
            and smp.obs_n.shape == smp.state_n.shape
            and bool(jnp.array_equal(smp.obs_n, smp.state_n))
        )
        pairs.append((mi, mi if same else _underlying_mi(k_f, smp, settings)))
    values = [float(v) for v, _ in pairs]
    under = [float(v) for _, v in pairs]
    return EvalResult(
        float(np.mean(values)),
        _stderr(values),
        values,
        float(phi),
        float(entropy_z(phi, skill_dim)),
        float(np.mean(under)),
        _stderr(under),
    )


@functools.partial(jax.jit, static_argnums=(2,))
def _observed_mi(
    k: jax.Array, skillset: Skillset, settings: EvalSettings
) -> tuple[jax.Array, jax.Array, Samples]:
    """One repeat: (held-out Ĩ of the observations, the fit's key, the samples)."""
    k_s, k_f = jax.random.split(k)
    smp = sample_skillset(k_s, skillset, settings.samples)
    return held_out_mi(k_f, smp.obs_n, smp.u, settings), k_f, smp


@functools.partial(jax.jit, static_argnums=(2,))
def _underlying_mi(k_f: jax.Array, smp: Samples, settings: EvalSettings) -> jax.Array:
    """The same repeat's held-out Ĩ of the underlying state, with an MLP posterior."""
    return held_out_mi(k_f, smp.state_n, smp.u, settings._replace(image=None))


def _stderr(values: list[float]) -> float:
    return float(np.std(values, ddof=1) / np.sqrt(len(values))) if len(values) > 1 else 0.0
