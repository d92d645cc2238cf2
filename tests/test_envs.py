"""Tests of the secli environments: API, stochasticity, walls, reach, Gymnasium parity."""

from __future__ import annotations

import functools
import importlib.util

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from secli.envs import list_envs, make, param_defaults
from secli.envs.four_rooms import FourRoomsPnPState
from secli.envs.mountain_car import MountainCarState
from secli.envs.qr import QRPnPState

# ant needs the optional brax extra (CI installs it); without it, its tests are not collected.
ENV_IDS = [e for e in list_envs() if e != "ant" or importlib.util.find_spec("brax")]
STOCHASTIC = ["four_rooms_nav", "four_rooms_pnp", "qr_nav", "qr_pnp"]
KEY = jax.random.PRNGKey(0)
START = {  # underlying start state of each domain
    "four_rooms_nav": [-6.0, -6.0],
    "four_rooms_pnp": [-6.0, -6.0, -5.0, -6.0],
    "qr_nav": [5.0, 5.0],
    "qr_pnp": [5.0, 5.0, 5.0, 7.0],
    "mountain_car": [-0.5, 0.0],
}


@functools.cache
def _env(env_id: str):
    return make(env_id)


@functools.cache
def _vstep(env_id: str):
    """jit(vmap(step)) of the default environment, compiled once per env id and batch shape."""
    return jax.jit(jax.vmap(_env(env_id).step))


@functools.partial(jax.jit, static_argnums=0)
def _rollout(env, state, actions, key):
    """Step `env` through actions [T, A]: (obs [T, O], underlying [T, U]) after each step."""

    def body(s, xs):
        obs, s, *_ = env.step(xs[0], s, xs[1])
        return s, (obs, env.underlying(s))

    return jax.lax.scan(body, state, (jax.random.split(key, len(actions)), actions))[1]


def _batch(state, n: int):
    return jax.tree.map(lambda x: jnp.broadcast_to(x, (n, *x.shape)), state)


def _avals(tree):
    return jax.tree.map(lambda x: (x.shape, x.dtype, x.weak_type), tree)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_metadata(env_id: str) -> None:
    env = _env(env_id)
    defaults = param_defaults(env_id)
    assert env.id == env_id and "horizon" in defaults and isinstance(env.discrete_actions, bool)
    assert env.stochastic and env.description
    for name, rule in env.param_rules.items():
        assert name in defaults and rule and set(rule) <= {"gt", "ge", "lt", "le", "choices"}
        value = defaults[name]
        if "choices" in rule:
            assert value in rule["choices"]
            continue
        assert value > rule.get("gt", -np.inf) and value >= rule.get("ge", -np.inf)
        assert value < rule.get("lt", np.inf) and value <= rule.get("le", np.inf)
    assert make(env_id, horizon=7).horizon == 7
    with pytest.raises(TypeError):
        make(env_id, no_such_parameter=1)


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.slow
def test_shapes_dtypes_and_stable_types(env_id: str) -> None:
    env = _env(env_id)
    obs, state = env.reset(KEY)
    action = jnp.full(env.action_size, 0.5, jnp.float32)
    out = jax.jit(env.step)(KEY, state, action)
    obs2, state2, reward, done, info = out
    for o in (obs, obs2):
        assert o.shape == (env.observation_size,) and o.dtype == jnp.float32
    for s in (state, state2):
        u = env.underlying(s)
        assert u.shape == (env.underlying_size,) and u.dtype == jnp.float32
    assert reward.dtype == jnp.float32 and float(reward) == 0.0
    assert done.dtype == jnp.bool_ and not bool(done) and info == {}
    # reset and step give identical shapes, dtypes and weak types, so jit never recompiles
    assert _avals(jax.eval_shape(env.step, KEY, state, action)) == _avals(
        jax.eval_shape(env.step, KEY, state2, action)
    )
    assert _avals(jax.eval_shape(env.reset, KEY)[1]) == _avals(out[1])
    assert _avals(out[0]) == _avals(jax.eval_shape(env.reset, KEY)[0])


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.slow
def test_vmap_jit_and_determinism(env_id: str) -> None:
    env, n = _env(env_id), 1024
    obs0, state0 = env.reset(KEY)
    obs1, _ = env.reset(jax.random.PRNGKey(1))
    np.testing.assert_array_equal(obs0, obs1)  # single start state
    if env_id in START:
        np.testing.assert_array_equal(env.underlying(state0), np.float32(START[env_id]))
    keys = jax.random.split(KEY, n)
    actions = jax.random.uniform(KEY, (n, env.action_size), minval=-1.5, maxval=1.5)
    states = _batch(state0, n)
    obs, new_states, reward, done, _ = _vstep(env_id)(keys, states, actions)
    assert obs.shape == (n, env.observation_size) and reward.shape == done.shape == (n,)
    again = _vstep(env_id)(keys, states, actions)
    np.testing.assert_array_equal(obs, again[0])  # same key -> same output
    same_action = jnp.broadcast_to(actions[0], actions.shape)
    obs_by_key = _vstep(env_id)(keys, states, same_action)[0]
    n_distinct = len(np.unique(np.asarray(obs_by_key), axis=0))
    assert n_distinct > 1 if env_id in STOCHASTIC else n_distinct == 1


@pytest.mark.parametrize("env_id", ["four_rooms_nav", "four_rooms_pnp"])
def test_four_rooms_room_is_uniform(env_id: str) -> None:
    env, n = _env(env_id), 4096
    _, state = env.reset(KEY)
    actions = jnp.zeros((n, env.action_size))
    obs = np.asarray(_vstep(env_id)(jax.random.split(KEY, n), _batch(state, n), actions)[0])
    room = (obs[:, 0] > 0) + 2 * (obs[:, 1] > 0)
    if env_id == "four_rooms_pnp":  # object shares the agent's room and keeps its offset
        np.testing.assert_allclose(obs[:, 2:] - obs[:, :2], np.broadcast_to([1.0, 0.0], (n, 2)))
    counts = np.bincount(room, minlength=4)
    chi2 = np.sum((counts - n / 4) ** 2 / (n / 4))
    assert chi2 < 16.27, counts  # 0.999 quantile of chi-square with 3 dof


# (action direction, coordinate index, wall value) for the four walls
WALLS_XY = [((1, 0), 0, 1.0), ((-1, 0), 0, -1.0), ((0, 1), 1, 1.0), ((0, -1), 1, -1.0)]


@pytest.mark.parametrize("env_id", ["four_rooms_nav", "four_rooms_pnp"])
def test_four_rooms_walls(env_id: str) -> None:
    env, steps = _env(env_id), 15
    half = env.default_params.room_half
    _, state = env.reset(KEY)
    for direction, axis, sign in WALLS_XY:
        action = jnp.tile(jnp.array(direction, jnp.float32) * 3.0, env.action_size // 2)
        u = np.asarray(_rollout(env, state, jnp.tile(action, (steps, 1)), KEY)[1])
        offsets = u - np.sign(u) * env.default_params.room_centre  # every |coord| is > 1
        assert np.all(np.abs(offsets) <= half + 1e-6)
        np.testing.assert_allclose(offsets[-1, axis::2], sign * half, atol=1e-6)


def test_four_rooms_pnp_reach() -> None:
    env = _env("four_rooms_pnp")
    centre = jnp.array([-6.0, -6.0])
    # agent offset (0, 0); objects at distance 1.5 and 2 (within) and 2.5 (out of reach);
    # in the last case the agent's own move would bring it within reach: reach is tested before
    objs = jnp.array([[1.5, 0.0], [0.0, 2.0], [2.5, 0.0], [2.5, 0.0]])
    actions = jnp.array([[0, 0, 1, 1], [-1, 0, 1, 0], [0, 0, 1, 1], [1, 0, 1, 1]], jnp.float32)
    states = FourRoomsPnPState(
        jnp.broadcast_to(centre, (4, 2)), jnp.zeros((4, 2)), objs.astype(jnp.float32)
    )
    next_states = jax.jit(jax.vmap(env.step))(jax.random.split(KEY, 4), states, actions)[1]
    moved = np.array([[2.5, 1.0], [1.0, 2.0], [2.5, 0.0], [2.5, 0.0]])
    np.testing.assert_allclose(next_states.obj, moved)
    np.testing.assert_allclose(next_states.agent, actions[:, :2])


@pytest.mark.parametrize("env_id", ["qr_nav", "qr_pnp"])
def test_qr_background_and_agent_pixels(env_id: str) -> None:
    env, steps = _env(env_id), 30
    obs0, state = env.reset(KEY)
    actions = jax.random.uniform(KEY, (steps, env.action_size), minval=-1, maxval=1)
    obs, u = _rollout(env, state, actions, jax.random.PRNGKey(3))
    images = np.asarray(jnp.concatenate([obs0[None], obs])).reshape(-1, 12, 12, 3)
    cells = np.concatenate([np.asarray(env.underlying(state))[None], np.asarray(u)]).astype(int)
    background = np.ones(images.shape[:3], bool)
    for t, (image, cell) in enumerate(zip(images, cells, strict=True)):
        r, c = cell[:2]
        assert np.all(image[r : r + 2, c : c + 2] == 0.0)  # agent exactly black
        background[t, r : r + 2, c : c + 2] = False
        if env_id == "qr_pnp":
            ro, co = cell[2:]
            drawn = image[ro : ro + 2, co : co + 2]
            visible = background[t, ro : ro + 2, co : co + 2]
            assert np.all(drawn[visible] == [1.0, 1.0, 0.0])  # yellow object under the agent
            background[t, ro : ro + 2, co : co + 2] = False
    assert np.all(images[0][background[0]] == 1.0)  # white start background
    for t in range(1, len(images)):
        pixels = images[t][background[t]]
        coloured = pixels[np.any(pixels < 1.0, axis=1)]
        assert len(coloured) > 0 and np.all(coloured >= 0.7)
        assert len(np.unique(coloured, axis=0)) == 1  # one shared colour per step
        both = background[t] & background[t - 1]
        assert np.any(images[t][both] != images[t - 1][both])  # background changes every step


# (action, expected agent (row, col) from the start (5, 5)); dim 0 = column, dim 1 = row
QR_MOVES = [
    ((-0.34, 0.0), (5, 4)),
    ((-0.3, 0.0), (5, 5)),
    ((0.34, 0.0), (5, 6)),
    ((0.0, -0.34), (4, 5)),
    ((0.0, 0.3), (5, 5)),
    ((0.0, 0.34), (6, 5)),
    ((1.0 / 3.0, -1.0 / 3.0), (4, 6)),
    ((5.0, -5.0), (4, 6)),
]


def test_qr_threshold_mapping() -> None:
    env = _env("qr_nav")
    _, state = env.reset(KEY)
    actions = jnp.array([a for a, _ in QR_MOVES], jnp.float32)
    n = len(actions)
    next_states = jax.jit(jax.vmap(env.step))(jax.random.split(KEY, n), _batch(state, n), actions)
    np.testing.assert_array_equal(next_states[1].agent, [cell for _, cell in QR_MOVES])


@pytest.mark.parametrize("env_id", ["qr_nav", "qr_pnp"])
def test_qr_walls(env_id: str) -> None:
    env, steps = _env(env_id), 15
    _, state = env.reset(KEY)
    for (dx, dy), axis, sign in WALLS_XY:
        action = jnp.tile(jnp.array([dx, dy], jnp.float32), env.action_size // 2)
        u = np.asarray(_rollout(env, state, jnp.tile(action, (steps, 1)), KEY)[1])
        assert u.min() >= 0 and u.max() <= 10
        cell_axis = 1 - axis  # (x, y) -> (row, col) index
        np.testing.assert_array_equal(u[-1, cell_axis::2], 10 if sign > 0 else 0)


def test_qr_pnp_reach() -> None:
    env = _env("qr_pnp")
    agents = jnp.array([[5, 5]] * 5, jnp.int32)
    # objects at distance 2, sqrt(2), 2 (within), sqrt(5) and 3 (out of reach)
    objs = jnp.array([[5, 7], [6, 6], [3, 5], [7, 6], [5, 8]], jnp.int32)
    actions = jnp.array([[0, 0, 1, 0], [-1, 0, 0, 1], [0, 0, -1, -1], [0, 0, 1, 1], [1, 0, 1, 0]])
    states = QRPnPState(agents, objs)
    next_states = jax.jit(jax.vmap(env.step))(jax.random.split(KEY, 5), states, actions)[1]
    expected = [[5, 8], [7, 6], [2, 4], [7, 6], [5, 8]]
    np.testing.assert_array_equal(next_states.obj, expected)
    np.testing.assert_array_equal(next_states.agent, [[5, 5], [5, 4], [5, 5], [5, 5], [5, 6]])


def test_mountain_car_walls() -> None:
    env, steps = _env("mountain_car"), 40
    _, state = env.reset(KEY)
    for force in (-3.0, 3.0):  # clipped to ±1
        u = np.asarray(_rollout(env, state, jnp.full((steps, 1), force), KEY)[1])
        assert np.all(u[:, 0] >= -1.2) and np.all(u[:, 0] <= 0.6)
        assert np.all(np.abs(u[:, 1]) <= 0.07)
    # one physics step each: left wall (inelastic), right bound (velocity kept), speed limits
    starts = MountainCarState(
        jnp.array([-1.2, 0.59, -0.5, -0.5]), jnp.array([-0.05, 0.06, 0.07, -0.07])
    )
    actions = jnp.array([[-1.0], [1.0], [1.0], [-1.0]])
    env1 = make("mountain_car", action_repeat=1)
    obs = np.asarray(jax.jit(jax.vmap(env1.step))(jax.random.split(KEY, 4), starts, actions)[0])
    np.testing.assert_array_equal(obs[:2, 0], np.float32([-1.2, 0.6]))
    assert obs[0, 1] == 0.0 and obs[1, 1] > 0.0
    np.testing.assert_array_equal(obs[2:, 1], np.float32([0.07, -0.07]))


def _gym_run(gym_env, start, policy, steps: int):
    """Gymnasium trajectory from `start` (position, velocity): (actions [T, 1], obs [T, 2])."""
    gym_env.state = np.array(start, np.float32)
    actions, observations = [], []
    for _ in range(steps):
        action = np.array([policy(gym_env.state)], np.float32)
        observations.append(gym_env.step(action)[0])
        actions.append(action)
    return np.array(actions), np.array(observations)


def test_mountain_car_gymnasium_parity() -> None:
    gym = pytest.importorskip("gymnasium")
    gym_env = gym.make("MountainCarContinuous-v0").unwrapped
    gym_env.reset(seed=0)
    rng = np.random.default_rng(0)
    runs = [  # (start, policy); 4 x 300 steps
        ((-0.5, 0.0), lambda s: rng.uniform(-1.5, 1.5)),
        ((-1.15, -0.05), lambda s: -1.0),
        ((-1.1, -0.06), lambda s: rng.uniform(-1.5, 0.5)),
        ((-0.5, 0.0), lambda s: 1.0 if s[1] >= 0 else -1.0),  # energy pumping: reaches the goal
    ]
    steps = 300
    trajectories = [_gym_run(gym_env, start, policy, steps) for start, policy in runs]
    actions = jnp.array(np.stack([a for a, _ in trajectories]))
    expected = np.stack([o for _, o in trajectories])
    assert expected[-1, :, 0].max() >= 0.45  # the last run reaches the goal
    assert np.any(expected[1:3, :, 0] == np.float32(-1.2))  # the wall runs hit the left wall
    env = make("mountain_car", action_repeat=1)
    starts = MountainCarState(*jnp.array([s for s, _ in runs], jnp.float32).T)
    obs = np.asarray(jax.vmap(functools.partial(_rollout, env, key=KEY))(starts, actions)[0])
    assert np.max(np.abs(obs - expected)) <= 1e-5


def _asymmetric_pendulum(monkeypatch):
    """gymnax's Pendulum with an asymmetric torque box [-0.5, 1.5] (inside its own clip of
    ±2), registered with gymnax as `AsymPendulum-v0` for this test."""
    gymnax = pytest.importorskip("gymnax")
    from gymnax.environments import spaces
    from gymnax.environments.classic_control.pendulum import Pendulum

    from secli.envs.gymnax_env import gymnax_class

    class Asym(Pendulum):
        def action_space(self, params=None):
            return spaces.Box(low=-0.5, high=1.5, shape=(1,), dtype=jnp.float32)

    real_make = gymnax.make
    monkeypatch.setattr(gymnax, "registered_envs", [*gymnax.registered_envs, "AsymPendulum-v0"])
    monkeypatch.setattr(
        gymnax,
        "make",
        lambda name, **kw: (
            (Asym(), Asym().default_params) if name == "AsymPendulum-v0" else real_make(name, **kw)
        ),
    )
    return gymnax_class("AsymPendulum-v0")()


def test_gymnax_actions_map_affinely_onto_an_asymmetric_box(monkeypatch) -> None:
    """[-1, 1] -> [low, high] = [-0.5, 1.5]: -1 -> -0.5, 0 -> 0.5, 1 -> 1.5, beyond ±1 clipped.
    Guards a·high (or a·max|bound|) in place of the affine map, which agrees on a symmetric box."""
    env = _asymmetric_pendulum(monkeypatch)
    inner, inner_params = env.gymnax_env, env.gymnax_params
    _, state = env.reset(KEY)
    key = jax.random.PRNGKey(1)
    for action, torque in [(-1.0, -0.5), (0.0, 0.5), (1.0, 1.5), (0.5, 1.0), (-3.0, -0.5)]:
        obs, *_ = env.step(key, state, jnp.array([action]))
        want, *_ = inner.step_env(key, state.env_state, jnp.array([torque]), inner_params)
        np.testing.assert_allclose(obs, want, rtol=1e-6, atol=1e-7, err_msg=str(action))


def test_gymnax_reset_seed_picks_the_start_state() -> None:
    """`reset_seed: 3` starts where gymnax's reset with PRNGKey(3) does (not where seed 0 does),
    whatever key `reset` is given.  Guards an adapter that ignores reset_seed."""
    pytest.importorskip("gymnax")
    env = make("gymnax:Pendulum-v1", reset_seed=3)
    inner, inner_params = env.gymnax_env, env.gymnax_params
    obs, state = env.reset(jax.random.PRNGKey(11), env.default_params)
    want, _ = inner.reset_env(jax.random.PRNGKey(3), inner_params)
    seed_0, _ = inner.reset_env(jax.random.PRNGKey(0), inner_params)
    np.testing.assert_array_equal(obs, want)
    assert float(jnp.abs(want - seed_0).max()) > 1e-3
    np.testing.assert_array_equal(jax.jit(env.reset)(KEY)[0], want)  # params None: defaults


@pytest.mark.parametrize("density", [0.2, 0.8])
def test_qr_density_is_the_fraction_of_coloured_cells(density: float) -> None:
    """`qr_density`: each background cell is coloured with that probability (one colour per
    step, components in [0.7, 1]); the rest are white.  Guards a density that is ignored."""
    env = make("qr_nav", qr_density=density)
    backgrounds = jax.vmap(env.background)(jax.random.split(KEY, 400))  # [400, 12, 12, 3]
    coloured = np.asarray(jnp.any(backgrounds < 1.0, -1))
    assert abs(coloured.mean() - density) < 0.02, coloured.mean()
    colours = np.asarray(backgrounds)[coloured]
    assert colours.min() >= 0.7 and colours.max() <= 1.0
    # one colour per step: every coloured cell of a background equals its first
    first = np.asarray(backgrounds).reshape(400, -1, 3)[
        np.arange(400), coloured.reshape(400, -1).argmax(1)
    ]
    np.testing.assert_array_equal(
        np.where(coloured[..., None], backgrounds, 0.0),
        np.where(coloured[..., None], first[:, None, None], 0.0),
    )


@pytest.mark.parametrize("env_id", ["qr_nav", "qr_pnp"])
def test_a_qr_grid_size_is_a_variant_class_with_static_sizes(env_id) -> None:
    """`size` other than 12 gives a variant class whose `observation_size` and `image_shape`
    are class attributes (never set per instance); the registered class keeps 12's."""
    import copy

    from secli.envs import env_class

    cls, env = env_class(env_id), make(env_id, size=8)
    assert isinstance(env, cls) and type(env) is type(make(env_id, size=8))
    assert (type(env).observation_size, type(env).image_shape) == (192, (8, 8, 3))
    assert not {"observation_size", "image_shape"} & set(vars(env))
    assert (cls.observation_size, cls.image_shape) == (432, (12, 12, 3))
    assert type(make(env_id)) is cls and type(copy.deepcopy(env)) is type(env)
    obs, state = env.reset(jax.random.PRNGKey(0))
    assert obs.shape == (192,) and env.resolve_params(None) is env.default_params
    assert env.reset(jax.random.PRNGKey(0), env.default_params)[0].shape == (192,)
