"""The paper's Table 1 on this machine: every (domain, method) over several seeds.

    python benchmarks/table1.py --seeds 0 1 2 [--only four_rooms_nav ...] [--methods vic ...]

Each run trains in `checkpoints/table1/<pipeline>[-<budget>][-current]-s<seed>/` (budgets:
`DOMAINS`) and is scored by the common protocol (`secli eval`).  Its result is appended to
`benchmarks/results/table1_runs.jsonl` (committed), and `secli report`'s aggregation over every
line there writes `benchmarks/results/table1.{md,json}`.  Resumable, also on a fresh machine: a
run already in table1_runs.jsonl is skipped, an evaluated run directory is recorded, a partly
trained one resumes from its latest checkpoint.  It takes hours on 2 cores (the QR runs
dominate: 10 or 30 minutes each, plus the evaluations).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
from pathlib import Path

from secli.config import load_pipeline
from secli.run import report
from secli.run.evaluate import evaluate_run
from secli.run.jsonl import read_records
from secli.run.run_dir import CHECKPOINTS, EVALS
from secli.run.train import train

ROOT = Path(__file__).parents[1]
# Budgets: the four-rooms runs train their quick pipeline's `train.updates`; the QR runs train for
# equal wall clock (`train.minutes`; 10 on qr_nav, 30 on qr_pnp), Skillset Empowerment with its
# shipped pipeline and the baselines with theirs, all with the same keypoint networks.
_NO_CAP = "train.updates=100000000"  # the minutes stop the run
DOMAINS = [  # (domain, baseline, Skillset Empowerment's pipeline, budget overrides, run tag)
    ("four_rooms_nav", "gcrl", "four_rooms_nav_quick.yaml", [], ""),
    ("four_rooms_pnp", "gcrl", "four_rooms_pnp_quick.yaml", [], ""),
    ("qr_nav", "rig", "qr_nav.yaml", ["train.minutes=10", _NO_CAP], "-10min"),
    ("qr_pnp", "rig", "qr_pnp.yaml", ["train.minutes=30", _NO_CAP], "-30min"),
]
# (method, pipeline, --set overrides, run tag): the methods of the paper's Table 1 plus the eq. 7
# ablation.
RUNS = [
    (method, pipeline, [*overrides, *budget], tag + suffix)
    for domain, baseline, ours, budget, tag in DOMAINS
    for method, pipeline, overrides, suffix in [
        ("skillset_empowerment", ours, [], ""),
        ("current", ours, ["method.posterior=current"], "-current"),
        ("vic", f"vic_{domain}_quick.yaml", [], ""),
        (baseline, f"{baseline}_{domain}_quick.yaml", [], ""),
    ]
]


def _own_schedule(path: Path, overrides: list[str]) -> list[str]:
    """A wall-clock run lifts `train.updates` (`_NO_CAP`); its actor-rate schedule keeps the
    length of the pipeline's own `train.updates` (`actor_lr_decay: updates`)."""
    own = load_pipeline(path)
    if _NO_CAP in overrides and getattr(own.method, "actor_lr_decay", None) == "updates":
        return [f"method.actor_lr_decay={own.train.updates}"]
    return []


def _read_results(path: Path) -> dict[str, report.RunResult]:
    """The recorded runs, by run directory name."""
    return {Path(r["run_dir"]).name: report.RunResult(**r) for r in read_records(path)}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--only", nargs="+", help="domains to run (default: all)")
    ap.add_argument(
        "--methods",
        nargs="+",
        choices=["skillset_empowerment", "current", "vic", "gcrl", "rig"],
        help="methods to run (default: all; `current` is the eq. 7 ablation)",
    )
    ap.add_argument("--root", type=Path, default=ROOT / "checkpoints" / "table1")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "table1")
    args = ap.parse_args()
    runs_file = args.out.with_name("table1_runs.jsonl")
    runs_file.parent.mkdir(parents=True, exist_ok=True)
    for method, pipeline, overrides, tag in RUNS:
        if args.methods and method not in args.methods:
            continue
        for seed in args.seeds:
            path = ROOT / "pipelines" / pipeline
            cfg = load_pipeline(path, [*overrides, *_own_schedule(path, overrides), f"seed={seed}"])
            if args.only and cfg.env.id not in args.only:
                continue
            run_dir = args.root / f"{Path(pipeline).stem}{tag}-s{seed}"
            if run_dir.name in _read_results(runs_file):  # reread: another process may add
                continue
            resume = (run_dir / CHECKPOINTS).is_dir()
            trained = train(cfg, run_dir, resume=resume, force=not resume)  # quick if finished
            if trained.update not in {r["update"] for r in read_records(run_dir / EVALS)}:
                evaluate_run(run_dir)
            (result,) = report.collect([run_dir])
            print(f"{run_dir.name}: {result.mi_nats:.3f} nats", flush=True)
            with runs_file.open("a", encoding="utf-8") as f:
                where = os.path.relpath(run_dir, ROOT)  # no machine-specific prefix in the repo
                f.write(json.dumps({**dataclasses.asdict(result), "run_dir": where}) + "\n")
    groups = report.aggregate(_read_results(runs_file).values())
    args.out.with_suffix(".md").write_text(report.to_markdown(groups), encoding="utf-8")
    records = report.to_records(groups)
    args.out.with_suffix(".json").write_text(json.dumps(records, indent=1) + "\n")
    print(report.to_markdown(groups))


if __name__ == "__main__":
    main()
