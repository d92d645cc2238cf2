"""Keypoint networks: the soft-argmax, the painted-layer shortcut and the perturbed candidates."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from secli.algos.skillset_empowerment import SkillsetEmpowerment
from secli.config import load_pipeline
from secli.core import posterior as post
from secli.core.evaluate import (
    NO_INFORMATION_PER_DIM,
    EvalSettings,
    evaluate,
    held_out_mi,
    posterior_image,
)
from secli.core.layered import LayeredCandidates
from secli.core.nets import (
    image_stats,
    keypoint_spec,
    painted_keypoints,
    sprite_pixels,
)
from secli.core.skillset import Skillset, sample_noise
from secli.envs import make
from secli.envs.base import paint


def test_soft_argmax_finds_a_dark_square_at_its_cell() -> None:
    """One black 2x2 square on white: a map that scores darkness peaks on it."""
    spec = keypoint_spec((12, 12, 3), 1, 0, (4,), 1, "tanh", sharpness=10.0)
    conv = jnp.full(3, -3.0)  # logit -90 on white, 0 on black
    for row, col in [(0, 0), (3, 8), (10, 10), (5, 1)]:
        image = jnp.ones((12, 12, 3)).at[row : row + 2, col : col + 2].set(0.0)
        got = spec.keypoints(conv, image.reshape(-1))
        centre = np.array([row + 0.5, col + 0.5])
        np.testing.assert_allclose(got, -1.0 + 2.0 * centre / 11, atol=1e-5)


@pytest.mark.slow
@pytest.mark.parametrize("env_id", ["qr_nav", "qr_pnp"])
def test_painted_keypoints_equal_the_rendered_image(env_id: str) -> None:
    """The layered shortcut equals the keypoints of the painted observation, overlaps included."""
    env = make(env_id)
    spec = keypoint_spec(env.image_shape, 3, 0, (8,), 2, "tanh", 10.0)
    conv = spec.init(jax.random.PRNGKey(0))[: spec.conv_params]
    fields = len(env.State._fields)

    def both(key):
        k_cell, k_near, k_bg = jax.random.split(key, 3)
        cells = jax.random.randint(k_cell, (fields, 2), 0, 11)
        if fields == 2:  # pnp: half the time the object sits under or beside the agent
            near = jnp.clip(cells[1] + jax.random.randint(k_near, (2,), -1, 2), 0, 10)
            cells = cells.at[0].set(jnp.where(key[0] % 2 == 0, near, cells[0]))
        sprites = env.sprites(env.State(*cells[::-1]) if fields == 2 else env.State(cells[0]))
        background = env.background(k_bg)
        rendered = spec.keypoints(conv, paint(background, sprites, env.sprite_shape))
        stats = image_stats(spec, conv, background)
        rows, cols = sprite_pixels(sprites.cells, env.sprite_shape)
        painted = painted_keypoints(
            spec,
            conv,
            stats,
            stats.logits[rows, cols],
            sprites.cells,
            sprites.colours,
            env.sprite_shape,
        )
        return rendered, painted

    rendered, painted = jax.vmap(both)(jax.random.split(jax.random.PRNGKey(1), 256))
    np.testing.assert_allclose(painted, rendered, atol=2e-5)


def test_env_step_is_the_painted_layers() -> None:
    """QR's observation is exactly its background with its sprites painted on it."""
    env = make("qr_pnp")
    _, state = env.reset(jax.random.PRNGKey(0))
    key, action = jax.random.PRNGKey(3), jnp.array([1.0, 0.0, 1.0, 0.0])
    obs, state2, *_ = env.step(key, state, action)
    for a, b in zip(env.transition(key, state, action), state2, strict=True):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(
        obs, paint(env.background(key), env.sprites(state2), env.sprite_shape)
    )


def _keypoint_algo(smoke_pipeline, env_id: str, *overrides: str) -> SkillsetEmpowerment:
    keypoint = ["method.net=keypoint", "method.policy_hidden=[6]", "method.posterior_hidden=[5]"]
    cfg = load_pipeline(
        smoke_pipeline,
        [f"env.id={env_id}", "method.skill_dim=2", "method.batch=8", *keypoint, *overrides],
    )
    env = cfg.env.make()
    return SkillsetEmpowerment(env, env.default_params, cfg.run_method)


def _noise(algo: SkillsetEmpowerment):
    hp = algo.hp
    return sample_noise(
        jax.random.PRNGKey(1), hp.batch, hp.skill_dim, algo.horizon, algo.env.action_size
    )


@pytest.mark.parametrize("env_id", ["qr_nav", "qr_pnp"])
@pytest.mark.slow
def test_layered_candidates_equal_rendered_candidates(smoke_pipeline, env_id: str) -> None:
    """`LayeredCandidates.features`' contract: every candidate's posterior features,
    convolution weights included, from the painted layers equal those of its rendered rollouts."""
    algo = _keypoint_algo(smoke_pipeline, env_id)
    assert algo.layered
    state = jax.jit(algo.init)(jax.random.PRNGKey(0))
    phi, pi = algo.greedy(state)
    noise = _noise(algo)
    z = jnp.exp(phi) * noise.u
    coords = jnp.arange(algo.num_params)
    index, delta = algo._candidates(coords)
    trunk, trunk_params, _ = post.split_head(algo.post_spec, state.psi)
    hp = algo.hp
    candidates = LayeredCandidates(
        algo.env, algo.env_params, algo.policy_spec, hp.sigma0, hp.perturb_std
    )

    def from_layers(pi, index, delta, z, noise, trunk_params):
        return candidates.features(pi, index, delta, z, noise, trunk, trunk_params)

    layered = jax.jit(from_layers)(pi, index, delta, z, noise, trunk_params)
    obs = jax.jit(algo._candidate_rollouts)(pi, state.norm, coords, z, noise)
    rendered = post.features(trunk, trunk_params, state.norm(obs))
    assert layered.shape == (2 * algo.num_params, 8, 5)
    np.testing.assert_allclose(layered, rendered, atol=1e-4)
    # The candidates differ: the perturbed convolution and head weights move some skills.
    assert float(jnp.abs(layered[: algo.num_params] - layered[algo.num_params :]).max()) > 1e-3


@pytest.mark.slow
def test_image_posterior_reads_a_skill_written_into_an_image() -> None:
    """Known answer on images: a black square whose cell encodes z, on a fresh QR background
    each sample.  An MLP posterior on the cell reads within 0.1 nats of the analytic value, and
    the keypoint posterior on the image within 0.15 nats of it."""
    env = make("qr_nav")
    n = 8192
    k_u, k_bg, k_fit = jax.random.split(jax.random.PRNGKey(0), 3)
    u = jax.random.uniform(k_u, (n, 2), minval=-1.0, maxval=1.0)
    cells = jnp.clip(jnp.floor((u + 1.0) / 2.0 * 11), 0, 10).astype(jnp.int32)  # 11 x 11 cells

    def image(key, cell):
        return paint(env.background(key), env.sprites(env.State(cell)), env.sprite_shape)

    images = jax.vmap(image)(jax.random.split(k_bg, n), cells)
    settings = EvalSettings(samples=n, repeats=1)
    on_cells = float(held_out_mi(k_fit, cells.astype(jnp.float32), u, settings))
    keypoint = settings._replace(image=posterior_image(env))
    on_images = float(held_out_mi(k_fit, images, u, keypoint))
    # 121 equally likely cells, u uniform within its cell: I = log 121, less the diagonal
    # Gaussian's loss on a uniform, ½·log(2πe/12) per dimension: 2·log 11 − 0.353 = 4.443.
    want = 2 * np.log(11.0) + 2 * NO_INFORMATION_PER_DIM
    print(f"cells {on_cells:.3f}, images {on_images:.3f}, analytic {want:.3f} nats")
    assert abs(on_cells - want) < 0.1, (on_cells, want)
    assert abs(on_images - on_cells) < 0.15, (on_images, on_cells)


@pytest.mark.slow
def test_qr_nav_smoke_training_raises_mi_with_keypoint_networks() -> None:
    """The shipped qr_nav design (keypoint policy and posteriors) learns within seconds."""
    cfg = load_pipeline("pipelines/qr_nav.yaml", ["method.warm_start_samples=1024"])
    env = cfg.env.make()
    algo = SkillsetEmpowerment(env, env.default_params, cfg.run_method)
    settings = EvalSettings(
        samples=2048, repeats=1, max_steps=2000, eval_every=200, image=posterior_image(env)
    )

    def score(state):
        phi, pi = algo.greedy(state)
        policy = lambda o, z: algo.policy_mean(pi, state.norm, o, z[None])  # noqa: E731
        skillset = Skillset(env, env.default_params, policy, phi, 0.1, 4)
        result = evaluate(jax.random.PRNGKey(7), skillset, settings)
        return result.mi_nats, result.mi_underlying_nats

    state = jax.jit(algo.init)(jax.random.PRNGKey(0))
    before, _ = score(state)
    step = jax.jit(algo.update)
    # Measured: 1.05 nats untrained; 2.59 after 40 updates, 3.02 after 60, 3.07 after 150.
    for i in range(60):
        state, _ = step(state, jax.random.PRNGKey(i))
    after, after_underlying = score(state)
    print(f"untrained {before:.2f} nats -> trained {after:.2f} (underlying {after_underlying:.2f})")
    assert after > before + 1.0
    assert abs(after - after_underlying) < 0.3  # the image posterior misses little
