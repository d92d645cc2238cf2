"""Sweep a PPO-trained baseline's policy learning rate by its own training-time bound.

    python benchmarks/probes/lr_sweep.py vic_four_rooms_nav_quick.yaml --root /tmp/lr

For each rate, trains `--updates` updates (seed 0) through the benchmark driver (`secli
reproduce`'s run spec: ROOT/runs/lr_sweep-policy_lr-<rate>/..., resumable; a rate already
recorded is not trained again), appends its benchmark record (held-out Ĩ of the last
checkpoint) to ROOT/records/, and prints the mean `mi_train` (the method's own bound on
I(Z; S_n), nats) over the log lines of the last `--last` updates.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from secli.config import load_pipeline
from secli.results import records
from secli.results.budgets import RunSpec
from secli.results.jsonl import read_records
from secli.run import reproduce
from secli.run.run_dir import METRICS


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("pipeline", help="a baseline pipeline of pipelines/ (vic, gcrl or rig)")
    ap.add_argument("--rates", nargs="+", default=["1.0e-4", "3.0e-4", "1.0e-3", "3.0e-3"])
    ap.add_argument("--updates", type=int, default=4000, help="updates per rate")
    ap.add_argument("--last", type=int, default=500, help="average over these last updates")
    ap.add_argument("--root", type=Path, required=True, help="folder for the runs and records")
    args = ap.parse_args()
    name = Path(args.pipeline).name
    cfg = load_pipeline(reproduce.PIPELINES / name)
    for rate in args.rates:
        sets = (f"method.policy_lr={rate}", f"train.updates={args.updates}", "train.log_every=10")
        spec = RunSpec(domain=cfg.env.id, method=cfg.method.id, pipeline=name, overrides=sets)
        budget = f"lr_sweep-policy_lr-{rate}"
        done = records.read(reproduce.records_file(args.root, budget))
        record = done[-1] if done else reproduce.run_one(args.root, budget, spec, seed=0)
        if not done:
            records.append(reproduce.records_file(args.root, budget), record)
        logged = read_records(reproduce.run_dir(args.root, budget, spec, 0) / METRICS)
        bound = [r["mi_train"] for r in logged if r["update"] > args.updates - args.last]
        print(
            f"{name} policy_lr={rate}: mi_train {np.mean(bound):.3f} nats,"
            f" held-out {record.mi_nats:.3f} nats"
        )


if __name__ == "__main__":
    main()
