"""Brax Ant (`ant`): a 29-dim quadruped whose skills should target torso positions and poses.

Paper §4 (the Ant paragraphs; appendix D gives no details).  A gymnax-style wrapper around
Brax's `ant` (optional extra: `pip install -e '.[brax]'`; the core never imports brax).
Choices the paper leaves open (all are `Params` fields):

- Observation = underlying state: Brax's ant with `exclude_current_positions_from_observation
  = False`, 29 float32 values: qpos (torso x, y, z, orientation quaternion, 8 joint angles) and
  qvel (14).  Contact forces are not observed (Brax's default).
- Single start state: Brax's reset with `reset_noise_scale` = 0 (the standing pose at the
  origin).  Dynamics are deterministic; the only randomness is the policy's action noise.
- Physics: Brax `backend` = "spring" (the fastest on CPU: 64 ants x 5 steps in 20 ms on this
  project's 2-core machine, against 63 ms for "generalized"), Brax's dt = 0.05 s per step.
- Skill length: `horizon` n = 20 primitive steps (1 s of simulated time).
- Actions: 8 joint torques in [-1, 1] (Brax clips).

`observation_size` is static (29): Brax's own `env.observation_size` runs an unjitted reset.
Reward 0, never done (Brax's reward and termination are ignored).
"""

from __future__ import annotations

from typing import Any, ClassVar, NamedTuple

import jax
import jax.numpy as jnp

from secli.envs.base import Body, Env, PlotLayout


class Ant(Env):
    """Brax's ant from a fixed standing start; the state is Brax's `State` pytree."""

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
        "backend": {"choices": ("spring", "positional", "generalized", "mjx")},
    }

    def __init__(self, params: NamedTuple | None = None) -> None:
        super().__init__(params)
        from brax import envs  # the optional extra; the config validator checks it is there

        self._brax = envs.get_environment(
            "ant",
            backend=self.default_params.backend,
            exclude_current_positions_from_observation=False,
            reset_noise_scale=0.0,
        )

    def reset(self, key: jax.Array, params: Any = None) -> tuple[jax.Array, Any]:
        """The single start state (key unused): obs float32 [29] and Brax's state."""
        state = _strong(self._brax.reset(jax.random.PRNGKey(0)))
        return state.obs, state

    def step(
        self, key: jax.Array, state: Any, action: jax.Array, params: Any = None
    ) -> tuple[jax.Array, Any, jax.Array, jax.Array, dict]:
        """One Brax step with torques action float32 [8] (key unused: deterministic)."""
        action = jnp.clip(jnp.asarray(action, jnp.float32), -1.0, 1.0)
        state = _strong(self._brax.step(state, action))
        return state.obs, state, jnp.float32(0.0), jnp.bool_(False), {}

    def underlying(self, state: Any) -> jax.Array:
        """The 29-dim observation: float32 [29] (torso x, y first)."""
        return state.obs

    def plot_layout(self, params: Any) -> PlotLayout:
        """The torso's (x, y): the paper's figure 16 asks whether a skill moves the torso or
        only the legs."""
        return PlotLayout(
            (Body("torso", (0, 1)),), "torso x (m)", "torso y (m)", grid=0, equal_aspect=True
        )


def _strong(tree: Any) -> Any:
    """The pytree with every leaf's weak type dropped: Brax's reset returns some weak-typed
    scalars its step does not, which would make jit compile a second time."""
    return jax.tree.map(lambda x: jnp.asarray(x).astype(jnp.asarray(x).dtype), tree)
