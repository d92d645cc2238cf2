"""QR learning curves with keypoint networks, trained through the benchmark driver, resumable.

    python benchmarks/probes/qr_keypoint.py OUT [LABEL ...]   # no labels: every run of RUNS

Each run is a run spec of `secli reproduce`'s driver (`reproduce.run_one`): the shipped QR
pipeline for its last budget in minutes (the actors' rates decaying over the pipeline's own
`train.updates`, as the driver runs a wall-clock budget and as the recorded runs trained),
every checkpoint kept (one per 100 updates), 2 evaluation repeats, into OUT/runs/LABEL/...;
then update 0, the last checkpoint within each budget and the last one are scored
(`score_checkpoints` of `benchmarks/checkpoint_curve.py`, as its `--minutes`) into
OUT/records/qr_keypoint.jsonl, one benchmark record per checkpoint, budget = LABEL.  A run
whose training finished is not trained again; a scored checkpoint is not scored again.
`--updates N` trains N updates instead of the minutes (a smoke check); `--set` adds overrides.
Earlier records: benchmarks/results/records/curves.jsonl (`#kp-*`).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from secli.results.budgets import KEEP_ALL, NO_CAP, RunSpec
from secli.results.paper import OURS
from secli.run import reproduce

sys.path.insert(0, str(Path(__file__).parents[1]))
from checkpoint_curve import score_checkpoints  # noqa: E402  (benchmarks/checkpoint_curve.py)

RUNS = {  # label: (pipeline, seed, budgets in minutes)
    "kp-nav-s0": ("qr_nav.yaml", 0, (5, 10, 20)),
    "kp-pnp-s0": ("qr_pnp.yaml", 0, (5, 10, 20, 30)),
    "kp-nav-s1": ("qr_nav.yaml", 1, (5, 10)),
    "kp-nav-s2": ("qr_nav.yaml", 2, (5, 10)),
    "kp-pnp-s1": ("qr_pnp.yaml", 1, (30,)),
    "kp-pnp-s2": ("qr_pnp.yaml", 2, (30,)),
}


def spec_of(label: str, updates: int | None, extra: list[str]) -> RunSpec:
    """The run spec of `label`: its last budget in minutes (or `updates` updates)."""
    pipeline, _, minutes = RUNS[label]
    budget = (f"train.minutes={minutes[-1]}", NO_CAP) if updates is None else ()
    sets = (
        *budget,
        *(() if updates is None else (f"train.updates={updates}",)),
        KEEP_ALL,
        "train.checkpoint_every=100",
        "eval.repeats=2",
        *extra,
    )
    return RunSpec(pipeline.removesuffix(".yaml"), OURS, pipeline, sets)


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("out", type=Path, help="folder for the runs and records (not the shipped)")
    ap.add_argument("labels", nargs="*", help=f"runs of {', '.join(RUNS)} (default: all)")
    ap.add_argument("--updates", type=int, help="train this many updates instead of the minutes")
    ap.add_argument("--set", dest="sets", action="append", default=[], help="KEY=VALUE override")
    args = ap.parse_args()
    unknown = [label for label in args.labels if label not in RUNS]
    if unknown:
        ap.error(f"unknown runs {', '.join(unknown)}; choose from {', '.join(RUNS)}")
    reproduce.check_out(args.out)
    for label in args.labels or RUNS:
        spec = spec_of(label, args.updates, args.sets)
        seed, minutes = RUNS[label][1], RUNS[label][2]
        where = reproduce.run_dir(args.out, label, spec, seed)
        if not (where / reproduce.PROVENANCE).is_file():  # written once training is done
            reproduce.run_one(args.out, label, spec, seed)
        out = reproduce.records_file(args.out, "qr_keypoint")
        for record in score_checkpoints(where, label, out, minutes=list(minutes)):
            print(f"{label} update {record.updates}: {record.mi_nats:.3f} nats", flush=True)


if __name__ == "__main__":
    main()
