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
import os
import platform
import time

import jax

from secli.algos import make_algorithm
from secli.config import load_pipeline
from secli.evaluate import EvalSettings, evaluate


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
    algo = make_algorithm(env, env.default_params, cfg.method)
    settings = EvalSettings(samples=cfg.eval.samples, repeats=cfg.eval.repeats)
    machine = f"{platform.machine()} {os.cpu_count()} cores, {platform.processor() or 'cpu'}"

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
        line = {
            "pipeline": args.pipeline,
            "label": args.label,
            "overrides": args.overrides,
            "env": cfg.env.id,
            "method": cfg.method.id,
            "posterior": getattr(cfg.method, "posterior", None),
            "seed": cfg.seed,
            "num_params": algo.num_params,
            "update": update,
            "train_minutes": train_s / 60,
            "mi_nats": r.mi_nats,
            "mi_stderr": r.mi_stderr,
            "phi": r.phi,
            "ms_per_update": ms,
            "machine": machine,
            "jax": jax.__version__,
        }
        print(json.dumps(line), flush=True)
        with open(args.out, "a") as f:
            f.write(json.dumps(line) + "\n")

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
