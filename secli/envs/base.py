"""The environment interface every secli domain follows (gymnax style).

An environment is a stateless object; its state and parameters are pytrees, and every method is a
pure function that can be `jax.jit`-ed and `jax.vmap`-ed:

    obs, state = env.reset(key, params)
    obs, state, reward, done, info = env.step(key, state, action, params)
    u = env.underlying(state)          # low-dimensional underlying state, float32 [underlying_size]

Parameters are a `typing.NamedTuple` whose fields are Python scalars (or tuples of scalars) with
defaults: the pipeline's `env:` section overrides them by name, so the field names, types and
defaults of `Params` are the schema the config validator checks.  Every domain has a `horizon`
field: the default number of primitive steps n of one skill.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any, ClassVar, NamedTuple

import jax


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
    discrete_actions: ClassVar[bool]
    stochastic: ClassVar[str]  # one line: what is random in this domain
    description: ClassVar[str]

    def __init__(self, params: NamedTuple | None = None) -> None:
        self._params = params if params is not None else self.Params()

    @property
    def default_params(self) -> Any:
        """The parameters this instance was made with (defaults plus `make` overrides)."""
        return self._params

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

    def reset(self, key: jax.Array, params: Any = None) -> tuple[jax.Array, Any]:
        raise NotImplementedError

    def step(
        self, key: jax.Array, state: Any, action: jax.Array, params: Any = None
    ) -> tuple[jax.Array, Any, jax.Array, jax.Array, dict]:
        raise NotImplementedError

    def underlying(self, state: Any) -> jax.Array:
        raise NotImplementedError
