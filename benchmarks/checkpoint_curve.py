"""Score the kept checkpoints of a run: a learning curve, one benchmark record per checkpoint.

    secli train pipelines/four_rooms_nav.yaml --set train.keep=1000 --run-dir /tmp/nav
    python benchmarks/checkpoint_curve.py /tmp/nav --name nav-curve --out curves/nav.jsonl

Each checkpoint is scored by the run's evaluation protocol (as `secli eval RUN --step N`, which
also appends to RUN/eval.jsonl; an evaluation already there is reused) and appended to --out as
one `secli.results.records.Record` (budget = --name; `score_checkpoints`, which
`probes/qr_keypoint.py` also uses).  `--minutes 5 10 20` scores only update 0, the last
checkpoint within each mark and the last one.  Training minutes come from the run's
metrics.jsonl: the run's own wall clock, meaningful only if it had the machine to itself.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from secli.config import load_pipeline
from secli.results import records
from secli.results.jsonl import read_records
from secli.run.checkpoint import Checkpoints
from secli.run.evaluate import evaluate_run
from secli.run.reproduce import PROVENANCE, score
from secli.run.run_dir import CHECKPOINTS, CONFIG, EVALS, METRICS


def score_checkpoints(
    run_dir: Path,
    name: str,
    out: Path,
    minutes: list[float] | None = None,
    samples: int | None = None,
    repeats: int | None = None,
) -> list[records.Record]:
    """Append the records of `run_dir`'s checkpoints not yet in `out` under `name`; return them.

    Every kept checkpoint, or with `minutes` only update 0, the last checkpoint within each of
    these training minutes and the last one; `samples` / `repeats` default to the run's eval."""
    wall = {0: 0.0} | {r["update"]: r["wall_s"] for r in read_records(run_dir / METRICS)}
    with Checkpoints(run_dir / CHECKPOINTS) as ckpt:
        steps = ckpt.steps()
    if minutes:
        steps = sorted({0, steps[-1]} | {_last_within(steps, wall, 60 * m) for m in minutes})
    earlier = run_dir / PROVENANCE
    made = json.loads(earlier.read_text()) if earlier.is_file() else {}
    pipeline, sets = made.get("pipeline", "unknown"), made.get("overrides", [])
    done = {r.updates for r in records.read(out) if r.budget == name}
    new = []
    for step in steps:
        if step in done:
            continue
        at = dict(samples=samples, repeats=repeats)
        if not _evaluated(run_dir, step, **at):
            evaluate_run(run_dir, step=step, **at)
        record = score(run_dir, step, name, pipeline, sets, **at)
        records.append(out, record)
        new.append(record)
    return new


def _evaluated(run_dir: Path, step: int, samples: int | None, repeats: int | None) -> bool:
    """Whether eval.jsonl has checkpoint `step` at this protocol (None: the run's eval)."""
    cfg = load_pipeline(run_dir / CONFIG)
    wanted = (samples or cfg.eval.samples, repeats or cfg.eval.repeats)
    return any(
        (r["update"], r.get("samples"), r.get("repeats")) == (step, *wanted)
        for r in read_records(run_dir / EVALS)
    )


def _last_within(steps: list[int], wall: dict[int, float], seconds: float) -> int:
    """The last checkpoint whose update was logged within `seconds` of training (0 if none)."""
    return max((s for s in steps if s in wall and wall[s] <= seconds), default=0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run_dir", type=Path, help="a run directory made by `secli train`")
    ap.add_argument("--name", required=True, help="the curve's name (the records' budget)")
    ap.add_argument("--out", type=Path, required=True, help="records file to append to")
    ap.add_argument("--samples", type=int, help="evaluation samples (default: the run's eval)")
    ap.add_argument("--repeats", type=int, help="evaluation repeats (default: the run's eval)")
    ap.add_argument(
        "--minutes",
        type=float,
        nargs="+",
        help="score only update 0, the last checkpoint within each of these training minutes,"
        " and the last checkpoint (default: every kept checkpoint)",
    )
    args = ap.parse_args()
    at = dict(minutes=args.minutes, samples=args.samples, repeats=args.repeats)
    for record in score_checkpoints(args.run_dir, args.name, args.out, **at):
        print(f"{args.run_dir} update {record.updates}: {record.mi_nats:.3f} nats", flush=True)


if __name__ == "__main__":
    main()
