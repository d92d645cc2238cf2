"""The simulator-throughput record: one timed simulator setting of a domain.

One `SimRecord` per JSON line of `benchmarks/results/records/bench/simulators.jsonl` (`read`,
`append`, `validate`), written by `benchmarks/probes/ant_speed.py`: how many environment steps
per second one simulator setting runs as secli's rollouts run them (jitted, vmapped over a
batch, scanned over the skill's n steps).  `probe_run` groups the records of one invocation, so
that their ratios are measured in one run on one machine.  Nothing here imports JAX.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

from secli.results import records

SIM_SCHEMA_VERSION = 1


@dataclasses.dataclass(frozen=True)
class SimRecord:
    """One timed simulator setting (see the module docstring).

    `simulator` names the setting (e.g. `brax:spring`, `mujoco:callback`, `mujoco:rollout`, the
    last MuJoCo's C rollouts alone, no JAX); `batch` environments stepped `steps` times in
    `seconds` of wall clock (the best of `repeats`, after `compile_s` of compilation).
    `same_dynamics` says what the setting simulates against the domain's reference physics.
    """

    version: int
    domain: str
    simulator: str
    batch: int
    steps: int
    repeats: int
    compile_s: float
    seconds: float
    steps_per_s: float
    same_dynamics: str
    probe_run: str  # the invocation's start time (UTC, ISO 8601): one run, one machine
    command: str  # the invocation's command line, shell-quoted
    provenance: dict[str, Any]
    note: str = ""

    def to_json(self) -> str:
        return json.dumps(dataclasses.asdict(self))


_TYPES: dict[str, tuple[type, ...]] = {
    "version": (int,),
    "domain": (str,),
    "simulator": (str,),
    "batch": (int,),
    "steps": (int,),
    "repeats": (int,),
    "compile_s": (int, float),
    "seconds": (int, float),
    "steps_per_s": (int, float),
    "same_dynamics": (str,),
    "probe_run": (str,),
    "command": (str,),
    "provenance": (dict,),
    "note": (str,),
}
_OPTIONAL = {"note"}


def validate(data: Any) -> list[str]:
    """The problems of one decoded line (empty if it is a valid `SimRecord`)."""
    problems = records.field_problems(data, _TYPES, _OPTIONAL)
    if problems:
        return problems
    if data["version"] != SIM_SCHEMA_VERSION:
        problems.append(f"version {data['version']}, this secli reads {SIM_SCHEMA_VERSION}")
    if min(data["batch"], data["steps"], data["repeats"]) < 1 or data["seconds"] <= 0:
        problems.append("batch, steps, repeats and seconds must be positive")
    elif (
        abs(data["steps_per_s"] - data["batch"] * data["steps"] / data["seconds"])
        > 1e-6 * (data["steps_per_s"])
    ):
        problems.append("steps_per_s is not batch * steps / seconds")
    problems += [
        f"provenance lacks {k!r}" for k in records.PROVENANCE_KEYS if k not in data["provenance"]
    ]
    return problems


def from_dict(data: Any, where: str = "record") -> SimRecord:
    """A `SimRecord` from a decoded line; a `UserError` naming `where` and the problems."""
    return records.checked(data, where, validate, SimRecord, "simulator record")


def read(path: Path) -> list[SimRecord]:
    """Every record of the JSON-lines file `path` (`records.read_lines`)."""
    return records.read_lines(path, from_dict)


def append(path: Path, record: SimRecord) -> None:
    """Append `record` as one line to `path` (`records.append_checked`)."""
    records.append_checked(path, record, validate, "simulator record")
