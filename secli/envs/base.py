"""The environment interface every secli domain follows (gymnax style).

An environment is a stateless object; its state and parameters are pytrees, and every method is a
pure function that can be `jax.jit`-ed and `jax.vmap`-ed:

    obs, state = env.reset(key, params)
    obs, state, reward, done, info = env.step(key, state, action, params)
    u = env.underlying(state)          # low-dimensional underlying state, float32 [underlying_size]

An image environment may also declare its observation in layers (`sprite_shape` not None): a
background drawn from the step's key alone, with sprites painted on it in order, so that

    obs = paint(env.background(key, params), env.sprites(state, params), env.sprite_shape)
    state = env.transition(key, state, action, params)      # `step` without the observation

hold exactly for every `step`.  Candidate skillsets that share a step's key share its background,
so image networks compute it once (`secli.core.nets.painted_keypoints`) instead of once per
candidate.

An environment may declare a goal space (`goal_space`, see `GoalSpace`): what a goal is, how goals
are drawn, what a state achieves and when a goal counts as reached.  `secli reach` measures
zero-shot goal reaching over any environment that declares one.

Parameters are a `typing.NamedTuple` whose fields are Python scalars (or tuples of scalars) with
defaults: the pipeline's `env:` section overrides them by name, so the field names, types and
defaults of `Params` are the schema the config validator checks.  Every domain has a `horizon`
field: the default number of primitive steps n of one skill.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from typing import Any, ClassVar, NamedTuple

import jax
import jax.numpy as jnp


class Sprites(NamedTuple):
    """Rectangles of one `sprite_shape` painted on an image in order (later ones on top)."""

    cells: jax.Array  # int32 [S, 2]: top-left (row, col) of each sprite
    colours: jax.Array  # float32 [S, C]


def paint(background: jax.Array, sprites: Sprites, sprite_shape: tuple[int, int]) -> jax.Array:
    """`background` [H, W, C] with `sprites` painted in order, flattened row-major: [H·W·C]."""
    h, w = sprite_shape
    image = background
    for s in range(sprites.cells.shape[0]):
        patch = jnp.broadcast_to(sprites.colours[s], (h, w, background.shape[-1]))
        cell = sprites.cells[s]
        image = jax.lax.dynamic_update_slice(image, patch, (cell[0], cell[1], jnp.int32(0)))
    return image.reshape(-1)


class Body(NamedTuple):
    """One thing the figures scatter: underlying dimensions `dims` = (x, y) of a state, drawn at
    (x, y) + `offset`, jittered by up to ±`jitter` so that discrete states that coincide show."""

    label: str
    dims: tuple[int, int]
    marker: str = "o"
    offset: float = 0.0
    jitter: float = 0.0


class PlotLayout(NamedTuple):
    """How `secli visualize` draws an environment's underlying states: data only (no plotting
    here).  `boxes` are outlines (x, y, width, height); `grid` > 0 draws light lines at the
    integers 0..grid; `flip_y` makes y grow downwards (image rows)."""

    bodies: tuple[Body, ...]
    xlabel: str
    ylabel: str
    xlim: tuple[float, float] | None = None
    ylim: tuple[float, float] | None = None
    boxes: tuple[tuple[float, float, float, float], ...] = ()
    grid: int = 0
    flip_y: bool = False
    equal_aspect: bool = False


class GoalSpace(NamedTuple):
    """The goals of a domain, declared once by its environment (`Env.goal_space`).

    - `size`: g, the goal's length.
    - `sample_goal(key, params) -> goal float32 [g]`: a goal reachable by one skill of n steps
      from the start state.
    - `goal_of(underlying [..., underlying_size], params) -> [..., g]`: the goal a state achieves.
    - `distance(goal [..., g], achieved [..., g], params) -> [...]`: in the goal's `units`; the
      goal is reached when it is at most `tolerance`.
    - `observations(key, goal [g], params) -> [K, observation_size]`: K equally likely
      observations of an end state that achieves the goal (the rooms, backgrounds or other
      parts of the observation the goal leaves to chance): a posterior q(z | s_n) reads them.
    """

    size: int
    sample_goal: Callable[[jax.Array, Any], jax.Array]
    goal_of: Callable[[jax.Array, Any], jax.Array]
    distance: Callable[[jax.Array, jax.Array, Any], jax.Array]
    tolerance: float
    units: str
    observations: Callable[[jax.Array, jax.Array, Any], jax.Array]

    def success(self, goal: jax.Array, achieved: jax.Array, params: Any) -> jax.Array:
        """Whether `achieved` [..., g] reaches `goal` [..., g]: bool [...]."""
        return self.distance(goal, achieved, params) <= self.tolerance


def euclidean(goal: jax.Array, achieved: jax.Array, params: Any = None) -> jax.Array:
    """|goal - achieved| over the last axis: a `GoalSpace.distance`."""
    return jnp.sqrt(jnp.sum((goal - achieved) ** 2, axis=-1))


def random_end_state(
    env: Env, key: jax.Array, params: Any, sample_action: Callable[[jax.Array], jax.Array]
) -> Any:
    """The state after `params.horizon` steps from the start with actions `sample_action(key)`
    (the environment's own noise included): a reachable end state of one skill's length."""
    k_reset, k_steps = jax.random.split(key)
    _, state = env.reset(k_reset, params)

    def body(state, k):
        k_a, k_env = jax.random.split(k)
        return env.step(k_env, state, sample_action(k_a), params)[1], None

    state, _ = jax.lax.scan(body, state, jax.random.split(k_steps, int(params.horizon)))
    return state


class Env:
    """Base class of a secli environment.

    Subclasses set the class attributes below, define `Params` (a NamedTuple with defaults) and
    implement `reset`, `step` and `underlying`.  `observation_size`, `action_size` and
    `underlying_size` are static Python ints (never computed by running the environment).
    """

    id: ClassVar[str]
    Params: ClassVar[type[NamedTuple]]
    observation_size: ClassVar[int]
    action_size: ClassVar[int]
    underlying_size: ClassVar[int]
    discrete_actions: ClassVar[bool] = False
    stochastic: ClassVar[str] = ""  # one line: what is random in this domain
    description: ClassVar[str] = ""
    extras: ClassVar[tuple[str, ...]] = ()  # optional extras (= importable packages) it needs
    # (H, W, C) when the observation is an image flattened row-major over [row, col, channel];
    # None for a flat vector.  Image networks (`method.net: keypoint`) need it.
    image_shape: ClassVar[tuple[int, int, int] | None] = None
    # (h, w) of every sprite when the observation is declared in layers (see the module
    # docstring): then `background`, `sprites` and `transition` are implemented.
    sprite_shape: ClassVar[tuple[int, int] | None] = None
    # Names of the underlying dimensions (figure axes); default "underlying[i]".
    axis_names: ClassVar[tuple[str, ...] | None] = None

    def __init__(self, params: NamedTuple | None = None) -> None:
        self._params = params if params is not None else self.Params()

    @property
    def default_params(self) -> Any:
        """The parameters this instance was made with (defaults plus `make` overrides)."""
        return self._params

    def resolve_params(self, params: Any) -> Any:
        """`params`, or `default_params` where None: what a method taking `params=None` uses."""
        return self._params if params is None else params

    @property
    def horizon(self) -> int:
        """Default number of primitive steps n of one skill."""
        return int(self._params.horizon)

    @classmethod
    def param_problems(cls, params: Mapping[str, Any]) -> Iterator[tuple[str, str]]:
        """(field, message) for each rule that ties `Params` fields together (none by default).

        Single-field ranges live in the `param_rules` class attribute.
        """
        return iter(())

    def plot_layout(self, params: Any) -> PlotLayout:
        """How figures draw underlying states: by default one body, the first two underlying
        dimensions (the first twice if there is one), axes named by `axis_names`."""
        dims = (0, min(1, self.underlying_size - 1))
        names = self.axis_names or tuple(f"underlying[{i}]" for i in range(self.underlying_size))
        return PlotLayout(
            bodies=(Body("state", dims),), xlabel=names[dims[0]], ylabel=names[dims[1]]
        )

    def goal_space(self) -> GoalSpace | None:
        """The domain's goals (`GoalSpace`), or None where it declares none (the default)."""
        return None

    def reset(self, key: jax.Array, params: Any = None) -> tuple[jax.Array, Any]:
        raise NotImplementedError

    def step(
        self, key: jax.Array, state: Any, action: jax.Array, params: Any = None
    ) -> tuple[jax.Array, Any, jax.Array, jax.Array, dict]:
        raise NotImplementedError

    def underlying(self, state: Any) -> jax.Array:
        raise NotImplementedError

    def background(self, key: jax.Array, params: Any = None) -> jax.Array:
        """The layer of a step's observation drawn from its key alone: float32 [H, W, C]."""
        raise NotImplementedError

    def sprites(self, state: Any, params: Any = None) -> Sprites:
        """The state's sprites, painted on the background in order."""
        raise NotImplementedError

    def transition(self, key: jax.Array, state: Any, action: jax.Array, params: Any = None) -> Any:
        """The next state of `step` (same key, state, action), without its observation."""
        raise NotImplementedError
