"""Downstream tasks for agents that act in a secli domain (the hierarchical agent, flat PPO).

A task adds a goal and a reward to a reward-free domain.  Rewards come in two kinds, so that a
hierarchical agent (one decision per skill of n primitive steps) and a flat agent (one decision
per primitive step) optimise the same return: `step_reward` after every primitive step and
`skill_end_reward` after every n-th primitive step (the end of a skill).  An episode ends when a
step or skill end reports success, or after the agent's time limit.

Tasks (ENV:TASK):

- four_rooms_nav:reach_offset -- a goal in-room offset g ~ U[-room_half, room_half]^2 per
  episode; at each skill end, reward -|agent offset - g| (Euclidean); success within 0.5.
- four_rooms_pnp:place_object -- the same for the object's in-room offset.
- qr_nav:reach_cell -- a goal cell (top-left of the 2x2 agent) uniform over the grid; at each skill
  end, reward -|agent cell - goal cell| (Euclidean, cells); success on the goal cell.
- mountain_car:reach_flag -- Gymnasium MountainCarContinuous's reward: -0.1·a² of the action a as
  given (unclipped, as Gymnasium) per physics step and +100 on reaching the flag (x >= 0.45 with
  v >= 0, checked after each primitive step of `action_repeat` physics steps); success there.

The four-rooms and qr_nav tasks draw the goals of their domain's goal space (`Env.goal_space`,
which `secli reach` uses) and succeed on its test; tests/test_reach.py checks that they agree.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

GOAL_TOLERANCE = 0.5  # four rooms: success radius around the goal offset
FLAG_POSITION, FLAG_VELOCITY = 0.45, 0.0  # Gymnasium MountainCarContinuous-v0


class Task(NamedTuple):
    """One downstream task of a domain.

    sample_goal(key, params) -> goal float32 [goal_size]; goal_scale divides the goal in the
    agent's observation.  step_reward(action, next_state, goal, params) and
    skill_end_reward(state, goal, params) return (reward float32, success bool).
    """

    env_id: str
    name: str
    goal_size: int
    goal_scale: Callable[[Any], float]
    sample_goal: Callable[[jax.Array, Any], jax.Array]
    step_reward: Callable[[jax.Array, Any, jax.Array, Any], tuple[jax.Array, jax.Array]]
    skill_end_reward: Callable[[Any, jax.Array, Any], tuple[jax.Array, jax.Array]]

    @property
    def qualified_name(self) -> str:
        return f"{self.env_id}:{self.name}"


def _no_reward(*_: Any) -> tuple[jax.Array, jax.Array]:
    return jnp.float32(0.0), jnp.bool_(False)


def _offset_goal(key: jax.Array, p: Any) -> jax.Array:
    return jax.random.uniform(key, (2,), jnp.float32, -p.room_half, p.room_half)


def _distance_reward(position: jax.Array, goal: jax.Array, tolerance: float):
    distance = jnp.linalg.norm(position - goal)
    return -distance, distance <= tolerance


def _cell_goal(key: jax.Array, p: Any) -> jax.Array:
    return jax.random.randint(key, (2,), 0, p.size - 1).astype(jnp.float32)


def _flag_reward(action: jax.Array, state: Any, goal: jax.Array, p: Any):
    a = jnp.asarray(action, jnp.float32)[0]  # unclipped: Gymnasium penalises the raw action
    at_flag = (state.position >= FLAG_POSITION) & (state.velocity >= FLAG_VELOCITY)
    return -0.1 * a**2 * p.action_repeat + 100.0 * at_flag, at_flag


_TASKS = (
    Task(
        "four_rooms_nav",
        "reach_offset",
        2,
        lambda p: p.room_half,
        _offset_goal,
        _no_reward,
        lambda s, g, p: _distance_reward(s.agent, g, GOAL_TOLERANCE),
    ),
    Task(
        "four_rooms_pnp",
        "place_object",
        2,
        lambda p: p.room_half,
        _offset_goal,
        _no_reward,
        lambda s, g, p: _distance_reward(s.obj, g, GOAL_TOLERANCE),
    ),
    Task(
        "qr_nav",
        "reach_cell",
        2,
        lambda p: p.size / 2,
        _cell_goal,
        _no_reward,
        lambda s, g, p: _distance_reward(s.agent.astype(jnp.float32), g, 0.0),
    ),
    Task(
        "mountain_car",
        "reach_flag",
        0,
        lambda p: 1.0,
        lambda key, p: jnp.zeros(0, jnp.float32),
        _flag_reward,
        _no_reward,
    ),
)
TASKS: dict[str, Task] = {t.qualified_name: t for t in _TASKS}
"""ENV:TASK -> Task."""


def tasks_of(env_id: str) -> list[str]:
    """The task names (without the env prefix) of a domain."""
    return [t.name for t in _TASKS if t.env_id == env_id]


def known_tasks(env_id: str) -> str:
    """What to say of `env_id`'s tasks when a name is not one of them."""
    if tasks_of(env_id):
        return f"its tasks: {', '.join(tasks_of(env_id))}"
    domains = ", ".join(dict.fromkeys(t.env_id for t in _TASKS))
    return f"secli has no downstream task for it (only for {domains}; secli.core.tasks)"


def resolve_task(env_id: str, name: str) -> Task | None:
    """The task `name` (TASK, ENV:TASK, or `auto`: the domain's first task) of `env_id`."""
    choices = tasks_of(env_id)
    if name == "auto":
        return TASKS[f"{env_id}:{choices[0]}"] if choices else None
    env_part, _, task_part = name.rpartition(":")
    if env_part and env_part != env_id:
        return None
    return TASKS.get(f"{env_id}:{task_part}")
