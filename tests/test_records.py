"""The benchmark record schema: every committed record file validates; bad lines are caught."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import pytest

from secli.errors import UserError
from secli.results import records
from secli.results.records import SCHEMA_VERSION, Record, append, config_hash, read, validate

ROOT = Path(__file__).parents[1]
COMMITTED = sorted((ROOT / "benchmarks" / "results" / "records").glob("*.jsonl"))


def make(**change) -> Record:
    config = {"seed": 0, "env": {"id": "four_rooms_nav"}, "method": {"id": "vic"}}
    fields = dict(
        version=SCHEMA_VERSION,
        budget="smoke",
        domain="four_rooms_nav",
        method="vic",
        seed=0,
        pipeline="vic_four_rooms_nav_quick.yaml",
        overrides=["train.updates=20"],
        config=config,
        config_hash=config_hash(config),
        updates=20,
        train_wall_s=1.5,
        eval={"samples": 512, "repeats": 2, "seed": 0, "checkpoint_update": 20},
        mi_nats=1.0,
        mi_stderr=0.1,
        per_repeat=[0.9, 1.1],
        no_information_nats=-0.35,
        run_dir="runs/smoke/x",
        provenance={k: None for k in records.PROVENANCE_KEYS},
    )
    return Record(**{**fields, **change})


def test_committed_record_files_exist_and_validate() -> None:
    assert {p.stem for p in COMMITTED} >= {"quick", "converged", "curves", "equal_compute"}
    for path in COMMITTED:
        for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            assert validate(json.loads(line)) == [], f"{path.name}:{i}"
        assert read(path)


@pytest.mark.parametrize(
    "change, problem",
    [
        ({"version": 0}, "version 0"),
        ({"seed": "0"}, "seed: str"),
        ({"seed": True}, "seed: bool"),
        ({"config": None, "config_hash": None}, "only a migrated record"),
        ({"config_hash": "0" * 64}, "config_hash is not"),
        ({"per_repeat": [0.0, 1.0]}, "mean of per_repeat"),
        ({"provenance": {}}, "provenance lacks 'git_commit'"),
        ({"eval": {"samples": 1}}, "eval lacks 'repeats'"),
        ({"overrides": [1]}, "overrides: not a list of strings"),
    ],
)
def test_validate_names_each_problem(change: dict, problem: str) -> None:
    data = dataclasses.asdict(make(**change))
    assert any(problem in p for p in validate(data)), validate(data)


def test_unknown_and_missing_fields() -> None:
    data = dataclasses.asdict(make())
    data["extra"] = 1
    del data["seed"]
    assert set(validate(data)) >= {"unknown field 'extra'", "missing field 'seed'"}
    assert validate(dataclasses.asdict(make())) == []
    migrated = make(config=None, config_hash=None, migrated_from="old.jsonl:1")
    assert validate(dataclasses.asdict(migrated)) == []


def test_append_read_round_trip_and_a_cut_last_line(tmp_path: Path) -> None:
    path = tmp_path / "sub" / "r.jsonl"
    append(path, make(seed=0))
    append(path, make(seed=1))
    assert [r.seed for r in read(path)] == [0, 1]
    with path.open("a") as f:
        f.write('{"version": 1, "bud')  # a crash mid-write
    assert [r.seed for r in read(path)] == [0, 1]
    append(path, make(seed=2))  # the cut line is dropped, not glued to the new one
    assert [r.seed for r in read(path)] == [0, 1, 2]
    with pytest.raises(ValueError):
        append(path, make(seed="x"))


def test_a_bad_middle_line_is_a_user_error(tmp_path: Path) -> None:
    path = tmp_path / "r.jsonl"
    path.write_text("not json\n" + make().to_json() + "\n")
    with pytest.raises(UserError, match=r"r.jsonl:1: not JSON"):
        read(path)
    path.write_text(json.dumps({"version": 1}) + "\n")
    with pytest.raises(UserError, match=r"r.jsonl:1: not a secli benchmark record"):
        read(path)


@pytest.mark.skipif(records.git_commit(ROOT) is None, reason="needs a git checkout (git blame)")
def test_migration_reproduces_the_committed_records() -> None:
    script = ROOT / "benchmarks" / "migrate_records.py"
    done = subprocess.run([sys.executable, str(script), "--check"], cwd=ROOT, timeout=120)
    assert done.returncode == 0


def test_git_commit_outside_a_checkout_is_none(tmp_path: Path) -> None:
    assert records.git_commit(tmp_path) is None


def test_a_migrated_run_carries_the_machine_its_source_curve_names() -> None:
    """A converged run whose `source` is an archived curve (`<file> label <label>: ...`) keeps
    that curve's machine; a run whose source names none stays without one (never a guess)."""
    rows = read(ROOT / "benchmarks" / "results" / "records" / "converged.jsonl")
    sourced = [r for r in rows if r.note.startswith("four_rooms_nav_20min.jsonl label phib1-s")]
    assert len(sourced) == 3
    assert {r.provenance["machine"] for r in sourced} == {"x86_64 2 cores, cpu"}
    assert {r.provenance["device"] for r in sourced} == {"cpu"}
    archive = (ROOT / "benchmarks" / "results" / "archive" / "converged_runs.jsonl").read_text()
    lines = [json.loads(t) for t in archive.splitlines()]
    for r in rows:
        if not r.note:  # no source: the line's own machine or none
            line = lines[int(r.migrated_from.rsplit(":", 1)[1]) - 1]
            assert r.provenance["machine"] == line.get("machine"), r.migrated_from
