"""The sparse downstream tasks (`secli.core.tasks`): visit_offsets and place_object_sparse."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from secli.core.hier import flat_agent_env, skill_agent_env
from secli.core.tasks import TASKS, VISITS
from secli.envs import make
from secli.envs.four_rooms import FourRoomsNavState, FourRoomsPnPState
from secli.envs.qr import QRPnPState

VISIT = TASKS["four_rooms_nav:visit_offsets"]
PLACE = TASKS["four_rooms_pnp:place_object_sparse"]
CELL = TASKS["qr_pnp:place_object_cell"]
G1, G2, G3 = (2.0, 1.0), (-2.0, 3.0), (1.0, -1.0)


def _goal(done: int = 0) -> jax.Array:
    return jnp.array([*G1, *G2, *G3, done], jnp.float32)


def _nav(offset, centre=(6.0, -6.0)) -> FourRoomsNavState:
    return FourRoomsNavState(jnp.array(centre, jnp.float32), jnp.array(offset, jnp.float32))


def _visit(offset, done: int, centre=(6.0, -6.0)):
    p = make("four_rooms_nav").default_params
    reward, success, goal = VISIT.skill_end_reward(_nav(offset, centre), _goal(done), p)
    return float(reward), bool(success), int(goal[-1])


def test_visit_offsets_rewards_only_the_current_goal_in_order() -> None:
    assert _visit(G1, 0) == (1.0, False, 1)  # the first goal: +1, on to the second
    assert _visit((2.3, 1.3), 0, centre=(-6.0, 6.0)) == (1.0, False, 1)  # within 0.5, any room
    assert _visit(G2, 0) == (0.0, False, 0)  # the second before the first: nothing
    assert _visit(G3, 1) == (0.0, False, 1)  # the third before the second: nothing
    assert _visit(G2, 1) == (1.0, False, 2)
    assert _visit(G3, 2) == (1.0, True, 3)  # the last: success
    assert _visit((2.0, 1.51), 0) == (0.0, False, 0)  # sparse: 0.51 away gives nothing
    assert _visit((0.0, 0.0), 0) == (0.0, False, 0)


def test_visit_offsets_goals_and_observation() -> None:
    p = make("four_rooms_nav").default_params
    goals = jax.vmap(VISIT.sample_goal, (0, None))(jax.random.split(jax.random.PRNGKey(0), 500), p)
    assert goals.shape == (500, VISIT.goal_size) == (500, 2 * VISITS + 1)
    assert float(jnp.abs(goals[:, :-1]).max()) <= 5.0 and float(jnp.abs(goals[:, -1]).max()) == 0
    assert float(jnp.std(goals[:, 0] - goals[:, 2])) > 2.0  # the offsets are drawn independently
    for done, current in ((0, G1), (1, G2), (2, G3), (3, G3)):
        observed = VISIT.observe_goal(_goal(done), p)
        np.testing.assert_allclose(observed, [*np.array(current) / 5.0, done / VISITS], rtol=1e-6)
    assert VISIT.observed_size == 3 and VISIT.skills_per_episode == 8


def test_place_object_sparse_rewards_the_object_only_at_the_goal() -> None:
    p = make("four_rooms_pnp").default_params
    centre, goal = jnp.array([-6.0, -6.0]), jnp.array([3.0, -2.0])

    def outcome(agent, obj):
        state = FourRoomsPnPState(centre, jnp.array(agent), jnp.array(obj))
        reward, success, after = PLACE.skill_end_reward(state, goal, p)
        np.testing.assert_array_equal(after, goal)
        return float(reward), bool(success)

    assert outcome([0.0, 0.0], [3.2, -2.3]) == (1.0, True)
    assert outcome([3.0, -2.0], [0.0, 0.0]) == (0.0, False)  # the agent there is not enough
    assert outcome([0.0, 0.0], [3.0, -1.4]) == (0.0, False)  # sparse: no credit for near
    assert PLACE.step_reward(jnp.ones(4), FourRoomsPnPState(centre, goal, goal), goal, p)[0] == 0


def test_place_object_cell_rewards_the_object_on_the_goal_cell_only() -> None:
    p = make("qr_pnp").default_params
    goal = jnp.array([2.0, 9.0])

    def outcome(agent, obj):
        state = QRPnPState(jnp.array(agent, jnp.int32), jnp.array(obj, jnp.int32))
        reward, success, _ = CELL.skill_end_reward(state, goal, p)
        return float(reward), bool(success)

    assert outcome([5, 5], [2, 9]) == (1.0, True)
    assert outcome([2, 9], [5, 7]) == (0.0, False)  # the agent on the cell is not enough
    assert outcome([5, 5], [2, 8]) == (0.0, False)  # sparse: one cell off gives nothing
    cells = jax.vmap(CELL.sample_goal, (0, None))(jax.random.split(jax.random.PRNGKey(0), 2000), p)
    assert float(cells.min()) == 0.0 and float(cells.max()) == p.size - 2  # the whole grid
    assert CELL.skills_per_episode == 4


# The hierarchical agent with a skill that walks (clipped to ±1 per step) to the in-room offset
# z = e^φ·tanh(a) = 5·tanh(a): a = artanh(target / 5) picks the skill that ends at `target`.
PHI = jnp.float32(math.log(5.0))


def _walk(obs: jax.Array, z: jax.Array) -> jax.Array:
    offset = obs - jnp.where(obs >= 0, 6.0, -6.0)
    return jnp.clip(z - offset, -1.0, 1.0)


def _hier_episode(targets) -> tuple[list[float], list[bool], bool]:
    env = make("four_rooms_nav")
    p = env.default_params
    hier = skill_agent_env(env, p, VISIT, lambda o: o, _walk, PHI, 2, 0.0, 8)
    _, st = hier.reset(jax.random.PRNGKey(0))
    st = st._replace(goal=_goal())
    rewards, dones = [], []
    step = jax.jit(hier.step)
    for k, target in enumerate(targets):
        action = jnp.arctanh(jnp.array(target, jnp.float32) / 5.0)
        _, st, reward, done, success = step(jax.random.PRNGKey(k), st, action)
        rewards.append(float(reward))
        dones.append(bool(done))
    return rewards, dones, bool(success)


@pytest.mark.slow
def test_the_hierarchical_agent_visits_in_order() -> None:
    rewards, dones, success = _hier_episode([G1, G2, G3])
    assert rewards == pytest.approx([1.0, 1.0, 1.0]) and dones == [False, False, True] and success
    rewards, dones, success = _hier_episode([G2, G1, G3, (4.0, 4.0)])  # 2 first, then 3 early
    assert rewards == pytest.approx([0.0, 1.0, 0.0, 0.0]) and not any(dones) and not success


@pytest.mark.slow
def test_the_flat_agent_is_scored_at_skill_ends_only() -> None:
    """Passing through the first goal mid-skill gives nothing; standing on it at the skill's
    end (every n = 5 primitive steps) gives its +1 and shows the second goal."""
    env = make("four_rooms_nav")
    p = env.default_params
    flat = flat_agent_env(env, p, VISIT, lambda o: o, 0.0, 8)
    step = jax.jit(flat.step)
    _, st = flat.reset(jax.random.PRNGKey(0))
    st = st._replace(goal=_goal())
    moves = [(1, 1), (1, 0), (1, 0), (0, 0), (0, 0)]  # on G1 after 2 steps, past it at the end
    moves += [(-1, 0), (0, 0), (0, 0), (0, 0), (0, 0)]  # back on G1 at the second skill end
    rewards, observed = [], []
    for k, move in enumerate(moves):
        obs, st, reward, done, _ = step(jax.random.PRNGKey(k), st, jnp.array(move, jnp.float32))
        rewards.append(float(reward))
        observed.append(np.asarray(obs[2:5]))
    assert rewards == [0.0] * 9 + [1.0]
    np.testing.assert_allclose(observed[8], [*np.array(G1) / 5, 0.0], rtol=1e-6)
    np.testing.assert_allclose(observed[9], [*np.array(G2) / 5, 1 / 3], rtol=1e-6)
    assert not bool(done)
