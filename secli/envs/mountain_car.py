"""Continuous Mountain Car (`mountain_car`) with Gymnasium `MountainCarContinuous-v0` dynamics.

Paper §4.1 and appendix D.  Physics per primitive step, exactly as Gymnasium 1.x (float32 state):

    force = clip(a, -1, 1)
    v = clip(v + 0.0015 * force - 0.0025 * cos(3 x), -0.07, 0.07)
    x = clip(x + v, -1.2, 0.6);  v = 0 if x == -1.2 and v < 0   (inelastic LEFT wall only)

There is no termination at the goal (reward-free, never done): at the right bound x = 0.6 the
position is clipped and the velocity kept, as Gymnasium does (it does not zero it; gymnax does).
Choices the paper leaves open (all are `Params` fields):

- Start: the single state (`start_position`, `start_velocity`) = (-0.5, 0) (Gymnasium samples
  x0 ~ U[-0.6, -0.4]; its mean is used).
- Observation = underlying state = (position, velocity), NOT normalised (velocity is ~15x
  smaller in scale than position).
- `action_repeat` = 10 physics steps per primitive step, `horizon` n = 10 primitive steps (100
  physics steps per skill).  Measured over all 2^n bang-bang sequences (a = ±1 held per primitive
  step) from the start, the skill-terminating states cover x in [-1.200, 0.600] and v in
  [-0.070, 0.070], the whole state box (6% end at the right bound), while n = 5 (50 physics
  steps) only reaches x in [-1.114, 0.029], v in [-0.049, 0.052], and n * repeat = 200 puts
  ~50% of the skills at the right bound.

Goals (`goal_space`): a (position, velocity) target, drawn as the end state of n primitive steps
of bang-bang actions (a = ±1, each equally likely, per primitive step) from the start, so every
goal is reachable by one skill.  Distance: Euclidean in the state box's units, position over its
range 1.8 and velocity over its range 0.14; a goal is reached within `GOAL_TOLERANCE` = 0.05 (5%
of the box's side: 0.09 in position, 0.007 in velocity).
"""

from __future__ import annotations

from typing import Any, ClassVar, NamedTuple

import jax
import jax.numpy as jnp

from secli.envs.base import Body, Env, GoalSpace, PlotLayout, random_end_state

MIN_POSITION = -1.2
MAX_POSITION = 0.6
MAX_SPEED = 0.07
POWER = 0.0015
GOAL_TOLERANCE = 0.05  # box-normalised distance within which a (position, velocity) goal counts
_BOX = (MAX_POSITION - MIN_POSITION, 2 * MAX_SPEED)  # the state box's sides


class MountainCarState(NamedTuple):
    position: jax.Array  # float32 []
    velocity: jax.Array  # float32 []


def _physics(force: jax.Array, position: jax.Array, velocity: jax.Array) -> tuple:
    """One Gymnasium physics step with force float32 [] in [-1, 1]: (position, velocity)."""
    velocity = velocity + force * POWER - 0.0025 * jnp.cos(3 * position)
    velocity = jnp.clip(velocity, -MAX_SPEED, MAX_SPEED)
    position = jnp.clip(position + velocity, MIN_POSITION, MAX_POSITION)
    velocity = jnp.where((position == MIN_POSITION) & (velocity < 0), jnp.float32(0.0), velocity)
    return position, velocity


class MountainCar(Env):
    """Underpowered car in a valley; skills target (position, velocity) pairs."""

    id = "mountain_car"
    observation_size = 2
    action_size = 1
    underlying_size = 2
    discrete_actions = False
    stochastic = "nothing: deterministic dynamics (only the policy's action noise is random)"
    description = "Gymnasium continuous mountain car; skills target (position, velocity)"

    class Params(NamedTuple):
        horizon: int = 10
        action_repeat: int = 10
        start_position: float = -0.5
        start_velocity: float = 0.0

    param_rules: ClassVar[dict[str, dict]] = {
        "horizon": {"ge": 1},
        "action_repeat": {"ge": 1},
        "start_position": {"ge": MIN_POSITION, "le": MAX_POSITION},
        "start_velocity": {"ge": -MAX_SPEED, "le": MAX_SPEED},
    }

    def reset(
        self, key: jax.Array, params: Params | None = None
    ) -> tuple[jax.Array, MountainCarState]:
        """Single start state (key unused): obs (position, velocity) float32 [2] and state."""
        p = self.resolve_params(params)
        state = MountainCarState(jnp.float32(p.start_position), jnp.float32(p.start_velocity))
        return self.underlying(state), state

    def step(
        self,
        key: jax.Array,
        state: MountainCarState,
        action: jax.Array,
        params: Params | None = None,
    ) -> tuple[jax.Array, MountainCarState, jax.Array, jax.Array, dict]:
        """Apply force action float32 [1] for `action_repeat` physics steps (key unused)."""
        p = self.resolve_params(params)
        force = jnp.clip(jnp.asarray(action, jnp.float32)[0], -1.0, 1.0)
        position, velocity = jax.lax.fori_loop(
            0, p.action_repeat, lambda _, s: _physics(force, *s), tuple(state)
        )
        state = MountainCarState(position, velocity)
        return self.underlying(state), state, jnp.float32(0.0), jnp.bool_(False), {}

    def goal_space(self) -> GoalSpace:
        """A reachable (position, velocity) target, reached within GOAL_TOLERANCE of the box."""

        def sample_goal(key: jax.Array, p: Any) -> jax.Array:
            def action(k: jax.Array) -> jax.Array:
                return jnp.where(jax.random.bernoulli(k), 1.0, -1.0)[None]

            return self.underlying(random_end_state(self, key, p, action))

        def distance(goal: jax.Array, achieved: jax.Array, p: Any = None) -> jax.Array:
            scaled = (goal - achieved) / jnp.asarray(_BOX, jnp.float32)
            return jnp.sqrt(jnp.sum(scaled**2, axis=-1))

        return GoalSpace(
            size=2,
            sample_goal=sample_goal,
            goal_of=lambda u, p: u,
            distance=distance,
            tolerance=GOAL_TOLERANCE,
            units="state-box sides (position / 1.8, velocity / 0.14; Euclidean)",
            observations=lambda key, g, p: g[None],
        )

    def underlying(self, state: MountainCarState) -> jax.Array:
        """(position, velocity): float32 [2]."""
        return jnp.stack([state.position, state.velocity])

    def plot_layout(self, params: Params) -> PlotLayout:
        """The car in (position, velocity), inside the state box."""
        return PlotLayout(
            (Body("car", (0, 1)),),
            "position x (gym units, [-1.2, 0.6])",
            "velocity v (per physics step)",
            (-1.25, 0.65),
            (-0.075, 0.075),
            ((-1.2, -0.07, 1.8, 0.14),),
        )
