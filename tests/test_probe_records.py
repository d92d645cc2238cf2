"""The probe record schema: the committed files validate, bad lines are named, and the probes
that write them do so on a trained run."""

from __future__ import annotations

import json
import runpy
import sys
from pathlib import Path

import pytest
import yaml

from secli.errors import UserError
from secli.results import probe_records
from secli.results.records import EQ7

ROOT = Path(__file__).parents[1]
RECORDS = ROOT / "benchmarks" / "results" / "records"
COMMITTED = sorted((RECORDS / "probes").glob("*.jsonl"))


def test_committed_probe_records_validate() -> None:
    assert {p.name: len(probe_records.read(p)) for p in COMMITTED} == {
        "action_noise.jsonl": 9,
        "coverage.jsonl": 4,
        "ant_torso.jsonl": 2,
    }
    for path in COMMITTED:
        for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            assert probe_records.validate(json.loads(line)) == [], f"{path.name}:{i}"


def test_every_records_file_has_a_schema_test() -> None:
    """records/*.jsonl are `Record`s, bench/ `BenchRecord`s and `SimRecord`s (simulators.jsonl,
    tests/test_sim_records.py), probes/ `ProbeRecord`s, results/ `ResultRecord`s
    (tests/test_hier_compare.py): nothing else, so no committed file escapes validation."""
    where = {p.relative_to(RECORDS).parent.as_posix() for p in RECORDS.rglob("*.jsonl")}
    assert where == {".", "bench", "probes", "results"}
    assert not [p for p in RECORDS.rglob("*") if p.is_file() and p.suffix != ".jsonl"]


@pytest.mark.parametrize(
    "change, problem",
    [
        ({"version": 2}, "version 2"),
        ({"updates": True}, "updates: bool"),
        ({"measures": {}}, "measures is empty"),
        ({"measures": {"mi_nats": "5"}}, "measures.mi_nats"),
        ({"measures": {"spread": [0.1, None]}}, "measures.spread"),
        ({"migrated_from": None}, "only a migrated record"),
        ({"config": {"seed": 0}, "config_hash": "x"}, "config_hash is not the sha256"),
        ({"provenance": {}}, "provenance lacks 'machine'"),
        ({"extra": 1}, "unknown field 'extra'"),
    ],
)
def test_bad_fields_are_named(change: dict, problem: str, tmp_path: Path) -> None:
    good = COMMITTED[0].read_text(encoding="utf-8").splitlines()[0]
    data = {**json.loads(good), **change}
    assert any(problem in p for p in probe_records.validate(data)), probe_records.validate(data)
    path = tmp_path / "p.jsonl"
    path.write_text(json.dumps(data) + "\n")
    with pytest.raises(UserError, match=r"p.jsonl:1: not a secli probe record"):
        probe_records.read(path)


def _probe(name: str, args: list[str], monkeypatch, capsys) -> None:
    script = ROOT / "benchmarks" / "probes" / f"{name}.py"
    monkeypatch.setattr(sys, "argv", [str(script), *args])
    runpy.run_path(str(script), run_name="__main__")
    capsys.readouterr()


def test_the_probes_write_probe_records(reference: Path, tmp_path: Path, monkeypatch, capsys):
    out = tmp_path / "probes.jsonl"
    _probe("coverage", [str(reference), "--samples", "256", "--out", str(out)], monkeypatch, capsys)
    args = ["--sigma0", "0.1", "0", "--skills", "8", "--repeats", "2", "--out", str(out)]
    _probe("action_noise", [str(reference), *args], monkeypatch, capsys)
    coverage, *noise = probe_records.read(out)
    assert (coverage.probe, coverage.domain, coverage.updates) == ("coverage", "four_rooms_nav", 20)
    assert coverage.config is not None and coverage.provenance["jax"] is not None
    assert 0 < coverage.measures["fraction_of_reachable"] <= 1
    assert [r.params["sigma0"] for r in noise] == [0.1, 0.0]
    # four rooms moves the agent to a random room after each step: skills spread without noise
    assert all(len(r.measures["relative_spread"]) == 2 for r in noise)
    assert all(r.measures["h_sn_given_z_nats"] is None for r in noise)  # continuous states
    assert all(r.measures["mi_nats"] == pytest.approx(r.measures["per_repeat"][0]) for r in noise)


@pytest.mark.parametrize("posterior", ["current", {"form": "current"}])
def test_a_probe_of_the_eq7_ablation_is_named_so_in_either_spelling(tmp_path, posterior) -> None:
    """A run saved with `posterior: {form: current}` (this version) or `current` (earlier ones)
    is the eq. 7 ablation, as reports and records name it."""
    config = {"seed": 0, "env": {"id": "four_rooms_nav"}}
    config["method"] = {"id": "skillset_empowerment", "posterior": posterior}
    (tmp_path / "config.yaml").write_text(yaml.safe_dump(config))
    record = probe_records.probe_record(tmp_path, "config.yaml", "coverage", 5, {}, {})
    assert record.method == EQ7
