"""The paper's Table 1 on this machine: every (domain, method) over several seeds.

    python benchmarks/table1.py --seeds 0 1 2 [--only four_rooms_nav ...] [--methods vic ...]
    python benchmarks/table1.py --budget converged --seeds 0 [--only ...] [--methods ...]

Two budgets (`BUDGETS`).  `table1`: the four-rooms runs train their quick pipeline's
`train.updates`; the QR runs train for equal wall clock.  `converged`: the low-dimensional
domains with their shipped CPU pipelines (`pipelines/<domain>.yaml`, trained to their own
`train.updates`), the eq. 7 ablation at the same updates, and the baselines for 20 or 30
minutes of wall clock; every checkpoint is kept, so `checkpoint_curve.py` can score the curve
afterwards.

Each run trains in `checkpoints/<budget>/<pipeline>[-<tag>][-current]-s<seed>/` and is scored by
the common protocol (`secli eval`).  Its result is appended to
`benchmarks/results/<budget>_runs.jsonl` (committed), and `secli report`'s aggregation over every
line there writes `benchmarks/results/<budget>.json` and that budget's table in
`benchmarks/results/table1.md`, which holds one table per budget (`--render` rewrites them and
trains nothing).  Resumable, also on a fresh machine: a run already recorded is skipped, an
evaluated run directory is recorded, a partly trained one resumes from its latest checkpoint.
Hours on 2 cores.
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
from secli.run.machine import describe_machine
from secli.run.run_dir import CHECKPOINTS, EVALS
from secli.run.train import train

ROOT = Path(__file__).parents[1]
_NO_CAP = "train.updates=100000000"  # the minutes stop the run
_KEEP_ALL = "train.keep=1000"  # every checkpoint stays, for the learning curve


def _minutes(m: float) -> list[str]:
    """Overrides for a run of `m` minutes of training, whatever its `train.updates`."""
    return [f"train.minutes={m:g}", _NO_CAP]


def _converged(domain: str, baselines: list[str], minutes: float, baseline_every: int) -> tuple:
    """A converged-budget row: the shipped `<domain>.yaml` to its own length, the baselines for
    `minutes` with a checkpoint every `baseline_every` updates; every checkpoint kept."""
    baseline_set = [_KEEP_ALL, f"train.checkpoint_every={baseline_every}", *_minutes(minutes)]
    return (domain, baselines, f"{domain}.yaml", [_KEEP_ALL], baseline_set, "")


# Per budget: (domain, baselines, Skillset Empowerment's pipeline, its overrides, the baselines'
# overrides, run tag).  Table 1: the four-rooms runs train their quick pipeline's `train.updates`;
# the QR runs train for equal wall clock (10 minutes on qr_nav, 30 on qr_pnp), all with the same
# keypoint networks.  Converged: the shipped CPU pipelines to their own length (about 20, 25 and
# 16 minutes here), the baselines for 20, 30 and 20 minutes; GCRL needs a reachable-goal map,
# which mountain car does not define.
BUDGETS = {
    "table1": [
        ("four_rooms_nav", ["vic", "gcrl"], "four_rooms_nav_quick.yaml", [], [], ""),
        ("four_rooms_pnp", ["vic", "gcrl"], "four_rooms_pnp_quick.yaml", [], [], ""),
        ("qr_nav", ["vic", "rig"], "qr_nav.yaml", _minutes(10), _minutes(10), "-10min"),
        ("qr_pnp", ["vic", "rig"], "qr_pnp.yaml", _minutes(30), _minutes(30), "-30min"),
    ],
    "converged": [
        _converged("four_rooms_nav", ["vic", "gcrl"], minutes=20, baseline_every=60000),
        _converged("four_rooms_pnp", ["vic", "gcrl"], minutes=30, baseline_every=60000),
        _converged("mountain_car", ["vic"], minutes=20, baseline_every=20000),
    ],
}
# The heading of each budget's table in table1.md (every budget of BUDGETS has one).
TITLES = {
    "table1": "Table 1 budgets: 5000 updates on the four-rooms domains (quick pipelines), equal"
    " wall clock on QR",
    "converged": "Converged budgets: the shipped CPU pipelines to their own length, the eq. 7"
    " ablation for the same updates, the baselines for 20 or 30 minutes",
}
METHODS = ["skillset_empowerment", "current", "vic", "gcrl", "rig"]


def runs(budget: str) -> list[tuple[str, str, list[str], str]]:
    """(method, pipeline, --set overrides, run tag) of every run of `budget`: the methods of the
    paper's Table 1 plus the eq. 7 ablation (`current`, Skillset Empowerment's pipeline)."""
    return [
        (method, pipeline, overrides, tag + suffix)
        for domain, baselines, ours, our_set, their_set, tag in BUDGETS[budget]
        for method, pipeline, overrides, suffix in [
            ("skillset_empowerment", ours, our_set, ""),
            ("current", ours, [*our_set, "method.posterior=current"], "-current"),
            *((b, f"{b}_{domain}_quick.yaml", their_set, "") for b in baselines),
        ]
    ]


def _scaled(overrides: list[str], scale: float) -> list[str]:
    """`overrides` with each `train.minutes` budget multiplied by `scale`."""
    key = "train.minutes="
    return [f"{key}{float(o[len(key) :]) * scale:g}" if o.startswith(key) else o for o in overrides]


def _own_schedule(path: Path, overrides: list[str]) -> list[str]:
    """A wall-clock run lifts `train.updates` (`_NO_CAP`); its actor-rate schedule keeps the
    length of the pipeline's own `train.updates` (`actor_lr_decay: updates`)."""
    own = load_pipeline(path)
    if _NO_CAP in overrides and getattr(own.method, "actor_lr_decay", None) == "updates":
        return [f"method.actor_lr_decay={own.train.updates}"]
    return []


def write_tables(results: Path) -> str:
    """Rewrite `results/<budget>.json` and `results/table1.md` (one table per budget) from each
    budget's recorded runs in `results/<budget>_runs.jsonl`; returns the markdown."""
    sections = []
    for budget in BUDGETS:
        runs_file = results / f"{budget}_runs.jsonl"
        if not runs_file.exists():
            continue
        groups = report.aggregate(_read_results(runs_file).values())
        records = json.dumps(report.to_records(groups), indent=1)
        (results / f"{budget}.json").write_text(records + "\n", encoding="utf-8")
        sections.append(f"## {TITLES[budget]}\n\n{report.to_markdown(groups)}")
    markdown = "\n".join(sections)
    (results / "table1.md").write_text(markdown, encoding="utf-8")
    return markdown


def _read_results(path: Path) -> dict[str, report.RunResult]:
    """The recorded runs, by run directory name (the machine each was finished on dropped)."""
    fields = {f.name for f in dataclasses.fields(report.RunResult)}
    return {
        Path(r["run_dir"]).name: report.RunResult(**{k: r[k] for k in fields & r.keys()})
        for r in read_records(path)
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--only", nargs="+", help="domains to run (default: all)")
    ap.add_argument(
        "--methods",
        nargs="+",
        choices=METHODS,
        help="methods to run (default: all; `current` is the eq. 7 ablation)",
    )
    ap.add_argument("--budget", choices=sorted(BUDGETS), default="table1")
    ap.add_argument("--root", type=Path, help="run directories (default: checkpoints/<budget>)")
    ap.add_argument(
        "--results",
        type=Path,
        default=ROOT / "benchmarks" / "results",
        help="where the runs files and the tables are (default: benchmarks/results)",
    )
    ap.add_argument("--render", action="store_true", help="rewrite the tables; train nothing")
    ap.add_argument(
        "--minutes-scale",
        type=float,
        default=1.0,
        help="multiply every wall-clock budget: this machine's ms per update of a reference"
        " pipeline today over the one recorded when the budgets were set (a slow day gets more"
        " minutes, so a baseline gets the same compute)",
    )
    args = ap.parse_args()
    root = args.root or ROOT / "checkpoints" / args.budget
    runs_file = args.results / f"{args.budget}_runs.jsonl"
    runs_file.parent.mkdir(parents=True, exist_ok=True)
    for method, pipeline, overrides, tag in [] if args.render else runs(args.budget):
        if args.methods and method not in args.methods:
            continue
        overrides = _scaled(overrides, args.minutes_scale)
        for seed in args.seeds:
            path = ROOT / "pipelines" / pipeline
            cfg = load_pipeline(path, [*overrides, *_own_schedule(path, overrides), f"seed={seed}"])
            if args.only and cfg.env.id not in args.only:
                continue
            run_dir = root / f"{Path(pipeline).stem}{tag}-s{seed}"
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
                line = {**dataclasses.asdict(result), "run_dir": where}
                f.write(json.dumps({**line, "machine": describe_machine()}) + "\n")
    print(write_tables(args.results))


if __name__ == "__main__":
    main()
