"""Sweep a PPO-trained baseline's policy learning rate by its own training-time bound.

    python benchmarks/probes/lr_sweep.py pipelines/vic_four_rooms_nav_quick.yaml --root /tmp/lr

For each rate, trains `--updates` updates (seed 0) with `secli train`'s loop into
ROOT/policy_lr-<rate>/ (resumable) and prints the mean `mi_train` (the method's own bound on
I(Z; S_n), nats) over the log lines of the last `--last` updates.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from secli.config import load_pipeline
from secli.run.jsonl import read_records
from secli.run.run_dir import CHECKPOINTS, METRICS
from secli.run.train import train


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("pipeline", help="a baseline pipeline (vic, gcrl or rig)")
    ap.add_argument("--rates", nargs="+", default=["1.0e-4", "3.0e-4", "1.0e-3", "3.0e-3"])
    ap.add_argument("--updates", type=int, default=4000, help="updates per rate")
    ap.add_argument("--last", type=int, default=500, help="average over these last updates")
    ap.add_argument("--root", type=Path, required=True, help="folder for the run directories")
    args = ap.parse_args()
    for rate in args.rates:
        sets = [f"method.policy_lr={rate}", f"train.updates={args.updates}", "train.log_every=10"]
        cfg = load_pipeline(args.pipeline, sets)
        run = args.root / f"policy_lr-{rate}"
        resume = (run / CHECKPOINTS).is_dir()
        train(cfg, run, resume=resume, force=not resume)
        logged = read_records(run / METRICS)
        bound = [r["mi_train"] for r in logged if r["update"] > args.updates - args.last]
        print(f"{args.pipeline} policy_lr={rate}: mi_train {np.mean(bound):.3f} nats")


if __name__ == "__main__":
    main()
