"""RGB QR Code: navigation (`qr_nav`) and pick-and-place (`qr_pnp`) on a random-image grid.

Paper §4.1 and appendix D.3-4.  Choices the paper leaves open (all are `Params` fields):

- Grid: `size` x `size` = 12 x 12 cells, one pixel per cell.  Observation: the RGB image
  flattened row-major over [row, col, channel] into 3 * size^2 = 432 float32 values in [0, 1].
  `size` sets array shapes, so it must be a Python int when `reset`/`step` are traced.
- Bodies are 2x2 squares located by their top-left cell (row, col), each in 0..size-2; the
  underlying state stores these integer cells as float32.  Agent: black (0, 0, 0).  Object
  (pick-and-place): yellow (1, 1, 0).  Draw order: background, object, agent on top (the
  two may overlap).
- Observations are declared in layers (`secli.envs.base`): the background, then the object and
  the agent as 2x2 sprites.
- Background: redrawn every step; each cell is independently coloured with probability
  `qr_density` = 0.5, all coloured cells share ONE colour whose RGB components are each uniform
  in [0.7, 1]; other cells are white (1, 1, 1).  The start observation has a white background.
- Start: agent top-left cell `agent_start` = (5, 5) (the 2x2 agent covers the grid centre);
  object `object_start` = (5, 7), right next to the agent and within reach.
- Actions: a in [-1, 1] per dim (clipped first) maps to a move of -1 cell if a <= -threshold,
  +1 if a >= threshold, else 0, with `threshold` = 1/3.  Dim 0 moves horizontally (column,
  + = right), dim 1 vertically (row, + = down the image); dims 2-3 move the object the same
  way.  Positions are clipped to 0..size-2.
- Reach (pick-and-place): the object moves only if the Euclidean distance between agent and
  object top-left cells, measured BEFORE the move, is <= `reach` = 2 cells.
- Skill length: `horizon` n = 5 primitive steps (paper).

Reward 0, never done.

Goals (`goal_space`): navigation, the agent's cell, uniform over the grid (from the start cell
(5, 5) every cell is within n = 5 moves); pick-and-place, the agent's and the object's cells, the
end state of n steps of uniformly random moves (each action dim uniform on [-1, 1]) from the start,
so every goal is reachable.  A goal is reached on its exact cells (distance in cells, Euclidean,
tolerance 0).  Its observations are the goal's bodies painted on `GOAL_BACKGROUNDS` fresh QR
backgrounds (a skill's last observation has a fresh one).
"""

from __future__ import annotations

import functools
from collections.abc import Iterator, Mapping
from typing import Any, ClassVar, NamedTuple

import jax
import jax.numpy as jnp

from secli.envs.base import (
    Body,
    Env,
    GoalSpace,
    PlotLayout,
    Sprites,
    euclidean,
    paint,
    random_end_state,
)

_AGENT_RGB = (0.0, 0.0, 0.0)
_OBJECT_RGB = (1.0, 1.0, 0.0)
_COLOUR_LOW = 0.7  # QR colour components are uniform in [_COLOUR_LOW, 1] (paper)

GOAL_BACKGROUNDS = 8  # observations of a goal: its cells on this many fresh QR backgrounds

QR_JITTER = (
    0.3  # cells: QR states are integer cells, jittered in figures so that stacked points show
)


def _grid_layout(params: Any, bodies: tuple[Body, ...]) -> PlotLayout:
    """The size x size grid; a body's (row, col) top-left cell drawn at its 2x2 centre."""
    size = int(params.size)
    lim = (-0.5, size + 0.5)
    return PlotLayout(
        bodies,
        f"column (cells; 2x2 body centre, s_n jittered ±{QR_JITTER})",
        "row (cells, down)",
        lim,
        lim,
        ((0.0, 0.0, float(size), float(size)),),
        grid=size,
        flip_y=True,
        equal_aspect=True,
    )


class QRNavState(NamedTuple):
    agent: jax.Array  # int32 [2]: top-left cell (row, col) of the agent


class QRPnPState(NamedTuple):
    agent: jax.Array  # int32 [2]: top-left cell (row, col) of the agent
    obj: jax.Array  # int32 [2]: top-left cell (row, col) of the object


def _background(key: jax.Array | None, size: int, density: float) -> jax.Array:
    """Random QR-like image float32 [size, size, 3]; all white when `key` is None."""
    if key is None:
        return jnp.ones((size, size, 3), jnp.float32)
    k_mask, k_colour = jax.random.split(key)
    mask = jax.random.bernoulli(k_mask, density, (size, size))
    colour = jax.random.uniform(k_colour, (3,), jnp.float32, _COLOUR_LOW, 1.0)
    return jnp.where(mask[:, :, None], colour, jnp.float32(1.0))


def _moves(action: jax.Array, threshold: float) -> jax.Array:
    """Clipped action dims (horizontal, vertical) [2] -> cell move (drow, dcol) int32 [2]."""
    a = jnp.clip(jnp.asarray(action, jnp.float32), -1.0, 1.0)
    move = (a >= threshold).astype(jnp.int32) - (a <= -threshold).astype(jnp.int32)
    return move[::-1]


class QRNav(Env):
    """A 2x2 black agent on a 12x12 image whose QR-like background is redrawn every step."""

    id = "qr_nav"
    observation_size = 3 * 12 * 12
    image_shape = (12, 12, 3)
    action_size = 2
    underlying_size = 2
    discrete_actions = True
    stochastic = "the background QR pattern and its colour, redrawn after every step"
    description = "grid navigation seen as a 12x12 RGB image with a random QR-code background"
    State = QRNavState
    sprite_shape = (2, 2)

    class Params(NamedTuple):
        horizon: int = 5
        size: int = 12
        qr_density: float = 0.5
        threshold: float = 1.0 / 3.0
        agent_start: tuple[int, int] = (5, 5)

    param_rules: ClassVar[dict[str, dict]] = {
        "horizon": {"ge": 1},
        "size": {"ge": 2},
        "qr_density": {"ge": 0, "le": 1},
        "threshold": {"gt": 0, "le": 1},
    }

    def __new__(cls, params: NamedTuple | None = None) -> QRNav:
        """An instance of `cls`, or of its variant for a grid `size` other than 12 (whose class
        attributes `observation_size` and `image_shape` are that size's)."""
        same = params is None or params.size == cls.image_shape[0]  # None: a copy's, or 12
        return super().__new__(cls if same else _sized(cls, params.size))

    @classmethod
    def param_problems(cls, params: Mapping[str, Any]) -> Iterator[tuple[str, str]]:
        """Start cells (top-left of a 2x2 square) must lie on the grid."""
        top = params["size"] - 2
        for name in ("agent_start", "object_start"):
            cell = params.get(name)
            if cell is not None and not all(0 <= c <= top for c in cell):
                yield name, f"cells must lie in [0, size - 2] = [0, {top}], got {list(cell)}"

    def reset(self, key: jax.Array, params: Params | None = None) -> tuple[jax.Array, QRNavState]:
        """Single start state (key unused): white-background obs float32 [432] and state."""
        p = self.resolve_params(params)
        state = QRNavState(agent=jnp.asarray(p.agent_start, jnp.int32))
        return self._render(None, state, p), state

    def step(
        self, key: jax.Array, state: QRNavState, action: jax.Array, params: Params | None = None
    ) -> tuple[jax.Array, QRNavState, jax.Array, jax.Array, dict]:
        """Move by action float32 [2] (horizontal, vertical); obs float32 [432]."""
        p = self.resolve_params(params)
        state = self.transition(key, state, action, p)
        return self._render(key, state, p), state, jnp.float32(0.0), jnp.bool_(False), {}

    def transition(
        self, key: jax.Array, state: QRNavState, action: jax.Array, params: Params | None = None
    ) -> QRNavState:
        """`step`'s next state (key unused: only the background is random)."""
        p = self.resolve_params(params)
        return QRNavState(agent=jnp.clip(state.agent + _moves(action, p.threshold), 0, p.size - 2))

    def background(self, key: jax.Array | None, params: Params | None = None) -> jax.Array:
        """The step's QR background float32 [size, size, 3]; all white when `key` is None."""
        p = self.resolve_params(params)
        return _background(key, p.size, p.qr_density)

    def sprites(self, state: QRNavState, params: Params | None = None) -> Sprites:
        """The black 2x2 agent."""
        return Sprites(state.agent[None], jnp.asarray([_AGENT_RGB], jnp.float32))

    def reachable_observation(self, key: jax.Array, params: Params | None = None) -> jax.Array:
        """An observation of a uniformly random reachable state (every cell, fresh background).

        The dataset RIG's VAE is handed (paper appendix F).  float32 [432].
        """
        p = self.resolve_params(params)
        k_cell, k_render = jax.random.split(key)
        cells = jax.random.randint(k_cell, (len(self.State._fields), 2), 0, p.size - 1)
        return self._render(k_render, self.State(*cells), p)

    def goal_space(self) -> GoalSpace:
        """The agent's cell (row, col), uniform over the grid; reached on that cell."""

        def sample_goal(key: jax.Array, p: Any) -> jax.Array:
            return jax.random.randint(key, (2,), 0, p.size - 1).astype(jnp.float32)

        return self._cell_space(2, sample_goal)

    def _cell_space(self, size: int, sample_goal: Any) -> GoalSpace:
        """A goal space whose goal is the whole underlying state (cells, float32 [size])."""

        def observations(key: jax.Array, g: jax.Array, p: Any) -> jax.Array:
            cells = g.astype(jnp.int32).reshape(-1, 2)
            state = self.State(*cells)
            keys = jax.random.split(key, GOAL_BACKGROUNDS)
            return jax.vmap(lambda k: self._render(k, state, p))(keys)

        return GoalSpace(
            size=size,
            sample_goal=sample_goal,
            goal_of=lambda u, p: u,
            distance=euclidean,
            tolerance=0.0,
            units="cells (Euclidean)",
            observations=observations,
        )

    def underlying(self, state: QRNavState) -> jax.Array:
        """Agent top-left cell (row, col): float32 [2]."""
        return state.agent.astype(jnp.float32)

    def plot_layout(self, params: Any) -> PlotLayout:
        """The agent on the grid."""
        return _grid_layout(params, (Body("agent", (1, 0), "o", 1.0, QR_JITTER),))

    def _render(self, key: jax.Array | None, state: Any, p: Any) -> jax.Array:
        return paint(self.background(key, p), self.sprites(state, p), self.sprite_shape)


@functools.cache
def _sized(cls: type[QRNav], size: int) -> type[QRNav]:
    """`cls` on a `size` x `size` grid: a subclass whose image sizes are static class
    attributes, as `Env` declares them."""
    attrs = {"observation_size": 3 * size**2, "image_shape": (size, size, 3)}
    return type(cls.__name__, (cls,), {**attrs, "__module__": cls.__module__})


class QRPnP(QRNav):
    """QR navigation plus a 2x2 yellow object the agent moves while within reach."""

    id = "qr_pnp"
    action_size = 4
    underlying_size = 4
    description = "grid pick-and-place seen as a 12x12 RGB image with a random QR background"
    State = QRPnPState

    class Params(NamedTuple):
        horizon: int = 5
        size: int = 12
        qr_density: float = 0.5
        threshold: float = 1.0 / 3.0
        agent_start: tuple[int, int] = (5, 5)
        object_start: tuple[int, int] = (5, 7)
        reach: float = 2.0

    param_rules: ClassVar[dict[str, dict]] = {**QRNav.param_rules, "reach": {"ge": 0}}

    def reset(self, key: jax.Array, params: Params | None = None) -> tuple[jax.Array, QRPnPState]:
        """Single start state (key unused): white-background obs float32 [432] and state."""
        p = self.resolve_params(params)
        state = QRPnPState(
            agent=jnp.asarray(p.agent_start, jnp.int32), obj=jnp.asarray(p.object_start, jnp.int32)
        )
        return self._render(None, state, p), state

    def step(
        self, key: jax.Array, state: QRPnPState, action: jax.Array, params: Params | None = None
    ) -> tuple[jax.Array, QRPnPState, jax.Array, jax.Array, dict]:
        """Action float32 [4]: agent (horizontal, vertical), object (horizontal, vertical)."""
        p = self.resolve_params(params)
        state = self.transition(key, state, action, p)
        return self._render(key, state, p), state, jnp.float32(0.0), jnp.bool_(False), {}

    def transition(
        self, key: jax.Array, state: QRPnPState, action: jax.Array, params: Params | None = None
    ) -> QRPnPState:
        """`step`'s next state (key unused: only the background is random)."""
        p = self.resolve_params(params)
        near = jnp.sum((state.agent - state.obj) ** 2) <= p.reach**2
        obj_move = jnp.where(near, _moves(action[2:], p.threshold), 0)
        return QRPnPState(
            agent=jnp.clip(state.agent + _moves(action[:2], p.threshold), 0, p.size - 2),
            obj=jnp.clip(state.obj + obj_move, 0, p.size - 2),
        )

    def sprites(self, state: QRPnPState, params: Params | None = None) -> Sprites:
        """The yellow 2x2 object, then the black 2x2 agent on top."""
        colours = jnp.asarray([_OBJECT_RGB, _AGENT_RGB], jnp.float32)
        return Sprites(jnp.stack([state.obj, state.agent]), colours)

    def goal_space(self) -> GoalSpace:
        """Agent and object cells (agent_row, agent_col, obj_row, obj_col) where n uniformly
        random moves from the start leave them; reached on those cells."""

        def sample_goal(key: jax.Array, p: Any) -> jax.Array:
            def action(k: jax.Array) -> jax.Array:
                return jax.random.uniform(k, (self.action_size,), jnp.float32, -1.0, 1.0)

            return self.underlying(random_end_state(self, key, p, action))

        return self._cell_space(4, sample_goal)

    def underlying(self, state: QRPnPState) -> jax.Array:
        """Agent and object top-left cells (agent_row, agent_col, obj_row, obj_col): f32 [4]."""
        return jnp.concatenate([state.agent, state.obj]).astype(jnp.float32)

    def plot_layout(self, params: Any) -> PlotLayout:
        """Agent (circles) and object (triangles) on the grid."""
        agent = Body("agent", (1, 0), "o", 1.0, QR_JITTER)
        return _grid_layout(params, (agent, Body("object", (3, 2), "^", 1.0, QR_JITTER)))
