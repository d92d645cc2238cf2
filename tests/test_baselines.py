"""Baselines: VIC trains on its own objective and goes through the common train/eval stages."""

from __future__ import annotations

import json
from pathlib import Path

import jax
import numpy as np
from typer.testing import CliRunner

from secli.algos import make_algorithm
from secli.cli import app
from secli.config import load_pipeline

runner = CliRunner()
VIC = Path(__file__).parents[1] / "pipelines" / "vic_four_rooms_nav_quick.yaml"
SMALL = ["method.batch=32", "method.normalizer_samples=256", "method.posterior_hidden=[32]"]


def test_vic_raises_its_own_objective() -> None:
    cfg = load_pipeline(VIC, SMALL)
    env = cfg.env.make()
    algo = make_algorithm(env, env.default_params, cfg.method)
    state = algo.init(jax.random.PRNGKey(0))
    update = jax.jit(algo.update)
    bound = []
    for i in range(600):
        state, metrics = update(state, jax.random.PRNGKey(i))
        bound.append(float(metrics["mi_train"]))
    first, last = np.mean(bound[:20]), np.mean(bound[-50:])
    assert first < 0.0 < 1.0 < last, (first, last)  # no information at first (≈ -0.35 for d = 2)
    assert float(jnp_max_abs(state.policy.log_std - np.log(0.1))) < 1e-6  # std stays sigma0


def jnp_max_abs(x) -> float:
    return float(np.max(np.abs(np.asarray(x))))


def test_vic_run_trains_and_evaluates(tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    overrides = [*SMALL, "train.updates=30", "train.checkpoint_every=10", "eval.samples=512"]
    overrides += ["eval.repeats=2"]
    args = ["run", str(VIC), "--run-dir", str(run_dir), *(f"--set={o}" for o in overrides)]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    [record] = [json.loads(line) for line in (run_dir / "eval.jsonl").read_text().splitlines()]
    assert record["method"] == "vic" and record["update"] == 30
    assert np.isfinite(record["mi_nats"]) and record["phi"] == 0.0
    metrics = [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]
    assert {"mi_train", "phi", "value_loss"} <= set(metrics[-1])
