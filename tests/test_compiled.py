"""Compiled once, the same numbers: runs of different lengths share one compiled update, and the
evaluation compiles once for every checkpoint of a run, each bit for bit as the code compiled
for one case alone."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import jax
import numpy as np
import pytest

from secli.algos.skillset_empowerment import SkillsetEmpowerment
from secli.config import load_pipeline
from secli.core import evaluate as ev
from secli.run.compiled import compile_method
from secli.run.run_dir import load_skillset


@pytest.mark.slow  # compiles the update twice
def test_runs_of_any_length_share_one_update_with_the_same_bits(smoke_pipeline) -> None:
    """The decay length is a traced argument: one compiled update for train.updates = 7 and 20,
    and its states equal, update for update, those of the update compiled with the length as a
    constant (guards `π·count / T` in the schedule: XLA folds it for a constant T, which moves
    Adam's steps by an ulp at some counts, e.g. 4 and 6 of 7)."""
    cfg = load_pipeline(smoke_pipeline, ["train.updates=7"])
    shared = compile_method(cfg)
    assert shared.update_at.func is compile_method(load_pipeline(smoke_pipeline)).update_at.func
    env = cfg.env.make()
    algo = SkillsetEmpowerment(env, env.default_params, cfg.run_method)  # T = 7, a constant
    alone = jax.jit(lambda s, k, u: algo.update(s, jax.random.fold_in(k, u)))
    key = jax.random.PRNGKey(cfg.seed)
    a = b = shared.init(key)
    for update in range(7):
        a, metrics_a = shared.update_at(a, key, update)
        b, metrics_b = alone(b, key, update)
        for x, y in zip(
            jax.tree.leaves((a, metrics_a)), jax.tree.leaves((b, metrics_b)), strict=True
        ):
            np.testing.assert_array_equal(x, y, err_msg=f"update {update + 1}")


@pytest.mark.slow
def test_evaluate_compiles_once_per_run_with_the_same_bits(reference: Path) -> None:
    """Two checkpoints of a run: the evaluation compiles once for both (π, the normaliser and φ
    are arguments), and each result equals that of a policy closed over its own arrays."""
    settings = ev.EvalSettings(
        samples=128, repeats=2, posterior_hidden=(8,), max_steps=100, eval_every=50
    )
    before = ev._observed_mi._cache_size()
    for step in (10, 20):
        sk = load_skillset(reference, step)
        shared = ev.evaluate(jax.random.PRNGKey(1), sk.skillset, settings)

        def closed(obs, z, sk=sk):
            return sk.compiled.algo.policy_mean(sk.pi, sk.state.norm, obs, z[None])

        own = dataclasses.replace(sk.skillset, policy_mean=closed)
        assert ev.evaluate(jax.random.PRNGKey(1), own, settings) == shared
        assert len(set(shared.per_repeat)) == 2
    # one entry for the shared policy; one per checkpoint for the closures
    assert ev._observed_mi._cache_size() - before == 3
