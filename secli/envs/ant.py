"""Brax Ant (`ant`): a 29-dim quadruped whose skills should target torso positions and poses.

Paper §4 (the Ant paragraphs; appendix D gives no details).  A gymnax-style wrapper around
Brax's `ant` (optional extra: `pip install -e '.[brax]'`; the core never imports brax).
Choices the paper leaves open (all are `Params` fields):

- Observation = underlying state: Brax's ant with `exclude_current_positions_from_observation
  = False`, 29 float32 values: qpos (torso x, y, z, orientation quaternion, 8 joint angles) and
  qvel (14).  Contact forces are not observed (Brax's default).
- Single start state: Brax's reset with `reset_noise_scale` = 0 (ant.xml's `init_qpos` at the
  origin).  Dynamics are deterministic; the only randomness is the policy's action noise.
- Physics: `backend` = "spring" (the default), "positional", "generalized" or "mjx" (Brax's
  backends, dt = 0.05 s per step), or "mujoco": MuJoCo's own C simulator on the same body
  (Brax's ant.xml, timestep 0.01 s x 5 frames, as Brax's generalized and mjx backends step it),
  through a host callback (`secli.envs.mujoco_host`): the reference physics itself and the
  fastest on a CPU (docs/ant.md); it runs on the host only.
- Skill length: `horizon` n = 20 primitive steps (1 s of simulated time).
- Actions: 8 joint torques in [-1, 1] (Brax clips).

`observation_size` is static (29): Brax's own `env.observation_size` runs an unjitted reset.
Reward 0, never done (Brax's reward and termination are ignored).
"""

from __future__ import annotations

from typing import Any, ClassVar, NamedTuple

import jax
import jax.numpy as jnp

from secli.envs import mujoco_host
from secli.envs.base import Body, Env, GoalSpace, PlotLayout, euclidean, random_end_state

GOAL_TOLERANCE = 0.1
"""Metres: a quarter of the spread of one skill's reachable torso end points (random torques
for n = 20 steps from the start: 0.44 m standard deviation per axis, measured with the mujoco
backend), and 0.4 of the torso's radius (0.25 m)."""
GOAL_POSES = 8
"""End states a fresh posterior reads per goal (`GoalSpace.observations`)."""


class Ant(Env):
    """Brax's ant from a fixed start; the state is Brax's `State` pytree, or the host
    simulator's `HostState` (backend "mujoco")."""

    id = "ant"
    observation_size = 29
    action_size = 8
    underlying_size = 29
    discrete_actions = False
    stochastic = "nothing: deterministic physics from one start"
    description = "Brax quadruped, 29-dim state with torso position; optional extra [brax]"
    extras = ("brax",)

    class Params(NamedTuple):
        horizon: int = 20
        backend: str = "spring"

    param_rules: ClassVar[dict[str, dict]] = {
        "horizon": {"ge": 1},
        "backend": {"choices": ("spring", "positional", "generalized", "mjx", "mujoco")},
    }

    def __init__(self, params: NamedTuple | None = None) -> None:
        super().__init__(params)
        if self.default_params.backend == "mujoco":
            # MuJoCo's C simulator and Brax's start pose (backend "mujoco" only)
            self._brax, (self.host, self.host_start) = None, _host_simulator()
            return
        from brax import envs  # the optional extra; the config validator checks it is there

        self._brax = envs.get_environment(
            "ant",
            backend=self.default_params.backend,
            exclude_current_positions_from_observation=False,
            reset_noise_scale=0.0,
        )

    def reset(self, key: jax.Array, params: Any = None) -> tuple[jax.Array, Any]:
        """The single start state (key unused): obs float32 [29] and the simulator's state."""
        if self._brax is None:
            state = jax.tree.map(jnp.asarray, self.host.initial(self.host_start))
            return mujoco_host.physics(state), state
        state = _strong(self._brax.reset(jax.random.PRNGKey(0)))
        return state.obs, state

    def step(
        self, key: jax.Array, state: Any, action: jax.Array, params: Any = None
    ) -> tuple[jax.Array, Any, jax.Array, jax.Array, dict]:
        """One step (0.05 s) with torques action float32 [8] (key unused: deterministic)."""
        action = jnp.clip(jnp.asarray(action, jnp.float32), -1.0, 1.0)
        if self._brax is None:
            state = self.host.step(state, action)
            return mujoco_host.physics(state), state, jnp.float32(0.0), jnp.bool_(False), {}
        state = _strong(self._brax.step(state, action))
        return state.obs, state, jnp.float32(0.0), jnp.bool_(False), {}

    def underlying(self, state: Any) -> jax.Array:
        """The 29-dim observation: float32 [29] (torso x, y first)."""
        if self._brax is None:
            return mujoco_host.physics(state)
        return state.obs

    def goal_space(self) -> GoalSpace:
        """A torso (x, y) that one skill of n steps reaches from the start with random torques,
        reached within GOAL_TOLERANCE metres (Euclidean)."""

        def torques(key: jax.Array) -> jax.Array:
            return jax.random.uniform(key, (self.action_size,), minval=-1.0, maxval=1.0)

        def end_state(key: jax.Array, p: Any) -> jax.Array:
            return self.underlying(random_end_state(self, key, p, torques))

        def observations(key: jax.Array, goal: jax.Array, p: Any) -> jax.Array:
            """GOAL_POSES reachable end states, each moved so that its torso stands at `goal`:
            the goal fixes the torso's (x, y) and leaves the pose to chance."""
            poses = jax.vmap(lambda k: end_state(k, p))(jax.random.split(key, GOAL_POSES))
            return poses.at[:, :2].set(goal)

        return GoalSpace(
            size=2,
            sample_goal=lambda key, p: end_state(key, p)[:2],
            goal_of=lambda u, p: u[..., :2],
            distance=euclidean,
            tolerance=GOAL_TOLERANCE,
            units="m (torso x, y; Euclidean)",
            observations=observations,
        )

    def plot_layout(self, params: Any) -> PlotLayout:
        """The torso's (x, y): the paper's figure 16 asks whether a skill moves the torso or
        only the legs."""
        return PlotLayout(
            (Body("torso", (0, 1)),), "torso x (m)", "torso y (m)", grid=0, equal_aspect=True
        )


def _host_simulator() -> tuple[mujoco_host.HostSimulator, Any]:
    """MuJoCo's C simulator on Brax's ant.xml, stepped as Brax's generalized backend steps it
    (the file's timestep, 0.01 s, and solver; 5 frames per step), and Brax's start pose: the
    file's `init_qpos` (torso at 0.55 m, legs bent).  The file is found without importing brax
    (whose import loads MJX and prints warnings)."""
    import importlib.util
    import os

    import mujoco

    [brax_dir] = importlib.util.find_spec("brax").submodule_search_locations
    xml = os.path.join(brax_dir, "envs", "assets", "ant.xml")
    model = mujoco.MjModel.from_xml_path(xml)
    return mujoco_host.HostSimulator(model, frames=5), model.numeric("init_qpos").data.copy()


def _strong(tree: Any) -> Any:
    """The pytree with every leaf's weak type dropped: Brax's reset returns some weak-typed
    scalars its step does not, which would make jit compile a second time."""
    return jax.tree.map(lambda x: jnp.asarray(x).astype(jnp.asarray(x).dtype), tree)
