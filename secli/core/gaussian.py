"""The diagonal Gaussian log-density, written once for every module that needs it."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

HALF_LOG_2PI = 0.5 * float(np.log(2 * np.pi))
"""½·log 2π, nats."""


def diagonal_log_density(residual: jax.Array, log_std: jax.Array | float) -> jax.Array:
    """log N(x; m, diag(s²)) summed over the last axis, in nats, from the standardised residual
    (x - m)/s [..., k] and log s (broadcast against it)."""
    return jnp.sum(-0.5 * residual**2 - log_std - HALF_LOG_2PI, axis=-1)
