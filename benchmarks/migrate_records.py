"""One-off: convert the run files of the old benchmark harness into `Record`s.

    python benchmarks/migrate_records.py [--check]

Reads `benchmarks/results/archive/table1_runs.jsonl` (the 5000-update table) and
`benchmarks/results/archive/converged_runs.jsonl` (the converged table), and writes
`benchmarks/results/records/quick.jsonl` and `records/converged.jsonl`; the learning curves the
docs show (`CURVES`: one record per scored checkpoint, `run_dir` naming the archive file and the
curve's label) into `records/curves.jsonl` and `records/equal_compute.jsonl`, and the further
curves the figures draw into `records/figures.jsonl`; `archive/throughput.json` into
`records/bench/throughput.jsonl` (`BenchRecord`s); and the action-noise and coverage probes'
outputs (`PROBES`) into `records/probes/` (`ProbeRecord`s).  The Table 1 run files kept only
the run directory, domain, method, seed, update and Ĩ, so a migrated record has no config, no
per-repeat values and (mostly) no machine (kept where the line, or the archived curve its
`source` names, records one): `migrated_from` names the source line, the pipeline
and overrides are those the old harness (`table1.py` BUDGETS) gave that run directory name,
and `provenance.recorded_in` is the commit that added the line (`git blame`).  A curve point
or probe line keeps what its line recorded (machine, jax, training minutes, samples) and None
for the rest.  `--check` compares instead of writing (exit 1 on a difference; `recorded_in`
aside).  Files it does not
read stay in `archive/` (see its README.md).
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import re
import subprocess
import sys
from pathlib import Path

from secli.results.bench_records import BENCH_SCHEMA_VERSION, BenchRecord
from secli.results.paper import DOMAINS, OURS
from secli.results.probe_records import PROBE_SCHEMA_VERSION, ProbeRecord
from secli.results.records import EQ7, SCHEMA_VERSION, Record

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


_SOURCE = re.compile(r"^(?P<file>[\w.]+\.jsonl) label (?P<label>[\w.-]+):")


def _source_machine(note: str) -> str | None:
    """The machine the archived curve a run line's `source` names (`<file> label <label>: ...`)
    recorded, if all its lines name the same one; None otherwise (never a guess)."""
    match = _SOURCE.match(note)
    if match is None:
        return None
    rows = [json.loads(t) for t in (ARCHIVE / match["file"]).read_text().splitlines()]
    named = {r.get("machine") for r in rows if r.get("label") == match["label"]}
    return named.pop() if len(named) == 1 else None  # {None}: the curve named none


def migrate(budget: str, source: Path, blame_lines: bool = True) -> list[Record]:
    """The records of one old run file, in its line order (`recorded_in` None without
    `blame_lines`)."""
    lines = source.read_text(encoding="utf-8").splitlines()
    commits = blame(source) if blame_lines else [None] * len(lines)
    records = []
    for i, text in enumerate(lines):
        line = json.loads(text)
        pipeline, overrides = pipeline_and_overrides(budget, line)
        method = EQ7 if line["method"].endswith("(current)") else line["method"]
        note = line.get("source", "")
        repeats = 5 if "8192 x 5" in note else None
        machine = line.get("machine") or _source_machine(note)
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
                    "device": "cpu" if machine else None,
                    "machine": machine,
                    "time": None,
                    "recorded_in": commits[i],
                },
                migrated_from=f"benchmarks/results/archive/{source.name}:{i + 1}",
                note=note,
            )
        )
    return records


CURVES: dict[str, dict[str, tuple[str, ...]]] = {
    "curves": {
        "four_rooms_nav_20min.jsonl": ("phib1-s0", "phib1-s1", "phib1-s2"),
        "cpu_pipelines.jsonl": (
            "four_rooms_pnp/shipped-s0",
            "four_rooms_pnp/shipped-s1",
            "four_rooms_pnp/shipped-s2",
            "vic-s0-minutes-scale-1.896",
            "vic-s0-minutes-scale-1.698",
            "gcrl-s0-minutes-scale-1.698",
            "gcrl-s0-minutes-scale-1.141",
        ),
        "mountain_car_probes.jsonl": (
            "coords48-100k-s0",
            "coords48-100k-s1",
            "coords48-100k-s2",
            "converged-current-s1-k48",
        ),
        "qr_keypoint.jsonl": (
            "kp-nav-s0",
            "kp-nav-s1",
            "kp-nav-s2",
            "kp-pnp-s0-train",
            "kp-pnp-s1",
            "kp-pnp-s2",
        ),
    },
    "equal_compute": {
        "cpu_pipelines.jsonl": ("current-60k-s0", "current-60k-s1", "current-60k-s2"),
    },
    "figures": {
        "baselines.jsonl": (
            "four_rooms_nav/vic-s0",
            "four_rooms_nav/gcrl-s0",
            "four_rooms_pnp/gcrl-s0",
        ),
        "four_rooms_nav_20min.jsonl": ("decay80000-s0-idle",),
        "cpu_pipelines.jsonl": ("mountain_car/shipped-s0",),
        "mountain_car_probes.jsonl": ("converged-current-s0-k48",),
    },
}
"""Per records file (its `budget`), the archived curves it holds: archive file -> labels
(`env/label` where one label names curves of several domains).  `figures` holds the curves only
`benchmarks/plot_curves.py` draws (no docs table renders them)."""
REEVALUATIONS = {
    "equal_compute": ("four_rooms_pnp_eval_32768.jsonl", ("converged/", "current-60k")),
}
"""Re-evaluations of finished runs with more samples: file, and the run directories it keeps."""
_MINUTES_SCALE = re.compile(r"minutes-scale-(?P<scale>[\d.]+)")
_SEED = re.compile(r"-s(?P<seed>\d+)(?:-|$)")


def _seed(line: dict) -> int:
    """The training seed: the label's or run directory's `-sN`, else `seed` (which some lines
    with an eval protocol, `samples`, use for the evaluation's seed; `secli eval`'s output,
    with a `checkpoint`, always does)."""
    match = _SEED.search(line.get("label") or Path(line.get("run_dir", "")).name)
    if match is None:
        return line["seed"]
    if "samples" not in line and line["seed"] != int(match["seed"]):
        raise ValueError(f"seed {line['seed']} disagrees with {line.get('label')!r}")
    return int(match["seed"])


@functools.cache
def _no_information(domain: str) -> float:
    """The no-information reading of `domain` as the Table 1 run files hold it (it depends on
    the skill dimension only)."""
    rows = migrate("quick", ARCHIVE / SOURCES["quick"], blame_lines=False)
    rows += migrate("converged", ARCHIVE / SOURCES["converged"], blame_lines=False)
    [value] = {r.no_information_nats for r in rows if r.domain == domain}
    return value


def _provenance(line: dict, commit: str) -> dict:
    """What an archived line says about its machine (the old scripts ran on CPU only)."""
    machine = line.get("machine")
    return {
        "secli_version": None,
        "git_commit": None,
        "jax": line.get("jax"),
        "jaxlib": None,
        "device": "cpu" if machine else None,
        "machine": machine,
        "time": line.get("time"),
        "recorded_in": commit,
    }


def _pipeline(name: str) -> str:
    return Path(name).name.removesuffix(".yaml") + ".yaml"


def curve_record(budget: str, source: Path, i: int, line: dict, commit: str) -> Record:
    """One archived curve point (or re-evaluation) as a `Record`."""
    domain = line.get("env") or Path(line["pipeline"]).name.removesuffix(".yaml")
    overrides = list(line.get("overrides", []))
    current = line.get("posterior") == "current" or "current" in line.get("run_dir", "")
    if current and "method.posterior=current" not in overrides:
        overrides.append("method.posterior=current")
    method = line.get("method") or OURS
    method = EQ7 if method == OURS and current else method
    label = line.get("label")
    run_dir = f"archive/{source.name}#{label}" if label else line["run_dir"]
    repeats = line.get("per_repeat")
    minutes = line.get("train_minutes")
    scale = _MINUTES_SCALE.search(label or "")
    note = f"wall clock scaled by the day's speed reference: {scale['scale']}x" if scale else ""
    return Record(
        version=SCHEMA_VERSION,
        budget=budget,
        domain=domain,
        method=method,
        seed=_seed(line),
        pipeline=_pipeline(line.get("pipeline") or line["name"]),
        overrides=overrides,
        config=None,
        config_hash=None,
        updates=line["update"],
        train_wall_s=None if minutes is None else 60.0 * minutes,
        eval={
            "samples": line.get("samples"),
            "repeats": line.get("repeats"),
            "seed": line.get("eval_seed", line["seed"] if "checkpoint" in line else None),
            "checkpoint_update": line["update"],
        },
        mi_nats=line["mi_nats"],
        mi_stderr=line.get("mi_stderr"),
        per_repeat=repeats,
        no_information_nats=line.get("no_information_nats", _no_information(domain)),
        run_dir=run_dir,
        provenance=_provenance(line, commit),
        migrated_from=f"benchmarks/results/archive/{source.name}:{i + 1}",
        note=note,
    )


def migrate_curves(budget: str) -> list[Record]:
    """The records of `CURVES[budget]` and `REEVALUATIONS[budget]`, in archive line order."""
    out = []
    for name, labels in CURVES[budget].items():
        source = ARCHIVE / name
        commits = blame(source)
        for i, text in enumerate(source.read_text(encoding="utf-8").splitlines()):
            line = json.loads(text)
            if "update" in line and (
                line.get("label") in labels or f"{line.get('env')}/{line.get('label')}" in labels
            ):
                out.append(curve_record(budget, source, i, line, commits[i]))
    if budget in REEVALUATIONS:
        name, keep = REEVALUATIONS[budget]
        source = ARCHIVE / name
        commits = blame(source)
        for i, text in enumerate(source.read_text(encoding="utf-8").splitlines()):
            line = json.loads(text)
            if any(k in line["run_dir"] for k in keep):
                out.append(curve_record(budget, source, i, line, commits[i]))
    return out


def migrate_throughput() -> list[BenchRecord]:
    """archive/throughput.json's rows (four_rooms_nav, one hidden layer per policy size)."""
    source = ARCHIVE / "throughput.json"
    data = json.loads(source.read_text(encoding="utf-8"))
    commit = subprocess.run(
        ["git", "log", "-1", "--format=%H", "--", str(source.relative_to(ROOT))],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    line = {"machine": data["machine"], "jax": data["jax"]}
    return [
        BenchRecord(
            version=BENCH_SCHEMA_VERSION,
            domain="four_rooms_nav",
            pipeline="four_rooms_nav_quick.yaml",
            overrides=row["overrides"],
            posterior=row["posterior"],
            num_params=row["num_params"],
            compile_s=row["compile_s"],
            ms_per_update=row["ms_per_update"],
            rollouts_per_s=row["rollouts_per_s"],
            flops_per_update=row["flops_per_update"],
            flops_per_s=row["flops_per_s"],
            matmul_flops_per_s=data["matmul_flops_per_s"],
            provenance={**_provenance(line, commit), "device": "; ".join(data["devices"])},
            migrated_from=f"benchmarks/results/archive/throughput.json:rows[{i}]",
        )
        for i, row in enumerate(data["rows"])
    ]


PROBES = {
    "action_noise": ("mountain_car_action_noise.jsonl", "qr_action_noise.jsonl"),
    "coverage": ("mountain_car_coverage.jsonl",),
}
"""Per probe (records/probes/<probe>.jsonl), the archive files of its earlier outputs."""
_PARAMS = {
    "action_noise": ("sigma0", "trained_sigma0", "samples"),
    "coverage": ("samples", "bins", "reach_sigmas"),
}
"""The keys of an archived probe line that are what the probe was asked (the rest it measured,
`run_dir` and `update` aside)."""


def _run_of(run_dir: str) -> tuple[str, str, int | None]:
    """(domain, method, seed) a probed run directory's name gives: `<domain>[-...][-sN]`."""
    name = Path(run_dir).name
    [domain] = [d for d in DOMAINS if name == d or name.startswith(f"{d}-")]
    seed = _SEED.search(name)
    method = EQ7 if "-current" in name else OURS
    return domain, method, None if seed is None else int(seed["seed"])


def migrate_probes(probe: str) -> list[ProbeRecord]:
    """The archived outputs of `probe` as `ProbeRecord`s, in file and line order."""
    out = []
    for name in PROBES[probe]:
        source = ARCHIVE / name
        commits = blame(source)
        for i, text in enumerate(source.read_text(encoding="utf-8").splitlines()):
            line = json.loads(text)
            domain, method, seed = _run_of(line["run_dir"])
            skip = {"run_dir", "update", *_PARAMS[probe]}
            out.append(
                ProbeRecord(
                    version=PROBE_SCHEMA_VERSION,
                    probe=probe,
                    domain=domain,
                    method=method,
                    seed=seed,
                    run_dir=line["run_dir"],
                    updates=line["update"],
                    config=None,
                    config_hash=None,
                    params={k: line[k] for k in _PARAMS[probe] if k in line},
                    measures={k: v for k, v in line.items() if k not in skip},
                    provenance=_provenance(line, commits[i]),
                    migrated_from=f"benchmarks/results/archive/{name}:{i + 1}",
                )
            )
    return out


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
    outputs = {RECORDS / f"{b}.jsonl": migrate(b, ARCHIVE / name) for b, name in SOURCES.items()}
    outputs |= {RECORDS / f"{b}.jsonl": migrate_curves(b) for b in CURVES}
    outputs[RECORDS / "bench" / "throughput.jsonl"] = migrate_throughput()
    outputs |= {RECORDS / "probes" / f"{p}.jsonl": migrate_probes(p) for p in PROBES}
    for out, rows in outputs.items():
        text = "".join(json.dumps(dataclasses.asdict(r)) + "\n" for r in rows)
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
