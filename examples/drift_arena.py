"""A user environment for secli, in its own file: a puck drifting in a windy square arena.

Not one of the paper's domains.  A puck at position p in [-1, 1]^2 with velocity v is pushed by
a force a in [-1, 1]^2; every step a random gust is added to its velocity, and the walls stop it:

    v' = damping * v + gain * a + wind * g,   g ~ N(0, I)
    p' = clip(p + v', -1, 1)      (a velocity component that hits a wall is set to 0)

The observation and the underlying state are (p, v).  Run it without changing secli:

    PYTHONPATH=examples secli run examples/drift_arena.yaml

The pipeline names the class by its import path, `env.id: drift_arena:DriftArena`; the `env:`
section's other keys are the fields of `Params`.  Everything below `Params` and the three methods
`reset`, `step`, `underlying` is optional (`axis_names`, `plot_layout`, `param_rules`).
"""

from __future__ import annotations

from typing import ClassVar, NamedTuple

import jax
import jax.numpy as jnp

from secli.envs import Body, Env, PlotLayout


class PuckState(NamedTuple):
    position: jax.Array  # float32 [2]
    velocity: jax.Array  # float32 [2]


class DriftArena(Env):
    """A puck pushed around a square arena by a force and random gusts."""

    observation_size = 4  # (p, v)
    action_size = 2  # force, clipped to [-1, 1]^2
    underlying_size = 4
    stochastic = "a Gaussian gust added to the puck's velocity every step"
    description = "windy square arena: skills target the puck's position (and velocity)"
    axis_names = ("x", "y", "velocity x", "velocity y")

    class Params(NamedTuple):
        horizon: int = 8  # n: primitive steps of one skill
        damping: float = 0.8  # velocity kept per step
        gain: float = 0.1  # velocity added per unit of force
        wind: float = 0.02  # std of the gust added to the velocity per step

    param_rules: ClassVar[dict[str, dict]] = {
        "horizon": {"ge": 1},
        "damping": {"ge": 0, "le": 1},
        "gain": {"gt": 0},
        "wind": {"ge": 0},
    }

    def reset(self, key: jax.Array, params: Params | None = None) -> tuple[jax.Array, PuckState]:
        """The single start state: the puck at rest in the centre (key unused)."""
        state = PuckState(jnp.zeros(2, jnp.float32), jnp.zeros(2, jnp.float32))
        return self.underlying(state), state

    def step(
        self, key: jax.Array, state: PuckState, action: jax.Array, params: Params | None = None
    ) -> tuple[jax.Array, PuckState, jax.Array, jax.Array, dict]:
        """Push by the force action float32 [2], add a gust, stop at the walls."""
        p = self.default_params if params is None else params
        force = jnp.clip(jnp.asarray(action, jnp.float32), -1.0, 1.0)
        gust = p.wind * jax.random.normal(key, (2,), jnp.float32)
        velocity = p.damping * state.velocity + p.gain * force + gust
        moved = state.position + velocity
        position = jnp.clip(moved, -1.0, 1.0)
        velocity = jnp.where(moved == position, velocity, 0.0)  # stopped by a wall
        state = PuckState(position, velocity)
        return self.underlying(state), state, jnp.float32(0.0), jnp.bool_(False), {}

    def underlying(self, state: PuckState) -> jax.Array:
        """(x, y, velocity x, velocity y): float32 [4]."""
        return jnp.concatenate([state.position, state.velocity])

    def plot_layout(self, params: Params) -> PlotLayout:
        """The puck's position inside the arena's walls."""
        return PlotLayout(
            (Body("puck", (0, 1)),),
            "x",
            "y",
            (-1.1, 1.1),
            (-1.1, 1.1),
            ((-1.0, -1.0, 2.0, 2.0),),
            equal_aspect=True,
        )
