"""A Gaussian VAE over observations (Kingma & Welling, 2014), RIG's representation (appendix F).

Encoder x -> (mean, log-variance) of q(z|x) [d each]: an MLP over the pixels, or with `image` a
keypoint network (1x1 convolution, spatial soft-argmax, MLP: a spatial autoencoder's encoder,
Finn et al. 2016), the networks Skillset Empowerment's posteriors use; decoder MLP z -> sigmoid
image means with a fixed Gaussian pixel std `obs_std`; prior N(0, I).  Trained by minibatch Adam
on the negative ELBO per observation (nats).  Pure functions of flat parameter vectors; no I/O.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import optax

from secli.core.gaussian import diagonal_log_density
from secli.core.nets import MLPSpec, Net, init_mlp, keypoint_spec, mlp_apply


class VAE(NamedTuple):
    """Static shapes: observations [obs_size], latents [latent_dim], hidden widths; `image` =
    (image_shape, maps, sharpness) gives the encoder keypoints (None: an MLP over the pixels)."""

    obs_size: int
    latent_dim: int
    hidden: tuple[int, ...]
    obs_std: float
    image: tuple[tuple[int, int, int], int, float] | None = None

    @property
    def encoder(self) -> Net:
        if self.image is None:
            return MLPSpec((self.obs_size, *self.hidden, 2 * self.latent_dim), "relu")
        shape, maps, sharpness = self.image
        return keypoint_spec(shape, maps, 0, self.hidden, 2 * self.latent_dim, "relu", sharpness)

    @property
    def decoder(self) -> MLPSpec:
        return MLPSpec((self.latent_dim, *self.hidden, self.obs_size), "relu")

    def init(self, key: jax.Array) -> tuple[jax.Array, jax.Array]:
        """(encoder params, decoder params)."""
        k_e, k_d = jax.random.split(key)
        return self.encoder.init(k_e, out_scale=0.1), init_mlp(k_d, self.decoder)

    def encode(self, params, x: jax.Array) -> tuple[jax.Array, jax.Array]:
        """q(z|x): mean and log-variance [..., d] for observations x [..., obs_size]."""
        out = self.encoder.apply(params[0], x)
        return out[..., : self.latent_dim], jnp.clip(out[..., self.latent_dim :], -10.0, 4.0)

    def decode(self, params, z: jax.Array) -> jax.Array:
        """Decoded image means [..., obs_size] in (0, 1) for latents z [..., d]."""
        return jax.nn.sigmoid(mlp_apply(self.decoder, params[1], z))

    def loss(self, params, x: jax.Array, key: jax.Array) -> jax.Array:
        """Mean negative ELBO (nats per observation) over x [N, obs_size]."""
        mean, log_var = self.encode(params, x)
        z = mean + jnp.exp(0.5 * log_var) * jax.random.normal(key, mean.shape)
        residual = (x - self.decode(params, z)) / self.obs_std
        log_lik = diagonal_log_density(residual, np.log(self.obs_std))
        kl = 0.5 * jnp.sum(jnp.exp(log_var) + mean**2 - 1.0 - log_var, axis=-1)
        return jnp.mean(kl - log_lik)


def train_vae(
    vae: VAE, key: jax.Array, data: jax.Array, steps: int, batch: int, learning_rate: float
):
    """Fit `vae` to data [N, obs_size] by `steps` Adam minibatch steps; (params, loss curve)."""
    k_init, k_loop = jax.random.split(key)
    params = vae.init(k_init)
    optimizer = optax.adam(learning_rate)

    def step(carry, k):
        params, opt_state = carry
        k_idx, k_z = jax.random.split(k)
        x = data[jax.random.randint(k_idx, (batch,), 0, data.shape[0])]
        loss, grads = jax.value_and_grad(vae.loss)(params, x, k_z)
        updates, opt_state = optimizer.update(grads, opt_state, params)
        return (optax.apply_updates(params, updates), opt_state), loss

    (params, _), losses = jax.lax.scan(
        step, (params, optimizer.init(params)), jax.random.split(k_loop, steps)
    )
    return params, losses
