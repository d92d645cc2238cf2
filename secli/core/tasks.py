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
- ant:reach_xy -- a goal torso position g uniform in the disc of radius ANT_GOAL_RADIUS = 1.5 m
  around the start (about three skills' reach: one skill of random torques ends a median 0.48 m
  from the start); at each skill end, reward -|torso (x, y) - g|; success within
  ANT_TOLERANCE = 0.25 m (the torso's radius: the torso covers the goal).
- mountain_car:reach_flag -- Gymnasium MountainCarContinuous's reward: -0.1·a² of the action a as
  given (unclipped, as Gymnasium) per physics step and +100 on reaching the flag (x >= 0.45 with
  v >= 0, checked after each primitive step of `action_repeat` physics steps); success there.

Sparse tasks (reward only on reaching a goal, no distance shaping; episode length fixed by the
task, `Task.skills_per_episode`):

- four_rooms_nav:visit_offsets -- three in-room offsets g1, g2, g3 ~ U[-room_half, room_half]^2
  (independent) per episode, to be visited in that order; at each skill end, reward 1 if the
  agent's offset is within 0.5 of the current goal, which then advances to the next; success
  once g3 is reached.  The agent observes the current goal and how many are done.  8 skills per
  episode: one skill moves at most n·step_size = 5 units per axis, g1 is one skill from the start
  offset (0, 0), two in-room offsets can be 10 apart per axis, so a later leg takes one or two
  skills (three to five for the three), plus three to spare.
- four_rooms_pnp:place_object_sparse -- place_object with reward 1 on success and 0 elsewhere;
  4 skills per episode, as the dense task's shipped pipelines.
- qr_pnp:place_object_cell -- a goal cell (top-left of the 2x2 object) uniform over the grid;
  at each skill end, reward 1 if the object is on it (success), else 0.  4 skills per episode:
  the object starts up to 7 cells (per axis) from a goal and moves at most one cell per step,
  so it takes one or two skills of n = 5, plus two to spare.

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
VISITS = 3  # visit_offsets: goals per episode
ANT_GOAL_RADIUS, ANT_TOLERANCE = 1.5, 0.25  # ant:reach_xy, metres

Outcome = tuple[jax.Array, jax.Array, jax.Array]
"""(reward float32, success bool, the goal afterwards [goal_size])."""


class Task(NamedTuple):
    """One downstream task of a domain.

    The goal is the task's per-episode state: sample_goal(key, params) -> goal float32
    [goal_size]; the agent observes observe_goal(goal, params) -> float32 [observed_size] (scaled
    to about [-1, 1]).  step_reward(action, next_state, goal, params) and
    skill_end_reward(state, goal, params) return an `Outcome` (a sequential task advances its
    goal there).  skills_per_episode: the task's episode length in skills, or None for the run's
    `hier_policy.skills_per_episode`.
    """

    env_id: str
    name: str
    goal_size: int
    observed_size: int
    observe_goal: Callable[[jax.Array, Any], jax.Array]
    sample_goal: Callable[[jax.Array, Any], jax.Array]
    step_reward: Callable[[jax.Array, Any, jax.Array, Any], Outcome]
    skill_end_reward: Callable[[Any, jax.Array, Any], Outcome]
    skills_per_episode: int | None = None

    @property
    def qualified_name(self) -> str:
        return f"{self.env_id}:{self.name}"


def _no_step_reward(action: jax.Array, state: Any, goal: jax.Array, p: Any) -> Outcome:
    return jnp.float32(0.0), jnp.bool_(False), goal


def _no_end_reward(state: Any, goal: jax.Array, p: Any) -> Outcome:
    return jnp.float32(0.0), jnp.bool_(False), goal


def _scaled(scale: Callable[[Any], float]) -> Callable[[jax.Array, Any], jax.Array]:
    return lambda goal, p: goal / scale(p)


def _offset_goal(key: jax.Array, p: Any) -> jax.Array:
    return jax.random.uniform(key, (2,), jnp.float32, -p.room_half, p.room_half)


def _distance_reward(position: jax.Array, goal: jax.Array, tolerance: float) -> Outcome:
    distance = jnp.linalg.norm(position - goal)
    return -distance, distance <= tolerance, goal


def _sparse_reward(position: jax.Array, goal: jax.Array, tolerance: float) -> Outcome:
    reached = jnp.linalg.norm(position - goal) <= tolerance
    return reached.astype(jnp.float32), reached, goal


def _visit_goals(key: jax.Array, p: Any) -> jax.Array:
    """[g1, g2, g3, done] float32 [2·VISITS + 1]: the offsets in order, none visited yet."""
    goals = jax.random.uniform(key, (2 * VISITS,), jnp.float32, -p.room_half, p.room_half)
    return jnp.concatenate([goals, jnp.zeros(1, jnp.float32)])


def _current_visit(goal: jax.Array) -> jax.Array:
    """The offset [2] to visit next (the last one once all are done)."""
    k = jnp.minimum(goal[-1], VISITS - 1).astype(jnp.int32)
    return jax.lax.dynamic_slice(goal, (2 * k,), (2,))


def _observe_visit(goal: jax.Array, p: Any) -> jax.Array:
    """[current offset / room_half, visits done / VISITS] [3]."""
    return jnp.concatenate([_current_visit(goal) / p.room_half, goal[-1:] / VISITS])


def _visit_reward(state: Any, goal: jax.Array, p: Any) -> Outcome:
    """Reward 1 when the agent's offset is within tolerance of the current goal, which then
    advances; success once the last is reached."""
    reached = jnp.linalg.norm(state.agent - _current_visit(goal)) <= GOAL_TOLERANCE
    done = goal[-1] + reached.astype(jnp.float32)
    return reached.astype(jnp.float32), reached & (done >= VISITS), goal.at[-1].set(done)


def _cell_goal(key: jax.Array, p: Any) -> jax.Array:
    return jax.random.randint(key, (2,), 0, p.size - 1).astype(jnp.float32)


def _disc_goal(key: jax.Array, p: Any) -> jax.Array:
    """A point uniform in the disc of radius ANT_GOAL_RADIUS: float32 [2]."""
    k_r, k_a = jax.random.split(key)
    radius = ANT_GOAL_RADIUS * jnp.sqrt(jax.random.uniform(k_r))
    angle = jax.random.uniform(k_a, (), jnp.float32, 0.0, 2 * jnp.pi)
    return radius * jnp.stack([jnp.cos(angle), jnp.sin(angle)])


def _torso_xy(state: Any) -> jax.Array:
    """The ant's torso (x, y) [2] from either simulator's state: the host simulator's float64
    halves (`hi`, `lo`), or Brax's observation."""
    if hasattr(state, "hi"):
        return state.hi[:2] + state.lo[:2]
    return state.obs[:2]


def _flag_reward(action: jax.Array, state: Any, goal: jax.Array, p: Any) -> Outcome:
    a = jnp.asarray(action, jnp.float32)[0]  # unclipped: Gymnasium penalises the raw action
    at_flag = (state.position >= FLAG_POSITION) & (state.velocity >= FLAG_VELOCITY)
    return -0.1 * a**2 * p.action_repeat + 100.0 * at_flag, at_flag, goal


_TASKS = (
    Task(
        "four_rooms_nav",
        "reach_offset",
        2,
        2,
        _scaled(lambda p: p.room_half),
        _offset_goal,
        _no_step_reward,
        lambda s, g, p: _distance_reward(s.agent, g, GOAL_TOLERANCE),
    ),
    Task(
        "four_rooms_nav",
        "visit_offsets",
        2 * VISITS + 1,
        3,
        _observe_visit,
        _visit_goals,
        _no_step_reward,
        _visit_reward,
        skills_per_episode=8,
    ),
    Task(
        "four_rooms_pnp",
        "place_object",
        2,
        2,
        _scaled(lambda p: p.room_half),
        _offset_goal,
        _no_step_reward,
        lambda s, g, p: _distance_reward(s.obj, g, GOAL_TOLERANCE),
    ),
    Task(
        "four_rooms_pnp",
        "place_object_sparse",
        2,
        2,
        _scaled(lambda p: p.room_half),
        _offset_goal,
        _no_step_reward,
        lambda s, g, p: _sparse_reward(s.obj, g, GOAL_TOLERANCE),
        skills_per_episode=4,
    ),
    Task(
        "qr_nav",
        "reach_cell",
        2,
        2,
        _scaled(lambda p: p.size / 2),
        _cell_goal,
        _no_step_reward,
        lambda s, g, p: _distance_reward(s.agent.astype(jnp.float32), g, 0.0),
    ),
    Task(
        "qr_pnp",
        "place_object_cell",
        2,
        2,
        _scaled(lambda p: p.size / 2),
        _cell_goal,
        _no_step_reward,
        lambda s, g, p: _sparse_reward(s.obj.astype(jnp.float32), g, 0.0),
        skills_per_episode=4,
    ),
    Task(
        "ant",
        "reach_xy",
        2,
        2,
        _scaled(lambda p: ANT_GOAL_RADIUS),
        _disc_goal,
        _no_step_reward,
        lambda s, g, p: _distance_reward(_torso_xy(s), g, ANT_TOLERANCE),
    ),
    Task(
        "mountain_car",
        "reach_flag",
        0,
        0,
        _scaled(lambda p: 1.0),
        lambda key, p: jnp.zeros(0, jnp.float32),
        _flag_reward,
        _no_end_reward,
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
