"""`gymnax:<name>`: a gymnax environment in secli's `Env` interface (optional extra `gymnax`).

    env.id: gymnax:Pendulum-v1     # in a pipeline; other env keys: horizon, reset_seed

What the adapter decides (README "Bring your own environment" lists the interface differences):
- sizes come from gymnax's spaces: `observation_size` is the flattened observation, and only a
  continuous (Box) action space is supported — secli's skills act with actions in [-1, 1], mapped
  affinely onto [low, high] after clipping; a discrete one is refused with one line;
- one start state: gymnax's `reset` with the fixed key `PRNGKey(reset_seed)` (secli measures
  skillsets from a single s0);
- `step` is gymnax's `step_env`, without the auto-reset of gymnax's `step`: a skill's n steps
  run on, even past the episode's end; gymnax's own env params are its defaults;
- the underlying state is the observation (subclass and override `underlying` for another).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from secli.envs.base import Env
from secli.errors import UserError


class GymnaxState(NamedTuple):
    env_state: Any  # gymnax's state pytree
    obs: jax.Array  # float32 [observation_size], the observation of env_state


def gymnax_class(name: str) -> type[Env]:
    """A secli `Env` class wrapping gymnax environment `name`; `UserError` (one line) if gymnax
    is not installed, has no such environment, or its actions are not continuous."""
    try:
        import gymnax
        from gymnax.environments import spaces
    except ImportError as e:
        raise UserError(
            f"gymnax:{name} needs the optional gymnax extra: pip install -e '.[gymnax]' ({e})"
        ) from None
    if name not in gymnax.registered_envs:
        raise UserError(
            f"gymnax:{name}: gymnax has no environment {name!r} (gymnax.registered_envs)"
        )
    inner, inner_params = gymnax.make(name)
    space = inner.action_space(inner_params)
    if not isinstance(space, spaces.Box):
        raise UserError(
            f"gymnax:{name}: its actions are {type(space).__name__}; secli's skills act with"
            " continuous actions in [-1, 1], so only gymnax environments with a Box action space"
            " are supported"
        )
    shape = tuple(space.shape)
    low = np.broadcast_to(np.asarray(space.low, np.float32), shape)
    high = np.broadcast_to(np.asarray(space.high, np.float32), shape)
    obs_size = int(np.prod(inner.observation_space(inner_params).shape))

    class Gymnax(Env):
        __doc__ = f"gymnax {name}, adapted (see `secli.envs.gymnax_env`)."
        observation_size = obs_size
        action_size = int(np.prod(shape))
        underlying_size = obs_size
        stochastic = f"whatever gymnax's {name} step draws (one fixed start state)"
        description = f"gymnax {name}; skills target its observation"
        gymnax_env, gymnax_params = inner, inner_params

        class Params(NamedTuple):
            horizon: int = 10  # n primitive steps per skill (no auto-reset within a skill)
            reset_seed: int = 0  # the start state is gymnax's reset with PRNGKey(reset_seed)

        param_rules = {"horizon": {"ge": 1}, "reset_seed": {"ge": 0}}

        def reset(self, key: jax.Array, params: Any = None) -> tuple[jax.Array, GymnaxState]:
            """The single start state (key unused): gymnax's reset with PRNGKey(reset_seed)."""
            p = self.resolve_params(params)
            obs, env_state = inner.reset_env(jax.random.PRNGKey(p.reset_seed), inner_params)
            # Python scalars in gymnax's state (a step counter) become arrays: a scan carries it.
            state = GymnaxState(jax.tree.map(jnp.asarray, env_state), _flat(obs))
            return state.obs, state

        def step(
            self, key: jax.Array, state: GymnaxState, action: jax.Array, params: Any = None
        ) -> tuple[jax.Array, GymnaxState, jax.Array, jax.Array, dict]:
            """gymnax's `step_env` with action in [-1, 1]^k mapped onto [low, high]."""
            a = jnp.clip(jnp.asarray(action, jnp.float32), -1.0, 1.0).reshape(shape)
            scaled = low + (a + 1.0) * 0.5 * (high - low)
            obs, env_state, reward, done, _ = inner.step_env(
                key, state.env_state, scaled, inner_params
            )
            state = GymnaxState(env_state, _flat(obs))
            return state.obs, state, jnp.float32(reward), jnp.bool_(done), {}

        def underlying(self, state: GymnaxState) -> jax.Array:
            """The observation: float32 [observation_size]."""
            return state.obs

    Gymnax.__name__ = Gymnax.__qualname__ = f"Gymnax[{name}]"
    return Gymnax


def _flat(obs: Any) -> jax.Array:
    return jnp.asarray(obs, jnp.float32).reshape(-1)
