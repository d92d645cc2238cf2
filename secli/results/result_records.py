"""Downstream and zero-shot reaching results as records: one JSON line per measured result.

A `ResultRecord` keeps one `secli hier-policy` comparison (kind `hier_policy`: the task, the
agents' final success rates and returns per PPO seed) or one `secli reach` result (kind `reach`:
its `--json` object), with the run it scored, the command that produced it and where it ran.
`secli hier-policy --record FILE` and `secli reach --record FILE` append them; the shipped
ones are `benchmarks/results/records/results/downstream.jsonl`, which docs/downstream.md and
docs/reach.md render (`secli.results.downstream_tables`).  Nothing here imports JAX.
"""

from __future__ import annotations

import dataclasses
import json
import shlex
from pathlib import Path
from typing import Any

from secli.results.jsonl import read_records
from secli.results.records import (
    PROVENANCE_KEYS,
    append_checked,
    checked,
    field_problems,
    provenance,
    read_lines,
)

RESULT_SCHEMA_VERSION = 1
KINDS = ("hier_policy", "reach")
REACH_KEYS = ("success_rate", "random_success_rate", "oracle_success_rate", "mean_distance")
HIER_KEYS = ("task", "seeds", "iterations", "primitive_steps", "skills_per_episode", "agents")


@dataclasses.dataclass(frozen=True)
class ResultRecord:
    """One measured downstream (`hier_policy`) or reaching (`reach`) result.

    `result` is, for `reach`, the `secli reach --json` object; for `hier_policy`, the summary
    (`secli.run.hier_policy`) without its training curves: per agent `success` and `return`
    (means over the seeds) and `per_seed` [{seed, success, return, train_s}].  `mi_nats` is the
    scored checkpoint's Ĩ where its run evaluated it (None otherwise).
    """

    version: int
    kind: str  # one of KINDS
    domain: str  # env.id
    method: str  # method.id of the run
    run_dir: str
    update: int  # the scored checkpoint's update
    mi_nats: float | None
    command: str  # the command line that produced the result (`command_line`)
    result: dict[str, Any]
    provenance: dict[str, Any]  # records.PROVENANCE_KEYS and `time`
    note: str = ""

    def to_json(self) -> str:
        return json.dumps(dataclasses.asdict(self))


_TYPES: dict[str, tuple[type, ...]] = {
    "version": (int,),
    "kind": (str,),
    "domain": (str,),
    "method": (str,),
    "run_dir": (str,),
    "update": (int,),
    "mi_nats": (int, float, type(None)),
    "command": (str,),
    "result": (dict,),
    "provenance": (dict,),
    "note": (str,),
}


def _rate(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and 0 <= value <= 1


def validate(data: Any) -> list[str]:
    """The problems of one decoded line (empty if it is a valid `ResultRecord`)."""
    problems = field_problems(data, _TYPES, {"note"})
    if problems:
        return problems
    if data["version"] != RESULT_SCHEMA_VERSION:
        problems.append(f"version {data['version']}, expected {RESULT_SCHEMA_VERSION}")
    if data["kind"] not in KINDS:
        return problems + [f"kind {data['kind']!r}, expected one of {', '.join(KINDS)}"]
    problems += [f"provenance lacks {k!r}" for k in PROVENANCE_KEYS if k not in data["provenance"]]
    result = data["result"]
    if data["kind"] == "reach":
        problems += [f"result lacks {k!r}" for k in (*REACH_KEYS, "goals") if k not in result]
        rates = [k for k in REACH_KEYS[:3] if k in result and not _rate(result[k])]
        problems += [f"result.{k}: not a rate in [0, 1]" for k in rates]
        return problems
    problems += [f"result lacks {k!r}" for k in HIER_KEYS if k not in result]
    for name, agent in result.get("agents", {}).items():
        seeds = [r.get("seed") for r in agent.get("per_seed", [])]
        if not _rate(agent.get("success")) or seeds != result.get("seeds"):
            problems.append(f"result.agents.{name}: needs a success rate and one run per seed")
        elif any(not _rate(r.get("success")) for r in agent["per_seed"]):
            problems.append(f"result.agents.{name}.per_seed: a success that is not a rate")
    return problems


def from_dict(data: Any, where: str = "record") -> ResultRecord:
    """A `ResultRecord` from a decoded line; a `UserError` naming `where` and the problems."""
    return checked(data, where, validate, ResultRecord, "result record")


def read(path: Path) -> list[ResultRecord]:
    """Every record of the JSON-lines file `path` (`records.read_lines`)."""
    return read_lines(path, from_dict)


def append(path: Path, record: ResultRecord) -> None:
    """Append `record` to `path` as one flushed line (`records.append_checked`)."""
    append_checked(path, record, validate, "result record")


def command_line(*words: object) -> str:
    """A record's `command`: `secli` and `words`, each shell-quoted (`shlex.join`), so that the
    line pasted into a shell runs exactly these arguments, whatever a path holds."""
    return shlex.join(["secli", *map(str, words)])


def evaluated_mi(run_dir: str | Path, update: int) -> float | None:
    """Ĩ (nats) of `update` from the run's eval.jsonl, or None where it was not evaluated."""
    rows = [r for r in read_records(Path(run_dir) / "eval.jsonl") if r["update"] == update]
    mi = rows[-1].get("mi_nats") if rows else None
    return float(mi) if isinstance(mi, (int, float)) and not isinstance(mi, bool) else None


def hier_record(summary: dict[str, Any], command: str) -> ResultRecord:
    """The `hier_policy` record of a `hier_policy_run` summary (curves left out)."""
    result = {k: v for k, v in summary.items() if k not in ("figure", "summary")}
    result["agents"] = {
        name: {
            "success": a["success"],
            "return": a["return"],
            "per_seed": [
                {k: r[k] for k in ("seed", "success", "return", "train_s")} for r in a["per_seed"]
            ],
        }
        for name, a in summary["agents"].items()
    }
    return ResultRecord(
        RESULT_SCHEMA_VERSION,
        "hier_policy",
        summary["env"],
        summary["method"],
        summary["run_dir"],
        int(summary["update"]),
        evaluated_mi(summary["run_dir"], int(summary["update"])),
        command,
        result,
        provenance(),
    )


def reach_record(result: dict[str, Any], run_dir: str | Path, command: str) -> ResultRecord:
    """The `reach` record of a `reach_run` result over `run_dir`."""
    return ResultRecord(
        RESULT_SCHEMA_VERSION,
        "reach",
        result["env"],
        result["method"],
        str(run_dir),
        int(result["update"]),
        evaluated_mi(run_dir, int(result["update"])),
        command,
        result,
        provenance(),
    )
