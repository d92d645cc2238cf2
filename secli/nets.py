"""MLPs as pure functions of one flat parameter vector.

The skill-conditioned policy π *is* a flat vector in Skillset Empowerment (the bandit's action), so
every network here is described by a static `MLPSpec` (layer sizes) and applied to a flat float32
vector.  Layout of the vector, layer by layer: the weight matrix W_l [in_l, out_l] row-major, then
the bias b_l [out_l].  Hidden layers use tanh or relu; the output layer is linear.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np


class MLPSpec(NamedTuple):
    """Static shape of an MLP: `sizes = (in, hidden..., out)` and the hidden activation."""

    sizes: tuple[int, ...]
    activation: str = "tanh"

    @property
    def num_params(self) -> int:
        return sum((i + 1) * o for i, o in zip(self.sizes[:-1], self.sizes[1:], strict=True))

    def layers(self) -> list[tuple[int, int, int]]:
        """(offset, in, out) of each layer's [W, b] block in the flat vector."""
        out, offset = [], 0
        for i, o in zip(self.sizes[:-1], self.sizes[1:], strict=True):
            out.append((offset, i, o))
            offset += (i + 1) * o
        return out


def _act(name: str, x: jax.Array) -> jax.Array:
    return jnp.tanh(x) if name == "tanh" else jax.nn.relu(x)


def init_mlp(key: jax.Array, spec: MLPSpec, out_scale: float = 1.0) -> jax.Array:
    """LeCun-normal weights, zero biases; the last layer's weights scaled by `out_scale`.

    Returns float32 [spec.num_params].
    """
    parts = []
    layers = spec.layers()
    for n, (key_l, (_, i, o)) in enumerate(
        zip(jax.random.split(key, len(layers)), layers, strict=True)
    ):
        w = jax.random.normal(key_l, (i, o), jnp.float32) / np.sqrt(i)
        if n == len(layers) - 1:
            w = w * out_scale
        parts += [w.ravel(), jnp.zeros(o, jnp.float32)]
    return jnp.concatenate(parts)


def init_policy(
    key: jax.Array, spec: MLPSpec, skill_inputs: int, out_scale: float, skill_gain: float
) -> jax.Array:
    """An initial skill-conditioned policy [num_params]: `init_mlp` with the output layer scaled by
    `out_scale` and the first layer's weights on the last `skill_inputs` inputs (the skill or
    goal, after the observation) multiplied by `skill_gain`."""
    flat = init_mlp(key, spec, out_scale=out_scale)
    out, start = spec.sizes[1], spec.sizes[0] - skill_inputs
    return flat.at[start * out : spec.sizes[0] * out].multiply(skill_gain)


def mlp_apply(spec: MLPSpec, flat: jax.Array, x: jax.Array) -> jax.Array:
    """Apply the MLP with parameters `flat` [num_params] to inputs x [..., in] -> [..., out]."""
    layers = spec.layers()
    for n, (offset, i, o) in enumerate(layers):
        w = flat[offset : offset + i * o].reshape(i, o)
        b = flat[offset + i * o : offset + (i + 1) * o]
        x = x @ w + b
        if n < len(layers) - 1:
            x = _act(spec.activation, x)
    return x


class Coordinates(NamedTuple):
    """Where each flat coordinate sits: its layer, input row (== in for a bias) and output column.

    All int32 [num_params]; static numpy arrays, built once per spec.
    """

    layer: np.ndarray
    row: np.ndarray
    col: np.ndarray


def coordinates(spec: MLPSpec) -> Coordinates:
    """The (layer, row, col) of every coordinate of the flat vector, in flat order."""
    layer, row, col = [], [], []
    for n, (_, i, o) in enumerate(spec.layers()):
        r, c = np.meshgrid(np.arange(i), np.arange(o), indexing="ij")
        layer += [np.full(i * o + o, n)]
        row += [r.ravel(), np.full(o, i)]
        col += [c.ravel(), np.arange(o)]
    return Coordinates(*(np.concatenate(a).astype(np.int32) for a in (layer, row, col)))


def mlp_apply_perturbed(
    spec: MLPSpec,
    flat: jax.Array,
    coords: Coordinates,
    index: jax.Array,
    delta: jax.Array,
    x: jax.Array,
) -> jax.Array:
    """Outputs of C networks that each differ from `flat` in one coordinate, without copying it.

    Network c is `flat` with coordinate `index[c]` increased by `delta[c]`.  Perturbing W_l[r, k]
    adds delta·h_{l-1}[r] to pre-activation k of layer l (a bias: delta), so every network runs on
    the shared weights in one large matmul plus a rank-one correction per row.

    Args:
      index: int32 [C]; delta: float32 [C]; x: float32 [C, B, in].
    Returns:
      float32 [C, B, out].
    """
    layer_c = jnp.asarray(coords.layer)[index]
    row_c = jnp.asarray(coords.row)[index]
    col_c = jnp.asarray(coords.col)[index]
    layers = spec.layers()
    for n, (offset, i, o) in enumerate(layers):
        w = flat[offset : offset + i * o].reshape(i, o)
        b = flat[offset + i * o : offset + (i + 1) * o]
        x_aug = jnp.concatenate([x, jnp.ones(x.shape[:-1] + (1,), x.dtype)], axis=-1)
        row = jnp.minimum(row_c, i)[:, None, None]  # rows of other layers may be out of range here
        picked = jnp.take_along_axis(x_aug, row, axis=-1)[..., 0]  # [C, B]
        amount = jnp.where(layer_c == n, delta, 0.0)[:, None] * picked  # [C, B]
        x = x @ w + b + amount[..., None] * jax.nn.one_hot(col_c, o, dtype=x.dtype)[:, None, :]
        if n < len(layers) - 1:
            x = _act(spec.activation, x)
    return x
