"""Score the kept checkpoints of a `secli train` run: a learning curve by update count.

    secli train pipelines/four_rooms_nav_quick.yaml --set train.updates=80000 \
        --set train.checkpoint_every=10000 --set train.keep=10 --run-dir /tmp/nav
    python benchmarks/checkpoint_curve.py /tmp/nav --label decay-s0 \
        --out benchmarks/results/four_rooms_nav_20min.jsonl

`--minutes 5 10 20` scores only update 0, the last checkpoint within each mark and the last one.
Each checkpoint is scored by the run's evaluation protocol (`secli eval RUN --step N`, which
also appends to RUN/eval.jsonl) and one line per checkpoint, in `train_eval.py`'s format, is
appended to --out.  Training minutes and ms/update come from the run's metrics.jsonl: they are
the run's own wall clock, so they mean something only if the run had the machine to itself.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from types import SimpleNamespace

from train_eval import append_line, curve_line

from secli.config import load_pipeline
from secli.run.checkpoint import Checkpoints
from secli.run.evaluate import evaluate_run
from secli.run.jsonl import read_records
from secli.run.run_dir import CHECKPOINTS, CONFIG, METRICS


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("--label", default="")
    ap.add_argument("--out", required=True)
    ap.add_argument("--repeats", type=int, help="evaluation repeats (default: the run's eval)")
    ap.add_argument(
        "--minutes",
        type=float,
        nargs="+",
        help="score only update 0, the last checkpoint within each of these training minutes,"
        " and the last checkpoint (default: every kept checkpoint)",
    )
    args = ap.parse_args()
    cfg = load_pipeline(args.run_dir / CONFIG)
    wall = {0: 0.0} | {r["update"]: r["wall_s"] for r in read_records(args.run_dir / METRICS)}
    with Checkpoints(args.run_dir / CHECKPOINTS) as ckpt:
        steps = ckpt.steps()
    if args.minutes:
        steps = sorted({0, steps[-1]} | {_last_within(steps, wall, 60 * m) for m in args.minutes})
    previous = None
    for step in steps:
        r = evaluate_run(args.run_dir, step=step, repeats=args.repeats)
        seconds = wall[max(u for u in wall if u <= step)]  # the last log line at or before it
        ms = None
        if previous is not None and step in wall:
            ms = 1000 * (seconds - wall[previous]) / (step - previous)
        keys = ("mi_nats", "mi_stderr", "mi_underlying_nats", "phi")
        result = SimpleNamespace(**{k: r[k] for k in keys})
        append_line(args.out, curve_line(cfg, cfg.name, args.label, [], step, seconds, result, ms))
        previous = step if step in wall else previous


def _last_within(steps: list[int], wall: dict[int, float], seconds: float) -> int:
    """The last checkpoint whose update was logged within `seconds` of training (0 if none)."""
    return max((s for s in steps if s in wall and wall[s] <= seconds), default=0)


if __name__ == "__main__":
    main()
