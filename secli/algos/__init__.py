"""Skill-learning algorithms, one module each, selected by the pipeline's `method.id`.

Every algorithm has the same shape: `Algo(env, env_params, hp)` with `init(key) -> state`,
`update(state, key) -> (state, metrics)` (one jitted update; metrics include `phi` and
`mi_train`), `greedy(state) -> (phi, pi)`, `policy_mean(pi, norm, obs, z)`, `num_params`, and a
state with a `norm` field (the observation normaliser).  Which class a method id names, whether it
shards and what it needs from an environment are declared once, on the method's config class
(`secli.config.methods`); `make_algorithm` reads them from the config object it is given.
"""

from __future__ import annotations

from typing import Any


def make_algorithm(env: Any, env_params: Any, hp: Any, mesh: Any = None) -> Any:
    """The algorithm of method config `hp` (`hp.algorithm_class()`) for one environment.

    `mesh` (a 1-D `jax.sharding.Mesh` with axis "p") is passed to methods with `hp.sharded`.
    """
    cls = hp.algorithm_class()
    return cls(env, env_params, hp, mesh) if hp.sharded else cls(env, env_params, hp)
