"""Stochastic Four Rooms: navigation (`four_rooms_nav`) and pick-and-place (`four_rooms_pnp`).

Paper §4.1 and appendix D.1-2.  Choices the paper leaves open (all are `Params` fields):

- Layout: four square rooms on a 2x2 grid with centres (±room_centre, ±room_centre) = (±6, ±6).
  Room index order: 0 = (-, -), 1 = (+, -), 2 = (-, +), 3 = (+, +) (sign of x, sign of y).
- Room size: the in-room offset of every body lies in [-room_half, room_half]^2 = [-5, 5]^2, so
  room interiors span 1 <= |x|, |y| <= 11 and a wall gap of width 2 * (room_centre - room_half) = 2
  separates neighbouring rooms.  Offsets are clipped to the walls (no wall penalty).
- Moves: the clipped action (in [-1, 1] per dim) times `step_size` = 1 is added to the offset.
- Stochasticity: after EVERY step the bodies keep their offsets and are moved to a room drawn
  uniformly from all four (the current one included); agent and object share the room.
- Start: room `start_room` = 0, agent offset (0, 0); pick-and-place object offset
  `object_start` = (1, 0), within reach so a skill can carry it from the first step.
- Reach (pick-and-place): the object moves by action dims 2-3 only if the Euclidean distance
  between agent and object offsets, measured BEFORE the move, is <= `reach` = 2 units.
- Skill length: `horizon` n = 5 primitive steps (paper).

Observation = underlying state = global positions (room centre + offset): (x, y) for navigation,
(x_agent, y_agent, x_object, y_object) for pick-and-place.  Reward 0, never done.

Goals (`goal_space`): an in-room offset g ~ U[-room_half, room_half]^2 (each is reachable in n = 5
steps of step_size 1 from the start offset (0, 0)) of the agent (navigation) or of the object
(pick-and-place), reached within `OFFSET_TOLERANCE` = 0.5 units (Euclidean), in whichever room the
last step drew.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any, ClassVar, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from secli.envs.base import Body, Env, GoalSpace, PlotLayout, euclidean

OFFSET_TOLERANCE = 0.5  # units: a goal offset is reached within this Euclidean distance


class FourRoomsNavState(NamedTuple):
    centre: jax.Array  # float32 [2]: centre (x, y) of the current room
    agent: jax.Array  # float32 [2]: agent offset from the room centre


class FourRoomsPnPState(NamedTuple):
    centre: jax.Array  # float32 [2]: centre (x, y) of the current room
    agent: jax.Array  # float32 [2]: agent offset from the room centre
    obj: jax.Array  # float32 [2]: object offset from the room centre


def _room_centre(room: jax.Array, room_centre: float) -> jax.Array:
    """Centre of room index `room` (int []; 0 = (-,-), 1 = (+,-), 2 = (-,+), 3 = (+,+)): f32 [2]."""
    signs = jnp.stack([room % 2, room // 2]).astype(jnp.float32) * 2.0 - 1.0
    return signs * room_centre


def _random_centre(key: jax.Array, room_centre: float) -> jax.Array:
    """Centre of a uniformly random room: float32 [2]."""
    return _room_centre(jax.random.randint(key, (), 0, 4), room_centre)


def _move(offset: jax.Array, delta: jax.Array, step_size: float, room_half: float) -> jax.Array:
    """Offset [2] moved by clipped action `delta` [2] * step_size, clipped to the walls."""
    return jnp.clip(offset + delta * step_size, -room_half, room_half)


def _clip_action(action: jax.Array) -> jax.Array:
    return jnp.clip(jnp.asarray(action, jnp.float32), -1.0, 1.0)


def _offset_goal(key: jax.Array, p: Any) -> jax.Array:
    """A goal in-room offset, uniform on [-room_half, room_half]^2: float32 [2]."""
    return jax.random.uniform(key, (2,), jnp.float32, -p.room_half, p.room_half)


def _offset(position: jax.Array, p: Any) -> jax.Array:
    """The in-room offset [..., 2] of global positions [..., 2] (a room's sign is its centre's:
    every in-room position lies at least room_centre - room_half > 0 from the axes)."""
    return position - jnp.where(position >= 0, 1.0, -1.0) * p.room_centre


def _centres(p: Any) -> jax.Array:
    """The four room centres [4, 2], in room index order."""
    return jax.vmap(lambda r: _room_centre(r, p.room_centre))(jnp.arange(4))


def _offset_space(position: slice, observations: Any) -> GoalSpace:
    """The goal space of an in-room offset of the body at underlying dims `position`."""
    return GoalSpace(
        size=2,
        sample_goal=_offset_goal,
        goal_of=lambda u, p: _offset(u[..., position], p),
        distance=euclidean,
        tolerance=OFFSET_TOLERANCE,
        units="units (in-room offset, Euclidean)",
        observations=observations,
    )


def _goal_agent(u: jax.Array, p: Any) -> jax.Array:
    """The agent part of a reachable goal: unit skills u [..., 2] -> a position in the room of
    u's signs (u ≥ 0 -> +), uniform over the room when u is uniform on [-1, 1]²."""
    sign = jnp.where(u >= 0, 1.0, -1.0)
    return sign * (p.room_centre - p.room_half) + 2 * p.room_half * u


def _skill_agent(g: jax.Array, p: Any) -> jax.Array:
    """`_goal_agent`'s inverse: the unit skill u [..., 2] of an agent position g [..., 2]."""
    sign = jnp.where(g >= 0, 1.0, -1.0)
    return (g - sign * (p.room_centre - p.room_half)) / (2 * p.room_half)


def _rooms_layout(params: Any, bodies: tuple[Body, ...]) -> PlotLayout:
    """The four rooms' walls around global (x, y) positions."""
    c, h = float(params.room_centre), float(params.room_half)
    rooms = tuple((sx * c - h, sy * c - h, 2 * h, 2 * h) for sx in (-1, 1) for sy in (-1, 1))
    lim = (-(c + h + 1), c + h + 1)
    return PlotLayout(
        bodies, "x (units, global)", "y (units, global)", lim, lim, rooms, equal_aspect=True
    )


_COMMON_RULES: dict[str, dict] = {
    "horizon": {"ge": 1},
    "room_half": {"gt": 0},
    "room_centre": {"gt": 0},
    "step_size": {"gt": 0},
    "start_room": {"ge": 0, "le": 3},
}


class FourRoomsNav(Env):
    """A 2-D point agent in four rooms, teleported to a random room after every step."""

    id = "four_rooms_nav"
    observation_size = 2
    action_size = 2
    underlying_size = 2
    discrete_actions = False
    stochastic = "the room the agent is moved to after every step (uniform over the 4 rooms)"
    description = "2-D point navigation in four rooms; skills target in-room (x, y) offsets"

    class Params(NamedTuple):
        horizon: int = 5
        room_half: float = 5.0
        room_centre: float = 6.0
        step_size: float = 1.0
        start_room: int = 0

    param_rules: ClassVar[dict[str, dict]] = _COMMON_RULES

    def reset(
        self, key: jax.Array, params: Params | None = None
    ) -> tuple[jax.Array, FourRoomsNavState]:
        """Single start state (key unused): obs float32 [2] and state."""
        p = self.resolve_params(params)
        state = FourRoomsNavState(
            centre=_room_centre(jnp.int32(p.start_room), p.room_centre),
            agent=jnp.zeros(2, jnp.float32),
        )
        return self.underlying(state), state

    def step(
        self,
        key: jax.Array,
        state: FourRoomsNavState,
        action: jax.Array,
        params: Params | None = None,
    ) -> tuple[jax.Array, FourRoomsNavState, jax.Array, jax.Array, dict]:
        """Move by action float32 [2] (Δx, Δy), then teleport to a random room."""
        p = self.resolve_params(params)
        a = _clip_action(action)
        state = FourRoomsNavState(
            centre=_random_centre(key, p.room_centre),
            agent=_move(state.agent, a, p.step_size, p.room_half),
        )
        return self.underlying(state), state, jnp.float32(0.0), jnp.bool_(False), {}

    def underlying(self, state: FourRoomsNavState) -> jax.Array:
        """Global agent position (x, y): float32 [2]."""
        return state.centre + state.agent

    def plot_layout(self, params: Params) -> PlotLayout:
        """The agent in the four rooms."""
        return _rooms_layout(params, (Body("agent", (0, 1)),))

    def goal_space(self) -> GoalSpace:
        """The agent's in-room offset; its observations: the agent there in each of the 4
        rooms (the last step's room is uniform over them)."""
        return _offset_space(slice(0, 2), lambda key, g, p: _centres(p) + g)

    def reachable_goal(self, u: jax.Array, params: Params) -> jax.Array:
        """The reachable state g [..., 2] of unit skills u [..., 2] (GCRL's goals, appendix F):
        a one-to-one map onto the union of the rooms, uniform when u is."""
        return _goal_agent(u, params)

    def reachable_skill(self, g: jax.Array, params: Params) -> jax.Array:
        """The unit skill u [..., 2] of reachable states g [..., 2]: `reachable_goal`'s inverse."""
        return _skill_agent(g, params)

    def log_goal_density(self, params: Params) -> float:
        """log p(g) of the uniform reachable-goal distribution (the map's log-Jacobian
        subtracted from the unit cube's log density)."""
        return float(-2 * np.log(2.0) - 2 * np.log(2 * params.room_half))


class FourRoomsPnP(Env):
    """Four rooms with a 2-D object the agent can push while within reach."""

    id = "four_rooms_pnp"
    observation_size = 4
    action_size = 4
    underlying_size = 4
    discrete_actions = False
    stochastic = "the room agent and object share after every step (uniform over the 4 rooms)"
    description = "four rooms pick-and-place; skills target in-room agent and object offsets"

    class Params(NamedTuple):
        horizon: int = 5
        room_half: float = 5.0
        room_centre: float = 6.0
        step_size: float = 1.0
        start_room: int = 0
        object_start: tuple[float, float] = (1.0, 0.0)
        reach: float = 2.0

    param_rules: ClassVar[dict[str, dict]] = {**_COMMON_RULES, "reach": {"ge": 0}}

    @classmethod
    def param_problems(cls, params: Mapping[str, Any]) -> Iterator[tuple[str, str]]:
        """The object's start offset must lie inside the room."""
        half = params["room_half"]
        if not all(abs(c) <= half for c in params["object_start"]):
            yield (
                "object_start",
                f"offsets must lie in [-room_half, room_half] = [{-half}, {half}],"
                f" got {list(params['object_start'])}",
            )

    def reset(
        self, key: jax.Array, params: Params | None = None
    ) -> tuple[jax.Array, FourRoomsPnPState]:
        """Single start state (key unused): obs float32 [4] and state."""
        p = self.resolve_params(params)
        state = FourRoomsPnPState(
            centre=_room_centre(jnp.int32(p.start_room), p.room_centre),
            agent=jnp.zeros(2, jnp.float32),
            obj=jnp.asarray(p.object_start, jnp.float32),
        )
        return self.underlying(state), state

    def step(
        self,
        key: jax.Array,
        state: FourRoomsPnPState,
        action: jax.Array,
        params: Params | None = None,
    ) -> tuple[jax.Array, FourRoomsPnPState, jax.Array, jax.Array, dict]:
        """Action float32 [4]: agent (Δx, Δy), object (Δx, Δy); then a random shared room."""
        p = self.resolve_params(params)
        a = _clip_action(action)
        near = jnp.sum((state.agent - state.obj) ** 2) <= p.reach**2
        obj = jnp.where(near, _move(state.obj, a[2:], p.step_size, p.room_half), state.obj)
        state = FourRoomsPnPState(
            centre=_random_centre(key, p.room_centre),
            agent=_move(state.agent, a[:2], p.step_size, p.room_half),
            obj=obj,
        )
        return self.underlying(state), state, jnp.float32(0.0), jnp.bool_(False), {}

    def underlying(self, state: FourRoomsPnPState) -> jax.Array:
        """Global positions (x_agent, y_agent, x_object, y_object): float32 [4]."""
        return jnp.concatenate([state.centre + state.agent, state.centre + state.obj])

    def plot_layout(self, params: Params) -> PlotLayout:
        """Agent (circles) and object (triangles) in the four rooms."""
        return _rooms_layout(params, (Body("agent", (0, 1)), Body("object", (2, 3), "^")))

    def goal_space(self) -> GoalSpace:
        """The object's in-room offset; its observations: in each of the 4 rooms, the object
        there with the agent on it (the goal leaves the agent free; carrying the object there
        needs the agent within reach of it)."""

        def observations(key: jax.Array, g: jax.Array, p: Any) -> jax.Array:
            at = _centres(p) + g
            return jnp.concatenate([at, at], axis=-1)

        return _offset_space(slice(2, 4), observations)

    def reachable_goal(self, u: jax.Array, params: Params) -> jax.Array:
        """The reachable state g [..., 4] of unit skills u [..., 4]: the agent as in
        `FourRoomsNav.reachable_goal`, the object at sign·room_centre + room_half·u in the
        agent's room (they share one)."""
        sign = jnp.where(u[..., :2] >= 0, 1.0, -1.0)
        obj = sign * params.room_centre + params.room_half * u[..., 2:]
        return jnp.concatenate([_goal_agent(u[..., :2], params), obj], axis=-1)

    def reachable_skill(self, g: jax.Array, params: Params) -> jax.Array:
        """The unit skill u [..., 4] of reachable states g [..., 4]: `reachable_goal`'s inverse."""
        sign = jnp.where(g[..., :2] >= 0, 1.0, -1.0)
        obj = (g[..., 2:] - sign * params.room_centre) / params.room_half
        return jnp.concatenate([_skill_agent(g[..., :2], params), obj], axis=-1)

    def log_goal_density(self, params: Params) -> float:
        """log p(g) of the uniform reachable-goal distribution."""
        h = params.room_half
        return float(-4 * np.log(2.0) - (2 * np.log(2 * h) + 2 * np.log(h)))
