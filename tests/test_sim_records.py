"""Simulator-throughput records: the schema refuses what it cannot be, the table renders ratios
within one probe run."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from secli.errors import UserError
from secli.results import sim_records, sim_tables
from secli.results.records import PROVENANCE_KEYS


def _record(simulator: str, steps_per_s: float, run: str = "2026-01-01T00:00:00+00:00", **kw):
    batch, steps = 100, 20
    return sim_records.SimRecord(
        version=sim_records.SIM_SCHEMA_VERSION,
        domain="ant",
        simulator=simulator,
        batch=batch,
        steps=steps,
        repeats=3,
        compile_s=1.0,
        seconds=batch * steps / steps_per_s,
        steps_per_s=steps_per_s,
        same_dynamics="physics",
        probe_run=run,
        command="python benchmarks/probes/ant_speed.py",
        provenance={k: "x" for k in PROVENANCE_KEYS},
        **kw,
    )


def test_a_record_round_trips_and_a_wrong_one_is_named(tmp_path: Path) -> None:
    path = tmp_path / "sim.jsonl"
    sim_records.append(path, _record("brax:spring", 1000.0))
    [back] = sim_records.read(path)
    assert back == _record("brax:spring", 1000.0)
    bad = dataclasses.replace(_record("brax:spring", 1000.0), steps_per_s=5.0)
    with pytest.raises(ValueError, match="steps_per_s is not batch"):
        sim_records.append(path, bad)
    path.write_text(path.read_text().replace('"batch": 100', '"batch": "100"'))
    with pytest.raises(UserError, match=r"sim.jsonl:1: not a secli simulator record: batch"):
        sim_records.read(path)


def test_the_table_compares_with_spring_within_the_latest_run() -> None:
    old = [_record("brax:spring", 10.0, "2025-01-01T00:00:00+00:00")]
    new = [_record("brax:spring", 1000.0), _record("mujoco:callback", 1500.0)]
    table = sim_tables.render("ant", old + new)
    rows = [line for line in table.splitlines() if line.startswith("| 100 ")]
    assert rows[0].startswith("| 100 | `mujoco:callback` | 1,500 | 1.50 |")
    assert rows[1].startswith("| 100 | `brax:spring` | 1,000 | 1.00 |")
    assert "2025" not in table and "one run (2026-01-01T00:00:00+00:00)" in table
    assert "No simulator records" in sim_tables.render("qr_nav", new)


def test_the_committed_simulator_records_validate() -> None:
    path = Path(__file__).parents[1] / "benchmarks/results/records/bench/simulators.jsonl"
    found = sim_records.read(path)
    assert {r.simulator for r in found} >= {"brax:spring", "mujoco:callback"}
    assert len({r.probe_run for r in found}) == 1  # one run: its ratios are comparable
