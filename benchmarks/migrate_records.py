"""One-off: convert the Table 1 run files of the old benchmark harness into `Record`s.

    python benchmarks/migrate_records.py [--check]

Reads `benchmarks/results/archive/table1_runs.jsonl` (the 5000-update table) and
`benchmarks/results/archive/converged_runs.jsonl` (the converged table), and writes
`benchmarks/results/records/quick.jsonl` and `records/converged.jsonl`.  Those files kept only
the run directory, domain, method, seed, update and Ĩ, so a migrated record has no config, no
per-repeat values and (mostly) no machine: `migrated_from` names the source line, the pipeline
and overrides are those the old harness (`table1.py` BUDGETS) gave that run directory name,
and `provenance.recorded_in` is the commit that added the line (`git blame`).  `--check`
compares instead of writing (exit 1 on a difference; `recorded_in` aside).  Files it does not
read stay in `archive/` (see its README.md).
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
from pathlib import Path

from secli.run.records import EQ7, SCHEMA_VERSION, Record

ROOT = Path(__file__).parents[1]
ARCHIVE = ROOT / "benchmarks" / "results" / "archive"
RECORDS = ROOT / "benchmarks" / "results" / "records"
SOURCES = {"quick": "table1_runs.jsonl", "converged": "converged_runs.jsonl"}
_NAME = re.compile(r"^(?P<stem>.+?)(?P<minutes>-\d+min)?(?P<current>-current)?-s(?P<seed>\d+)$")
_NO_CAP = "train.updates=100000000"
# The converged baselines' wall clock (minutes) and checkpoint interval, as the old harness set.
_CONVERGED_BASELINES = {"four_rooms_nav": (20, 60000), "four_rooms_pnp": (30, 60000)}
_CONVERGED_BASELINES["mountain_car"] = (20, 20000)


def pipeline_and_overrides(budget: str, line: dict) -> tuple[str, list[str]]:
    """The pipeline file and --set overrides the old harness trained `line`'s run with."""
    run_dir = line["run_dir"]
    if "#" in run_dir:  # a learning-curve point: four_rooms_nav_20min.jsonl#phib1-s0
        return "four_rooms_nav.yaml", ["method.phi_bound=1", "train.keep=1000"]
    match = _NAME.match(Path(run_dir).name)
    if match is None:
        raise ValueError(f"unrecognised run directory {run_dir!r}")
    stem = match["stem"]
    if "coords48-100k" in stem:  # the mountain-car probe runs: the shipped pipeline's training
        return "mountain_car.yaml", [
            "method.coordinates_per_update=48",
            "train.updates=100000",
            "train.checkpoint_every=10000",
            "train.keep=1000",
        ]
    baseline = stem.split("_")[0] in {"vic", "gcrl", "rig"}
    pipeline = f"{stem}.yaml"
    overrides: list[str] = []
    if match["minutes"]:
        overrides += [f"train.minutes={match['minutes'][1:-3]}", _NO_CAP]
    if budget == "converged":
        if baseline:
            minutes, every = _CONVERGED_BASELINES[line["domain"]]
            overrides += [
                "train.keep=1000",
                f"train.checkpoint_every={every}",
                f"train.minutes={minutes}",
                _NO_CAP,
            ]
        else:
            overrides.append("train.keep=1000")
    if match["current"]:
        overrides.append("method.posterior=current")
    return pipeline, overrides


def blame(path: Path) -> list[str]:
    """The commit that last wrote each line of the tracked file `path`."""
    out = subprocess.run(
        ["git", "blame", "-l", "-s", "--", str(path.relative_to(ROOT))],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    return [row.split()[0].lstrip("^") for row in out.splitlines()]


def migrate(budget: str, source: Path) -> list[Record]:
    """The records of one old run file, in its line order."""
    commits = blame(source)
    records = []
    for i, text in enumerate(source.read_text(encoding="utf-8").splitlines()):
        line = json.loads(text)
        pipeline, overrides = pipeline_and_overrides(budget, line)
        method = EQ7 if line["method"].endswith("(current)") else line["method"]
        note = line.get("source", "")
        repeats = 5 if "8192 x 5" in note else None
        records.append(
            Record(
                version=SCHEMA_VERSION,
                budget=budget,
                domain=line["domain"],
                method=method,
                seed=line["seed"],
                pipeline=pipeline,
                overrides=overrides,
                config=None,
                config_hash=None,
                updates=line["update"],
                train_wall_s=None,
                eval={
                    "samples": 8192 if repeats else None,
                    "repeats": repeats,
                    "seed": 0,
                    "checkpoint_update": line["update"],
                },
                mi_nats=line["mi_nats"],
                mi_stderr=None,
                per_repeat=None,
                no_information_nats=line["no_information_nats"],
                run_dir=line["run_dir"],
                provenance={
                    "secli_version": None,
                    "git_commit": None,
                    "jax": None,
                    "jaxlib": None,
                    "device": "cpu" if "machine" in line else None,
                    "machine": line.get("machine"),
                    "time": None,
                    "recorded_in": commits[i],
                },
                migrated_from=f"benchmarks/results/archive/{source.name}:{i + 1}",
                note=note,
            )
        )
    return records


def _comparable(text: str) -> list[dict]:
    """The records of `text` without `provenance.recorded_in`, which a history rewrite (a
    squash or rebase) changes."""
    rows = [json.loads(line) for line in text.splitlines()]
    for row in rows:
        row["provenance"].pop("recorded_in", None)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="compare with the records; write none")
    args = ap.parse_args()
    differ = False
    for budget, name in SOURCES.items():
        text = "".join(r.to_json() + "\n" for r in migrate(budget, ARCHIVE / name))
        out = RECORDS / f"{budget}.jsonl"
        if args.check:
            differ |= not out.is_file() or _comparable(out.read_text(encoding="utf-8")) != (
                _comparable(text)
            )
            continue
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text, encoding="utf-8")
        print(f"{out.relative_to(ROOT)}: {text.count(chr(10))} records")
    sys.exit(1 if differ else 0)


if __name__ == "__main__":
    main()
