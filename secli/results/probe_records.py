"""The probe record: one diagnostic measurement of one trained run's checkpoint.

One `ProbeRecord` per JSON line of `benchmarks/results/records/probes/*.jsonl` (`read`,
`append`, `validate`), written by the probes that measure more than a held-out Ĩ
(`benchmarks/probes/action_noise.py`: conditional entropies and within-skill spreads per
action-noise level; `coverage.py`: the fraction of reachable cells the skills end in).  A
sibling of `records.Record` rather than a field on it: a coverage measurement has no Ĩ, no
no-information value and no evaluation protocol, which `Record` requires of every line.
Nothing here imports JAX at module level (`probe_record` calls `records.provenance`).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Any

import yaml

from secli.results import records
from secli.results.records import config_hash

PROBE_SCHEMA_VERSION = 1


@dataclasses.dataclass(frozen=True)
class ProbeRecord:
    """One probe's measurement of one checkpoint (see the module docstring).

    `params` is what the probe was asked (e.g. `sigma0`, `samples`, `bins`), `measures` what it
    measured: numbers, lists of numbers or null (entropies in nats, fractions in [0, 1]).
    `config` / `config_hash` are the probed run's resolved config and its sha256, None only for
    a record migrated from a file that did not keep them (`migrated_from` names it).
    """

    version: int
    probe: str  # the probe script's stem: action_noise, coverage
    domain: str  # env.id
    method: str  # method.id, or `records.EQ7`
    seed: int | None  # the probed run's training seed
    run_dir: str
    updates: int  # updates done at the probed checkpoint
    config: dict[str, Any] | None
    config_hash: str | None
    params: dict[str, Any]
    measures: dict[str, Any]
    provenance: dict[str, Any]  # `records.PROVENANCE_KEYS` (None where unknown) and `time`
    migrated_from: str | None = None
    note: str = ""

    def to_json(self) -> str:
        return json.dumps(dataclasses.asdict(self))


_TYPES: dict[str, tuple[type, ...]] = {
    "version": (int,),
    "probe": (str,),
    "domain": (str,),
    "method": (str,),
    "seed": (int, type(None)),
    "run_dir": (str,),
    "updates": (int,),
    "config": (dict, type(None)),
    "config_hash": (str, type(None)),
    "params": (dict,),
    "measures": (dict,),
    "provenance": (dict,),
    "migrated_from": (str, type(None)),
    "note": (str,),
}
_OPTIONAL = {"migrated_from", "note"}


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def validate(data: Any) -> list[str]:
    """The problems of one decoded line (empty if it is a valid `ProbeRecord`)."""
    problems = records.field_problems(data, _TYPES, _OPTIONAL)
    if problems:
        return problems
    if data["version"] != PROBE_SCHEMA_VERSION:
        problems.append(f"version {data['version']}, this secli reads {PROBE_SCHEMA_VERSION}")
    if data["config"] is None and data.get("migrated_from") is None:
        problems.append("config is null: only a migrated record may lack its config")
    if data["config"] is not None and data["config_hash"] != config_hash(data["config"]):
        problems.append("config_hash is not the sha256 of config")
    if not data["measures"]:
        problems.append("measures is empty")
    for key, v in data["measures"].items():
        if not (v is None or _is_number(v) or (isinstance(v, list) and all(map(_is_number, v)))):
            problems.append(f"measures.{key}: not a number, a list of numbers or null")
    keys = records.PROVENANCE_KEYS
    problems += [f"provenance lacks {k!r}" for k in keys if k not in data["provenance"]]
    return problems


def from_dict(data: Any, where: str = "record") -> ProbeRecord:
    """A `ProbeRecord` from a decoded line; a `UserError` naming `where` and the problems."""
    return records.checked(data, where, validate, ProbeRecord, "probe record")


def read(path: Path) -> list[ProbeRecord]:
    """Every record of the JSON-lines file `path` (`records.read_lines`)."""
    return records.read_lines(path, from_dict)


def append(path: Path, record: ProbeRecord) -> None:
    """Append `record` to `path` as one flushed line (`records.append_checked`)."""
    records.append_checked(path, record, validate, "probe record")


def probe_record(
    run_dir: Path, config_file: str, probe: str, updates: int, params: dict, measures: dict
) -> ProbeRecord:
    """The record of `measures` (taken with `params`) of checkpoint `updates` of the run in
    `run_dir`, with its resolved config (`config_file` in it) and this process's provenance."""
    config = yaml.safe_load((Path(run_dir) / config_file).read_text(encoding="utf-8"))
    method = records.method_of(config["method"])
    return ProbeRecord(
        version=PROBE_SCHEMA_VERSION,
        probe=probe,
        domain=config["env"]["id"],
        method=method,
        seed=config["seed"],
        run_dir=str(run_dir),
        updates=updates,
        config=config,
        config_hash=config_hash(config),
        params=params,
        measures=measures,
        provenance=records.provenance(),
    )
