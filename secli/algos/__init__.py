"""Skill-learning algorithms, one module each, selected by the pipeline's `method.id`.

Every algorithm has the same shape: `Algo(env, env_params, hp)` with `init(key) -> state`,
`update(state, key) -> (state, metrics)` (one jitted update; metrics include `phi` and
`mi_train`), `greedy(state) -> (phi, pi)`, `policy_mean(pi, norm, obs, z)`, `num_params`, and a
state with a `norm` field (the observation normaliser).
"""

from __future__ import annotations

import importlib
from typing import Any

_ALGORITHMS: dict[str, tuple[str, str]] = {
    "skillset_empowerment": ("secli.algos.skillset_empowerment", "SkillsetEmpowerment"),
    "vic": ("secli.algos.vic", "VIC"),
    "gcrl": ("secli.algos.gcrl", "GCRL"),
    "rig": ("secli.algos.rig", "RIG"),
}


SHARDED = ("skillset_empowerment",)
"""Methods that take a device `mesh` and shard their per-coordinate work over it."""


def make_algorithm(env: Any, env_params: Any, hp: Any, mesh: Any = None) -> Any:
    """The algorithm of method config `hp` (its `id` picks the class) for one environment.

    `mesh` (a 1-D `jax.sharding.Mesh` with axis "p") is passed to the methods in `SHARDED`.
    """
    module, name = _ALGORITHMS[hp.id]
    cls = getattr(importlib.import_module(module), name)
    return cls(env, env_params, hp, mesh) if hp.id in SHARDED else cls(env, env_params, hp)
