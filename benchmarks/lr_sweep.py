"""Sweep a PPO-trained baseline's policy learning rate by its own training-time bound.

    python benchmarks/lr_sweep.py pipelines/vic_four_rooms_nav_quick.yaml

For each rate, trains `--updates` updates (seed 0) in-process and prints the mean `mi_train`
(the method's own bound on I(Z; S_n), nats) over the last `--last` updates.
"""

from __future__ import annotations

import argparse

import jax
import numpy as np

from secli.algos import make_algorithm
from secli.config import load_pipeline


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("pipeline")
    ap.add_argument("--rates", nargs="+", default=["1.0e-4", "3.0e-4", "1.0e-3", "3.0e-3"])
    ap.add_argument("--updates", type=int, default=4000)
    ap.add_argument("--last", type=int, default=500)
    args = ap.parse_args()
    for rate in args.rates:
        cfg = load_pipeline(args.pipeline, [f"method.policy_lr={rate}"])
        env = cfg.env.make()
        algo = make_algorithm(env, env.default_params, cfg.method)
        state = jax.jit(algo.init)(jax.random.PRNGKey(cfg.seed))
        update = jax.jit(algo.update)
        bound = []
        for i in range(args.updates):
            state, metrics = update(state, jax.random.PRNGKey(i))
            bound.append(float(metrics["mi_train"]))
        print(f"{args.pipeline} policy_lr={rate}: mi_train {np.mean(bound[-args.last :]):.3f} nats")


if __name__ == "__main__":
    main()
