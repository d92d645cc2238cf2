"""Networks as pure functions of one flat parameter vector: MLPs and keypoint networks.

The skill-conditioned policy π *is* a flat vector in Skillset Empowerment (the bandit's action), so
every network here is described by a static spec (`MLPSpec`, `KeypointSpec`) and applied to a flat
float32 vector.  Both specs share one interface: `num_params`, `init(key, out_scale)`,
`apply(flat, x)` and `split_head()` (trunk spec and the offset of the linear output layer).

MLP layout, layer by layer: the weight matrix W_l [in_l, out_l] row-major, then the bias b_l
[out_l].  Hidden layers use tanh or relu; the output layer is linear.
"""

from __future__ import annotations

import functools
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

    def init(self, key: jax.Array, out_scale: float = 1.0) -> jax.Array:
        return init_mlp(key, self, out_scale)

    def apply(self, flat: jax.Array, x: jax.Array) -> jax.Array:
        return mlp_apply(self, flat, x)

    def split_head(self) -> tuple[MLPSpec, int]:
        """(trunk: every layer but the output layer, offset of the output layer's block)."""
        return MLPSpec(self.sizes[:-1], self.activation), self.layers()[-1][0]

    @property
    def first_layer(self) -> tuple[int, int, int]:
        """(offset, in, out) of the first dense layer, whose rows are the inputs."""
        return self.layers()[0]

    @property
    def out_size(self) -> int:
        return self.sizes[-1]

    @property
    def macs(self) -> int:
        """Multiply-adds of one forward pass."""
        return sum(i * o for i, o in zip(self.sizes[:-1], self.sizes[1:], strict=True))

    def layers(self) -> list[tuple[int, int, int]]:
        """(offset, in, out) of each layer's [W, b] block in the flat vector."""
        out, offset = [], 0
        for i, o in zip(self.sizes[:-1], self.sizes[1:], strict=True):
            out.append((offset, i, o))
            offset += (i + 1) * o
        return out


def activate(name: str, x: jax.Array) -> jax.Array:
    """A hidden layer's activation `name` ("tanh" or "relu") of pre-activations x: the only place
    that chooses between them."""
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
    key: jax.Array, spec: Net, skill_inputs: int, out_scale: float, skill_gain: float
) -> jax.Array:
    """An initial skill-conditioned policy [num_params]: `spec.init` with the output layer scaled
    by `out_scale` and the first dense layer's weights on its last `skill_inputs` inputs (the
    skill or goal, after the observation or its keypoints) multiplied by `skill_gain`."""
    flat = spec.init(key, out_scale)
    offset, rows, out = spec.first_layer
    start = offset + (rows - skill_inputs) * out
    return flat.at[start : offset + rows * out].multiply(skill_gain)


def mlp_apply(spec: MLPSpec, flat: jax.Array, x: jax.Array) -> jax.Array:
    """Apply the MLP with parameters `flat` [num_params] to inputs x [..., in] -> [..., out]."""
    layers = spec.layers()
    for n, (offset, i, o) in enumerate(layers):
        w = flat[offset : offset + i * o].reshape(i, o)
        b = flat[offset + i * o : offset + (i + 1) * o]
        x = x @ w + b
        if n < len(layers) - 1:
            x = activate(spec.activation, x)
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
            x = activate(spec.activation, x)
    return x


class KeypointSpec(NamedTuple):
    """Static shape of a keypoint network over an image observation plus `extra` flat inputs.

    A 1x1 convolution maps each pixel's C channels to `maps` logits (times the fixed
    `sharpness`; no bias, since a constant cancels in the softmax); a spatial soft-argmax turns
    each map into its expected (row, col), scaled to [-1, 1]; the MLP `head` reads [keypoints
    (2·maps), extra inputs] (Levine et al. 2016; Finn et al. 2016).  Input x [..., H·W·C + extra]:
    the image flattened row-major over [row, col, channel], then the extra inputs.  Flat layout:
    the convolution's weights [C, maps] row-major, then the head's parameters.
    """

    image_shape: tuple[int, int, int]
    maps: int
    head: MLPSpec
    sharpness: float = 10.0

    @property
    def conv_params(self) -> int:
        return self.image_shape[2] * self.maps

    @property
    def num_params(self) -> int:
        return self.conv_params + self.head.num_params

    @property
    def activation(self) -> str:
        return self.head.activation

    @property
    def out_size(self) -> int:
        return self.head.sizes[-1]

    @property
    def macs(self) -> int:
        """Multiply-adds of one forward pass: convolution, soft-argmax sums, head."""
        h, w, c = self.image_shape
        return h * w * (c + 2) * self.maps + self.head.macs

    @property
    def first_layer(self) -> tuple[int, int, int]:
        """(offset, in, out) of the head's first dense layer (its rows: keypoints, extra)."""
        offset, rows, out = self.head.layers()[0]
        return self.conv_params + offset, rows, out

    def init(self, key: jax.Array, out_scale: float = 1.0) -> jax.Array:
        """The head as `init_mlp`; convolution weights N(0, 1/C), except that a network with at
        least one map per corner of the colour cube (maps ≥ 2^C) starts its first 2^C maps on
        the corners (±1/√C per channel): every contrast direction has a map from the start."""
        k_conv, k_head = jax.random.split(key)
        c = self.image_shape[2]
        conv = jax.random.normal(k_conv, (c, self.maps), jnp.float32) / np.sqrt(c)
        if self.maps >= 2**c:
            bits = (np.arange(2**c)[None, :] >> np.arange(c)[:, None]) & 1  # [C, 2^C]
            conv = conv.at[:, : 2**c].set((2.0 * bits - 1.0) / np.sqrt(c))
        return jnp.concatenate([conv.ravel(), init_mlp(k_head, self.head, out_scale)])

    def keypoints(self, conv: jax.Array, x: jax.Array) -> jax.Array:
        """Expected (row, col) of each map's spatial softmax, in [-1, 1]: [..., 2·maps], ordered
        (row_0, col_0, row_1, col_1, ...), from x [..., H·W·C (+ anything after)]."""
        h, w, c = self.image_shape
        sums = image_stats(self, conv, x[..., : h * w * c].reshape(x.shape[:-1] + (h, w, c))).sums
        return (sums[..., 1:] / sums[..., :1]).reshape(x.shape[:-1] + (2 * self.maps,))

    def apply(self, flat: jax.Array, x: jax.Array) -> jax.Array:
        """Outputs [..., out] for inputs x [..., H·W·C + extra]."""
        h, w, c = self.image_shape
        keypoints = self.keypoints(flat[: self.conv_params], x)
        head_in = jnp.concatenate([keypoints, x[..., h * w * c :]], axis=-1)
        return mlp_apply(self.head, flat[self.conv_params :], head_in)

    def split_head(self) -> tuple[KeypointSpec, int]:
        """(trunk: convolution, keypoints and every head layer but the last, offset of the last)."""
        trunk, offset = self.head.split_head()
        return self._replace(head=trunk), self.conv_params + offset


Net = MLPSpec | KeypointSpec


class ImageStats(NamedTuple):
    """What a keypoint network's soft-argmax needs of a background image, per feature map.

    logits [..., H, W, K]: sharpness·conv(pixel); shift [..., K]: their max over the image;
    sums [..., K, 3]: Σ_p exp(logit_p - shift)·(1, row_p, col_p), row and col in [-1, 1].
    """

    logits: jax.Array
    shift: jax.Array
    sums: jax.Array


def image_stats(spec: KeypointSpec, conv: jax.Array, image: jax.Array) -> ImageStats:
    """`ImageStats` of images [..., H, W, C] under convolution weights conv [C·maps]."""
    h, w, c = spec.image_shape
    logits = spec.sharpness * (image @ conv.reshape(c, spec.maps))  # [..., H, W, K]
    shift = jax.lax.stop_gradient(logits.max(axis=(-3, -2)))  # softmax is shift-invariant
    e = jnp.exp(logits - shift[..., None, None, :])
    rows, cols = jnp.linspace(-1.0, 1.0, h), jnp.linspace(-1.0, 1.0, w)
    sums = jnp.stack(
        [
            e.sum(axis=(-3, -2)),
            jnp.einsum("...hwk,h->...k", e, rows),
            jnp.einsum("...hwk,w->...k", e, cols),
        ],
        axis=-1,
    )
    return ImageStats(logits, shift, sums)


def sprite_pixels(cells: jax.Array, sprite_shape: tuple[int, int]) -> tuple[jax.Array, jax.Array]:
    """Rows and columns, int32 [S, h, w] each, of the pixels of sprites with top-left cells
    [S, 2]."""
    h, w = sprite_shape
    rows = cells[:, 0, None, None] + jnp.arange(h)[None, :, None]
    cols = cells[:, 1, None, None] + jnp.arange(w)[None, None, :]
    shape = (cells.shape[0], h, w)
    return jnp.broadcast_to(rows, shape), jnp.broadcast_to(cols, shape)


def painted_keypoints(
    spec: KeypointSpec,
    conv: jax.Array,
    background: ImageStats,
    under: jax.Array,
    cells: jax.Array,
    colours: jax.Array,
    sprite_shape: tuple[int, int],
) -> jax.Array:
    """`KeypointSpec.keypoints` [2·maps] of a background with sprites painted on it in order
    (`secli.envs.base.paint`), from the background's stats alone: each visible sprite pixel
    replaces its background term in the soft-argmax sums.  Exact up to float rounding.

    background: one image's `ImageStats` (shift [K], sums [K, 3]; its logits are not read);
    under: the background's logits at the sprites' pixels, [S, h, w, K] (gathered by the caller
    at `sprite_pixels(cells, sprite_shape)`); cells int32 [S, 2]; colours [S, C].
    """
    h_img, w_img, c = spec.image_shape
    rows, cols = sprite_pixels(cells, sprite_shape)  # [S, h, w]
    later = jnp.arange(cells.shape[0])[:, None] < jnp.arange(cells.shape[0])[None, :]  # s < t
    inside = (  # inside[s, i, j, t]: pixel (i, j) of sprite s lies under sprite t
        (rows[..., None] >= cells[:, 0])
        & (rows[..., None] < cells[:, 0] + sprite_shape[0])
        & (cols[..., None] >= cells[:, 1])
        & (cols[..., None] < cells[:, 1] + sprite_shape[1])
    )
    visible = ~jnp.any(inside & later[:, None, None, :], axis=-1)  # [S, h, w]
    sprite_logits = spec.sharpness * (colours @ conv.reshape(c, spec.maps))  # [S, K]
    shift = jax.lax.stop_gradient(jnp.maximum(background.shift, sprite_logits.max(0)))  # [K]
    weight = jnp.stack(
        [
            jnp.ones(rows.shape),
            -1.0 + 2.0 * rows / (h_img - 1),
            -1.0 + 2.0 * cols / (w_img - 1),
        ],
        axis=-1,
    )[..., None, :]  # [S, h, w, 1, 3]
    gain = jnp.exp(sprite_logits - shift)[:, None, None, :] - jnp.exp(under - shift)  # [S,h,w,K]
    change = jnp.sum(jnp.where(visible[..., None, None], gain[..., None] * weight, 0.0), (0, 1, 2))
    sums = background.sums * jnp.exp(background.shift - shift)[:, None] + change  # [K, 3]
    return (sums[:, 1:] / sums[:, :1]).reshape(2 * spec.maps)


def keypoint_spec(
    image_shape: tuple[int, int, int],
    maps: int,
    extra: int,
    hidden: tuple[int, ...],
    out: int,
    activation: str,
    sharpness: float,
) -> KeypointSpec:
    """A keypoint network: `maps` keypoints and `extra` inputs -> hidden -> `out` outputs."""
    head = MLPSpec((2 * maps + extra, *hidden, out), activation)
    return KeypointSpec(tuple(image_shape), maps, head, sharpness)


def apply_perturbed(
    spec: Net, flat: jax.Array, index: jax.Array, delta: jax.Array, x: jax.Array
) -> jax.Array:
    """Outputs [C, B, out] of C networks, network c being `flat` with coordinate `index[c]`
    increased by `delta[c]`, on inputs x [C, B, in].

    An MLP uses the rank-one path (`mlp_apply_perturbed`, no parameter copies); any other network
    runs on explicit perturbed copies (cheap at a few hundred parameters).
    """
    if isinstance(spec, MLPSpec):
        return mlp_apply_perturbed(spec, flat, _coordinates(spec), index, delta, x)
    return jax.vmap(lambda i, d, xc: spec.apply(flat.at[i].add(d), xc))(index, delta, x)


@functools.cache
def _coordinates(spec: MLPSpec) -> Coordinates:
    return coordinates(spec)
