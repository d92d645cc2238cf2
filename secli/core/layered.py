"""Keypoint features of perturbed-policy candidates from an environment's layers, not its images.

Candidate skillsets that share each step's key share its background (`secli.envs.base`: an image
environment may declare its observation as a background painted with sprites), so a keypoint
network's soft-argmax sums over a background are computed once per step and skill for each
distinct convolution, and each candidate's keypoints are those sums corrected at its sprites'
pixels (`secli.core.nets.painted_keypoints`).  No candidate's image is rendered.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import jax.numpy as jnp

from secli.core import posterior as post
from secli.core.nets import (
    KeypointSpec,
    apply_perturbed,
    image_stats,
    painted_keypoints,
    sprite_pixels,
)
from secli.core.skillset import RolloutNoise


@dataclasses.dataclass(frozen=True)
class LayeredCandidates:
    """The candidates of one keypoint policy on an environment that declares its layers: what is
    fixed for a run (static; `features` takes the arrays).

    `policy` is the keypoint policy's spec, `sigma0` the action noise std, `perturb_std` the
    size of a candidate's move of one coordinate.
    """

    env: Any
    env_params: Any
    policy: KeypointSpec
    sigma0: float
    perturb_std: float

    def features(
        self,
        pi: jax.Array,
        index: jax.Array,
        delta: jax.Array,
        z: jax.Array,
        noise: RolloutNoise,
        trunk: KeypointSpec,
        trunk_params: jax.Array,
    ) -> jax.Array:
        """A keypoint posterior trunk's last hidden features [C, B, hidden] at the s_n of C
        candidates.

        Candidate c is the policy `pi` [|π|] with coordinate index[c] moved by delta[c],
        ±perturb_std (int32 [C], float32 [C]); each rolls out the B skills z [B, d] from the
        start state with the common random numbers `noise`; `trunk`, `trunk_params` are the
        posterior's trunk (`secli.core.posterior.split_head`).

        Contract: equal, up to float rounding, to the rendered path
        `secli.core.posterior.features(trunk, trunk_params, obs_n)`, obs_n [C, B, obs] being the
        candidates' rendered s_n (`secli.core.skillset.rollout` with
        `secli.core.nets.apply_perturbed`; a keypoint network reads the image unnormalised);
        tests/test_nets.py checks it.  The policy's head runs on the shared weights with a
        rank-one correction; the convolutions are the greedy one and the 2·|conv| that perturb
        one of its weights.
        """
        env, env_params = self.env, self.env_params
        backgrounds = jax.vmap(jax.vmap(lambda k: env.background(k, env_params)))(noise.env_keys)
        state_n = self._final_states(pi, index, delta, z, noise, backgrounds)
        # The posterior's features of every candidate's s_n, on the last step's background.
        conv_q = trunk_params[: trunk.conv_params]
        stats_q = image_stats(trunk, conv_q, backgrounds[-1])  # [B, ...]
        keypoints_q = jax.vmap(jax.vmap(self._painted, (None, None, 0, 0)), (None, None, None, 0))(
            trunk, conv_q, stats_q, state_n
        )
        return post.features(trunk.head, trunk_params[trunk.conv_params :], keypoints_q)

    def _painted(self, net: KeypointSpec, conv, stats_b, state) -> jax.Array:
        """One skill's keypoints [2K] under `net`'s convolution `conv`, from its state and the
        `ImageStats` of its step's background."""
        sprites = self.env.sprites(state, self.env_params)
        rows, cols = sprite_pixels(sprites.cells, self.env.sprite_shape)
        under = stats_b.logits[rows, cols]  # [S, h, w, K]
        return painted_keypoints(
            net, conv, stats_b, under, sprites.cells, sprites.colours, self.env.sprite_shape
        )

    def _final_states(self, pi, index, delta, z, noise, backgrounds) -> Any:
        """The env states [C, B] after the n steps of every candidate's skills (`features`'
        arguments; backgrounds [n, B, H, W, C] of every step)."""
        env, env_params, policy, painted = self.env, self.env_params, self.policy, self._painted
        conv_size = policy.conv_params
        eye = self.perturb_std * jnp.eye(conv_size)
        convs = jnp.concatenate([pi[None, :conv_size], pi[:conv_size] + eye, pi[:conv_size] - eye])
        variant = jnp.where(index < conv_size, 1 + index + conv_size * (delta < 0), 0)  # [C]
        # The policy reads the observations after steps 1 .. n-1 (not s_n): [V, n-1, B, ...].
        stats = jax.vmap(lambda w: image_stats(policy, w, backgrounds[:-1]))(convs)
        obs0, state0 = env.reset(jax.random.PRNGKey(0), env_params)
        count, batch = index.shape[0], noise.u.shape[0]

        def policy_keypoints(stats_t, state):  # stats_t [V, B, ...], state [C, B] -> [C, B, 2K]
            def one(v, state_c):
                stats_v = jax.tree.map(lambda a: a[v], stats_t)
                return jax.vmap(painted, (None, None, 0, 0))(policy, convs[v], stats_v, state_c)

            return jax.vmap(one)(variant, state)

        head_index = jnp.maximum(index - conv_size, 0)
        head_delta = jnp.where(index >= conv_size, delta, 0.0)
        zc = jnp.broadcast_to(z, (count,) + z.shape)
        transition = jax.vmap(jax.vmap(env.transition, (0, 0, 0, None)), (None, 0, 0, None))

        def act(keypoints, state, keys, eps):  # one primitive step of every candidate's skills
            x = jnp.concatenate([keypoints, zc], -1)
            mean = apply_perturbed(policy.head, pi[conv_size:], head_index, head_delta, x)
            return transition(keys, state, mean + self.sigma0 * eps, env_params)

        def body(carry, xs):
            keypoints, state = carry
            keys, eps, stats_t = xs
            state = act(keypoints, state, keys, eps)
            return (policy_keypoints(stats_t, state), state), None

        start = jax.vmap(lambda w: policy.keypoints(w, obs0))(convs)[variant]  # [C, 2K]
        carry = (
            jnp.broadcast_to(start[:, None], (count, batch, start.shape[-1])),
            jax.tree.map(lambda a: jnp.broadcast_to(a, (count, batch) + a.shape), state0),
        )
        keys, eps = noise.env_keys, noise.action_eps
        steps = (keys[:-1], eps[:-1], jax.tree.map(lambda a: a.swapaxes(0, 1), stats))
        (keypoints, state), _ = jax.lax.scan(body, carry, steps)
        return act(keypoints, state, keys[-1], eps[-1])
