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


def make_algorithm(env: Any, env_params: Any, hp: Any) -> Any:
    """The algorithm of method config `hp` (its `id` picks the class) for one environment."""
    module, name = _ALGORITHMS[hp.id]
    return getattr(importlib.import_module(module), name)(env, env_params, hp)
