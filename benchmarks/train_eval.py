"""Train for a wall-clock budget and score the skillset with the evaluation protocol at marks.

    python benchmarks/train_eval.py pipelines/four_rooms_nav_quick.yaml --minutes 1 5 \
        --set seed=1 --label seed1 --out benchmarks/results/four_rooms_nav.jsonl

Training time excludes the time spent evaluating (the clock is paused), and includes the first
update's compile.  Appends one JSON line per mark to --out, with the machine named.  Run one
benchmark at a time: two side by side on this 2-core machine each run about 2.5x slower.
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import jax

from secli.algos import make_algorithm
from secli.config import load_pipeline
from secli.core.evaluate import evaluate
from secli.run.evaluate import eval_settings
from secli.run.machine import describe_machine


def curve_line(
    cfg: Any,
    pipeline: str,
    label: str,
    overrides: list[str],
    update: int,
    train_s: float,
    result: Any,
    ms_per_update: float | None,
) -> dict[str, Any]:
    """One learning-curve line: the run, its update and training seconds, and the evaluation
    `result` (anything with mi_nats, mi_stderr and phi), with this machine named."""
    return {
        "pipeline": pipeline,
        "label": label,
        "overrides": overrides,
        "env": cfg.env.id,
        "method": cfg.method.id,
        "posterior": getattr(cfg.method, "posterior", None),
        "seed": cfg.seed,
        "update": update,
        "train_minutes": train_s / 60,
        "mi_nats": result.mi_nats,
        "mi_stderr": result.mi_stderr,
        "mi_underlying_nats": getattr(result, "mi_underlying_nats", None),
        "phi": result.phi,
        "ms_per_update": ms_per_update,
        "machine": describe_machine(),
        "jax": jax.__version__,
    }


def append_line(path: str, line: dict[str, Any]) -> None:
    """Print `line` and append it to the JSON-lines file `path`."""
    print(json.dumps(line), flush=True)
    with open(path, "a") as f:
        f.write(json.dumps(line) + "\n")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("pipeline")
    ap.add_argument("--minutes", type=float, nargs="+", default=[5.0])
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    ap.add_argument("--label", default="")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    cfg = load_pipeline(args.pipeline, args.overrides)
    env = cfg.env.make()
    algo = make_algorithm(env, env.default_params, cfg.run_method)
    settings = eval_settings(cfg, env, cfg.eval.samples, cfg.eval.repeats)

    def score(state):
        phi, pi = algo.greedy(state)

        def policy_mean(o, z):
            return algo.policy_mean(pi, state.norm, o, z[None])

        return evaluate(
            jax.random.PRNGKey(12345),
            env,
            env.default_params,
            policy_mean,
            phi,
            cfg.method.sigma0,
            cfg.method.skill_dim,
            settings,
        )

    def record(update, train_s, state, ms):
        r = score(state)
        line = curve_line(cfg, args.pipeline, args.label, args.overrides, update, train_s, r, ms)
        append_line(args.out, {**line, "num_params": algo.num_params})

    state = jax.jit(algo.init)(jax.random.PRNGKey(cfg.seed))
    record(0, 0.0, state, None)
    update_fn = jax.jit(algo.update)
    base = jax.random.PRNGKey(cfg.seed)
    train_s, update, marks = 0.0, 0, sorted(args.minutes)
    for mark in marks:
        start, start_update = time.perf_counter(), update
        while train_s + time.perf_counter() - start < mark * 60:
            for _ in range(50):
                state, _ = update_fn(state, jax.random.fold_in(base, update))
                update += 1
            jax.block_until_ready(state)
        elapsed = time.perf_counter() - start
        train_s += elapsed
        record(update, train_s, state, 1000 * elapsed / max(update - start_update, 1))


if __name__ == "__main__":
    main()
