"""Diagonal-Gaussian variational posteriors q(z | s_n) and the variational MI estimate.

The posterior predicts the *unit* skill u = z / e^φ ∈ [-1, 1]^d, so its outputs stay O(1) whatever
φ is; by the change of variables log q(z) = log N(u; m, s²) - d·φ, and the estimate of paper eq. 8,

    Ĩ = E[log q(z | s_n) - log φ(z)] = E[log N(u; m(s_n), s(s_n)²)] + d·log 2   (nats),

has φ cancel exactly.  The network (an MLP, or a keypoint network on images) maps the normalised
s_n to [m (d), raw log-std (d)]; the log-std is squashed into [LOG_STD_MIN, LOG_STD_MAX].  A
fresh posterior predicts the marginal of u ~ U[-1, 1]^d (mean 0, std 1/√3), so an untrained or
early-stopped posterior reads the no-information value, never less.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax

from secli.core.gaussian import diagonal_log_density
from secli.core.nets import MLPSpec, Net, activate, keypoint_spec
from secli.core.skillset import LOG2

LOG_STD_MIN, LOG_STD_MAX = -7.0, 1.0
# raw output 0 <-> log-std 0 (unit std).
_RAW_OFFSET = float(np.log(-LOG_STD_MIN / LOG_STD_MAX))
# The raw output giving std 1/√3, the best Gaussian fit to u ~ U[-1, 1].
_MARGINAL_LOG_STD = -0.5 * float(np.log(3.0))
_MARGINAL_RAW = float(
    np.log((_MARGINAL_LOG_STD - LOG_STD_MIN) / (LOG_STD_MAX - _MARGINAL_LOG_STD)) - _RAW_OFFSET
)


def posterior_spec(
    input_size: int,
    skill_dim: int,
    hidden: tuple[int, ...],
    image: tuple[tuple[int, int, int], int, float] | None = None,
) -> Net:
    """Spec of a posterior over `input_size` inputs (normalised s_n, then any extra inputs): an MLP,
    or with `image` = (image_shape, maps, sharpness) a keypoint network (`secli.core.nets`) over the
    image and any inputs after it."""
    if image is None:
        return MLPSpec((input_size, *hidden, 2 * skill_dim), "relu")
    shape, maps, sharpness = image
    extra = input_size - int(np.prod(shape))
    return keypoint_spec(shape, maps, extra, hidden, 2 * skill_dim, "relu", sharpness)


def init_posterior(key: jax.Array, spec: Net) -> jax.Array:
    """A fresh posterior [num_params]: small output weights, log-std bias at the marginal's.

    It starts near N(0, 1/3) per skill dimension, the Gaussian closest to u ~ U[-1, 1].
    """
    d = spec.out_size // 2
    return spec.init(key, out_scale=0.1).at[-d:].set(_MARGINAL_RAW)


def log_prob(spec: Net, psi: jax.Array, x: jax.Array, u: jax.Array) -> jax.Array:
    """log N(u; m(x), s(x)²) summed over skill dimensions: x [..., in], u [..., d] -> [...]."""
    return _gaussian_log_prob(spec.apply(psi, x), u)


def gaussian(spec: Net, psi: jax.Array, x: jax.Array) -> tuple[jax.Array, jax.Array]:
    """The posterior's Gaussian over the unit skill u: (mean, log-std), each [..., d], from x
    [..., in]."""
    return _mean_log_std(spec.apply(psi, x))


def _mean_log_std(out: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Network output [..., 2d] -> (mean, log-std squashed into [LOG_STD_MIN, LOG_STD_MAX])."""
    d = out.shape[-1] // 2
    mean, raw = out[..., :d], out[..., d:]
    return mean, LOG_STD_MIN + (LOG_STD_MAX - LOG_STD_MIN) * jax.nn.sigmoid(raw + _RAW_OFFSET)


def _gaussian_log_prob(out: jax.Array, u: jax.Array) -> jax.Array:
    mean, log_std = _mean_log_std(out)
    z = (u - mean) * jnp.exp(-log_std)
    return diagonal_log_density(z, log_std)


def split_head(spec: Net, psi: jax.Array) -> tuple[Net, jax.Array, jax.Array]:
    """Split a posterior into its trunk (all hidden layers) and its linear output head.

    Returns (trunk spec, trunk params, head params [(hidden + 1) · 2d]); see `features`.
    """
    trunk, offset = spec.split_head()
    return trunk, psi[:offset], psi[offset:]


def features(trunk: Net, params: jax.Array, x: jax.Array) -> jax.Array:
    """The last hidden layer's activations [..., hidden] of a trunk from `split_head`."""
    return activate(trunk.activation, trunk.apply(params, x))


def head_log_prob(head: jax.Array, h: jax.Array, u: jax.Array) -> jax.Array:
    """`log_prob` from features h [..., hidden] and head params (from `split_head`) -> [...]."""
    hidden, out = h.shape[-1], 2 * u.shape[-1]
    w, b = head[: hidden * out].reshape(hidden, out), head[hidden * out :]
    return _gaussian_log_prob(h @ w + b, u)


def mi_estimate(spec: Net, psi: jax.Array, x: jax.Array, u: jax.Array) -> jax.Array:
    """The variational MI Ĩ in nats (eq. 8) over samples x [N, in], u [N, d]."""
    return jnp.mean(log_prob(spec, psi, x, u)) + u.shape[-1] * LOG2


def train_steps(
    spec: Net,
    optimizer: optax.GradientTransformation,
    psi: jax.Array,
    opt_state: optax.OptState,
    x: jax.Array,
    u: jax.Array,
    steps: int,
) -> tuple[jax.Array, optax.OptState]:
    """`steps` full-batch maximum-likelihood steps (eq. 16) on samples x [N, in], u [N, d]."""

    def loss(p):
        return -jnp.mean(log_prob(spec, p, x, u))

    def body(carry, _):
        p, s = carry
        updates, s = optimizer.update(jax.grad(loss)(p), s, p)
        return (optax.apply_updates(p, updates), s), None

    (psi, opt_state), _ = jax.lax.scan(body, (psi, opt_state), None, length=steps)
    return psi, opt_state


def normalized_descent(loss, params: jax.Array, steps: int, step_length: float) -> jax.Array:
    """`steps` gradient steps of fixed length `step_length` (Euclidean, parameter space).

    The step's size does not grow with the loss's sharpness, so the same setting is stable for a
    wide posterior early in training and a sharp one late (plain gradient descent with a fixed
    rate diverges once the posterior's std shrinks, since the gradients grow like 1/std²).
    """

    def body(_, p):
        g = jax.grad(loss)(p)
        return p - step_length * g / (jnp.linalg.norm(g) + 1e-12)

    return jax.lax.fori_loop(0, steps, body, params)


class FitResult(NamedTuple):
    """A posterior fitted with early stopping: its parameters, best validation loss, steps run."""

    psi: jax.Array
    val_loss: jax.Array
    steps: jax.Array


def fit_early_stopping(
    key: jax.Array,
    spec: Net,
    x_train: jax.Array,
    u_train: jax.Array,
    x_val: jax.Array,
    u_val: jax.Array,
    *,
    learning_rate: float,
    batch_size: int,
    max_steps: int,
    eval_every: int,
    patience: int,
) -> FitResult:
    """Train a fresh posterior by minibatch Adam until the validation loss stops improving.

    Validation loss (mean -log N(u), nats) is checked every `eval_every` steps; training stops
    after `patience` checks without improvement or at `max_steps`, returning the best parameters.
    One `lax.while_loop`, no host sync.
    """
    k_init, k_loop = jax.random.split(key)
    psi0 = init_posterior(k_init, spec)
    optimizer = optax.adam(learning_rate)
    n = x_train.shape[0]
    batch_size = min(batch_size, n)

    def val_loss(p):
        return -jnp.mean(log_prob(spec, p, x_val, u_val))

    def chunk(carry):
        k, p, s, best_p, best, since, step = carry

        def sgd(c, k_b):
            p, s = c
            idx = jax.random.randint(k_b, (batch_size,), 0, n)
            g = jax.grad(lambda q: -jnp.mean(log_prob(spec, q, x_train[idx], u_train[idx])))(p)
            updates, s = optimizer.update(g, s, p)
            return (optax.apply_updates(p, updates), s), None

        k, k_c = jax.random.split(k)
        (p, s), _ = jax.lax.scan(sgd, (p, s), jax.random.split(k_c, eval_every))
        v = val_loss(p)
        better = v < best
        best_p = jnp.where(better, p, best_p)
        return (
            k,
            p,
            s,
            best_p,
            jnp.where(better, v, best),
            jnp.where(better, 0, since + 1),
            step + eval_every,
        )

    def running(carry):
        return (carry[5] < patience) & (carry[6] < max_steps)

    init = (k_loop, psi0, optimizer.init(psi0), psi0, val_loss(psi0), 0, 0)
    _, _, _, best_p, best, _, steps = jax.lax.while_loop(running, chunk, init)
    return FitResult(best_p, best, steps)
