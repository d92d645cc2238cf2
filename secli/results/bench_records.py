"""The update-cost record: one timed configuration of `secli bench`'s measurement.

One `BenchRecord` per JSON line of `benchmarks/results/records/bench/*.jsonl` (`read`,
`validate`): the time of one Skillset Empowerment update at one policy size, the rollouts and
FLOPs it does, and the dense-matmul rate measured in the same run.  Nothing here imports JAX.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from secli.results import records

BENCH_SCHEMA_VERSION = 1


@dataclasses.dataclass(frozen=True)
class BenchRecord:
    """One timed configuration (see the module docstring).

    `num_params` is |π|, the policy's parameter count; `ms_per_update` the median wall clock of
    one update after compilation; `flops_per_update` counted from the network shapes;
    `matmul_flops_per_s` the dense float32 matmul rate of the same machine and run.
    """

    version: int
    domain: str  # env.id
    pipeline: str
    overrides: list[str]
    posterior: str  # "candidate" (eq. 16) or "current" (eq. 7)
    num_params: int
    compile_s: float | None
    ms_per_update: float
    rollouts_per_s: float
    flops_per_update: float
    flops_per_s: float
    matmul_flops_per_s: float
    provenance: dict[str, Any]  # as `records.PROVENANCE_KEYS`, None where unknown
    migrated_from: str | None = None
    note: str = ""


_TYPES: dict[str, tuple[type, ...]] = {
    "version": (int,),
    "domain": (str,),
    "pipeline": (str,),
    "overrides": (list,),
    "posterior": (str,),
    "num_params": (int,),
    "compile_s": (int, float, type(None)),
    "ms_per_update": (int, float),
    "rollouts_per_s": (int, float),
    "flops_per_update": (int, float),
    "flops_per_s": (int, float),
    "matmul_flops_per_s": (int, float),
    "provenance": (dict,),
    "migrated_from": (str, type(None)),
    "note": (str,),
}
_OPTIONAL = {"migrated_from", "note"}


def validate(data: Any) -> list[str]:
    """The problems of one decoded line (empty if it is a valid `BenchRecord`)."""
    problems = records.field_problems(data, _TYPES, _OPTIONAL)
    if problems:
        return problems
    if data["version"] != BENCH_SCHEMA_VERSION:
        problems.append(f"version {data['version']}, this secli reads {BENCH_SCHEMA_VERSION}")
    if data["posterior"] not in ("candidate", "current"):
        problems.append(f"posterior {data['posterior']!r}: expected candidate or current")
    if data["ms_per_update"] <= 0 or data["num_params"] <= 0:
        problems.append("ms_per_update and num_params must be positive")
    return problems


def from_dict(data: Any, where: str = "record") -> BenchRecord:
    """A `BenchRecord` from a decoded line; a `UserError` naming `where` and the problems."""
    return records.checked(data, where, validate, BenchRecord, "bench record")


def read(path: Path) -> list[BenchRecord]:
    """Every record of the JSON-lines file `path` (`records.read_lines`)."""
    return records.read_lines(path, from_dict)
