"""The benchmark record: one scored checkpoint of one run, with everything that produced it.

Every benchmark result (a Table 1 cell's run, a learning-curve point, a probe) is one `Record`,
one JSON line in a records file (`read` / `append` / `validate`).  The shipped records are in
`benchmarks/results/records/`; `secli reproduce` writes the same shape into the user's folder.
Nothing here imports JAX at module level (`provenance` imports it when called).
"""

from __future__ import annotations

import dataclasses
import datetime
import hashlib
import importlib.metadata
import json
import os
import subprocess
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

from secli.config.methods import form_of
from secli.errors import UserError
from secli.results.jsonl import text_lines

SCHEMA_VERSION = 1
EQ7 = "skillset_empowerment_eq7"
"""The method id of the eq. 7 ablation: Skillset Empowerment with `method.posterior=current`."""


def method_of(method: dict[str, Any]) -> str:
    """The method a run's `method:` section (a saved config's, as a mapping) names: its id, or
    `EQ7` for Skillset Empowerment whose posterior is `current` (either spelling).  Every
    record, report and probe names a run's method through this."""
    if method["id"] == "skillset_empowerment" and form_of(method.get("posterior")) == "current":
        return EQ7
    return method["id"]


PROVENANCE_KEYS = ("secli_version", "git_commit", "jax", "jaxlib", "device", "machine")
EVAL_KEYS = ("samples", "repeats", "seed", "checkpoint_update")
T = TypeVar("T")


@dataclasses.dataclass(frozen=True)
class Record:
    """One evaluated checkpoint of one run (a JSON line; see the module docstring).

    `mi_nats` is the held-out Ĩ(Z; S_n) in nats (mean over `per_repeat`), `no_information_nats`
    what a skillset that carries no information reads (-0.18 nats per skill dimension).
    `config` is the resolved config (config.yaml as a mapping) and `config_hash` its sha256;
    both are None only for a record migrated from a file that did not keep them
    (`migrated_from` then names it).  `train_wall_s` is the run's training wall clock up to
    `updates` (None where it was not recorded).
    """

    version: int
    budget: (
        str  # a named budget of `secli.results.budgets.BUDGETS`, a probe's or a curve set's name
    )
    domain: str  # env.id
    method: str  # method.id, or `EQ7`
    seed: int
    pipeline: str  # the pipeline file's name
    overrides: list[str]
    config: dict[str, Any] | None
    config_hash: str | None
    updates: int  # updates done at the scored checkpoint
    train_wall_s: float | None
    eval: dict[str, Any]  # protocol: samples, repeats, seed, checkpoint_update
    mi_nats: float
    mi_stderr: float | None
    per_repeat: list[float] | None
    no_information_nats: float
    run_dir: str  # relative to the records file's root where possible
    provenance: dict[str, Any]  # PROVENANCE_KEYS (None where unknown) and `time`
    migrated_from: str | None = None
    note: str = ""

    def to_json(self) -> str:
        return json.dumps(dataclasses.asdict(self), sort_keys=False)


_TYPES: dict[str, tuple[type, ...]] = {
    "version": (int,),
    "budget": (str,),
    "domain": (str,),
    "method": (str,),
    "seed": (int,),
    "pipeline": (str,),
    "overrides": (list,),
    "config": (dict, type(None)),
    "config_hash": (str, type(None)),
    "updates": (int,),
    "train_wall_s": (int, float, type(None)),
    "eval": (dict,),
    "mi_nats": (int, float),
    "mi_stderr": (int, float, type(None)),
    "per_repeat": (list, type(None)),
    "no_information_nats": (int, float),
    "run_dir": (str,),
    "provenance": (dict,),
    "migrated_from": (str, type(None)),
    "note": (str,),
}
_OPTIONAL = {"migrated_from", "note"}


def validate(data: Any) -> list[str]:
    """The problems of one decoded record line (empty if it is a valid `Record`)."""
    problems = field_problems(data, _TYPES, _OPTIONAL)
    if problems:
        return problems
    if data["version"] != SCHEMA_VERSION:
        problems.append(f"version {data['version']}, expected {SCHEMA_VERSION}")
    if data["config"] is None and data.get("migrated_from") is None:
        problems.append("config is null: only a migrated record may lack its config")
    if data["config"] is not None and data["config_hash"] != config_hash(data["config"]):
        problems.append("config_hash is not the sha256 of config")
    problems += [f"provenance lacks {k!r}" for k in PROVENANCE_KEYS if k not in data["provenance"]]
    problems += [f"eval lacks {k!r}" for k in EVAL_KEYS if k not in data["eval"]]
    repeats = data["per_repeat"]
    if repeats is not None and not all(isinstance(v, (int, float)) for v in repeats):
        problems.append("per_repeat: not a list of numbers")
    elif repeats and abs(sum(repeats) / len(repeats) - data["mi_nats"]) > 1e-4:
        problems.append("mi_nats is not the mean of per_repeat")
    if not all(isinstance(o, str) for o in data["overrides"]):
        problems.append("overrides: not a list of strings")
    return problems


def field_problems(
    data: Any, types: dict[str, tuple[type, ...]], optional: set[str] | frozenset[str] = frozenset()
) -> list[str]:
    """The shape problems of one decoded line against a field → accepted types table: not an
    object, a missing field (unless `optional`), an unknown one, a value of another type (a
    bool is no number).  Shared by every record schema."""
    if not isinstance(data, dict):
        return [f"not a JSON object: {type(data).__name__}"]
    problems = [f"missing field {k!r}" for k in types if k not in data and k not in optional]
    problems += [f"unknown field {k!r}" for k in data if k not in types]
    for key, accepted in types.items():
        value = data.get(key)
        if key in data and (not isinstance(value, accepted) or isinstance(value, bool)):
            problems.append(f"{key}: {type(value).__name__}, expected {_names(accepted)}")
    return problems


def _names(types: tuple[type, ...]) -> str:
    return " or ".join("null" if t is type(None) else t.__name__ for t in types)


def from_dict(data: dict[str, Any], where: str = "record") -> Record:
    """A `Record` from a decoded line; a `UserError` naming `where` and the first problems."""
    return checked(data, where, validate, Record, "benchmark record")


def checked(
    data: Any, where: str, check: Callable[[Any], list[str]], make: Callable[..., T], what: str
) -> T:
    """`make(**data)` if `check(data)` finds no problem, else a `UserError` naming `where`, the
    kind of record (`what`) and the first problems.  Every record schema's `from_dict`."""
    problems = check(data)
    if problems:
        raise UserError(f"{where}: not a secli {what}: {'; '.join(problems[:3])}")
    return make(**data)


def read(path: Path) -> list[Record]:
    """Every record of the JSON-lines file `path` (`read_lines`)."""
    return read_lines(path, from_dict)


def read_lines(path: Path, make: Callable[[Any, str], T]) -> list[T]:
    """`make(data, "FILE:LINE")` of every line of the JSON-lines file `path` (none if it does
    not exist); `make` raises a `UserError` naming that place for a line of the wrong shape.

    A line cut short by a crash (the last one, not valid JSON) is skipped; any other line that
    is not JSON, or not UTF-8 (`jsonl.text_lines`), is a `UserError` naming the file and line.
    Every record schema reads this way.
    """
    lines = text_lines(path)
    out = []
    for i, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            data = json.loads(line)
        except json.JSONDecodeError:
            if i == len(lines):
                continue  # a crash mid-write: the record is lost, the file is not
            raise UserError(f"{path}:{i}: not JSON; delete or repair the line") from None
        out.append(make(data, f"{path}:{i}"))
    return out


def append(path: Path, record: Record) -> None:
    """Append `record` as one line to `path` (`append_checked`)."""
    append_checked(path, record, validate, "record")


def append_checked(path: Path, record: Any, check: Callable[[Any], list[str]], what: str) -> None:
    """Append `record` (a record dataclass with `to_json`) as one line to `path`
    (`append_line`) if `check` of its fields finds no problem; else a `ValueError` naming the
    invalid `what`."""
    problems = check(dataclasses.asdict(record))
    if problems:
        raise ValueError(f"invalid {what}: {'; '.join(problems)}")
    append_line(path, record.to_json())


def append_line(path: Path, line: str) -> None:
    """Append the JSON text `line` and a newline to `path` (created with its folder), flushed
    to disk, after dropping a last line cut short by a crash."""
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.is_file():
        data = path.read_bytes()
        if data and not data.endswith(b"\n"):
            with path.open("r+b") as f:
                f.truncate(data.rfind(b"\n") + 1)
    with path.open("a", encoding="utf-8") as f:
        f.write(line + "\n")
        f.flush()
        os.fsync(f.fileno())


def config_hash(config: dict[str, Any]) -> str:
    """sha256 of the config as canonical JSON (sorted keys)."""
    return hashlib.sha256(json.dumps(config, sort_keys=True).encode()).hexdigest()


def git_commit(where: Path | None = None) -> str | None:
    """The commit of the git checkout holding `where` (default: this package), "+dirty" appended
    if tracked files differ from it; None outside a checkout or without git."""
    where = where or Path(__file__).parent
    try:
        run = dict(cwd=where, capture_output=True, text=True, timeout=10, check=True)
        commit = subprocess.run(["git", "rev-parse", "HEAD"], **run).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "-uno"], **run).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return f"{commit}+dirty" if dirty else commit


def provenance() -> dict[str, Any]:
    """What this process runs: secli version and commit, jax/jaxlib, device, machine, time."""
    import jax
    import jaxlib

    from secli.results.machine import describe_machine

    try:
        version = importlib.metadata.version("secli")
    except importlib.metadata.PackageNotFoundError:  # run from a source tree, not installed
        version = None

    device = jax.devices()[0]
    return {
        "secli_version": version,
        "git_commit": git_commit(),
        "jax": jax.__version__,
        "jaxlib": jaxlib.__version__,
        "device": f"{jax.device_count()} × {device.platform}:{device.device_kind}",
        "machine": describe_machine(),
        "time": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
    }
