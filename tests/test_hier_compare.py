"""`secli hier-policy` comparisons (seeds, a VIC skillset) and the result records they write."""

from __future__ import annotations

import copy
import json
import shutil
from pathlib import Path

import pytest

from secli.cli import app
from secli.results import result_records as rr
from secli.results.records import PROVENANCE_KEYS

ROOT = Path(__file__).parents[1]
SHIPPED = ROOT / "benchmarks" / "results" / "records" / "results" / "downstream.jsonl"
VIC_PIPELINE = ROOT / "pipelines" / "vic_four_rooms_nav_quick.yaml"


@pytest.fixture(scope="module")
def run_dir(reference: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A copy of the shared smoke run (hier-policy writes into it)."""
    run_dir = tmp_path_factory.mktemp("compare") / "run"
    shutil.copytree(reference, run_dir)
    return run_dir


def _reach_line() -> dict:
    return {
        "version": 1,
        "kind": "reach",
        "domain": "four_rooms_nav",
        "method": "vic",
        "run_dir": "r",
        "update": 5,
        "mi_nats": None,
        "command": "secli reach r --json",
        "result": {
            "success_rate": 0.5,
            "random_success_rate": 0.0,
            "oracle_success_rate": 0.9,
            "mean_distance": 1.0,
            "goals": 10,
        },
        "provenance": dict.fromkeys(PROVENANCE_KEYS),
    }


def _hier_line() -> dict:
    line = _reach_line()
    agent = {"success": 0.5, "return": 1.0, "per_seed": [{"seed": 0, "success": 0.5}]}
    line.update(
        kind="hier_policy",
        result={
            "task": "four_rooms_nav:visit_offsets",
            "seeds": [0],
            "iterations": 1,
            "primitive_steps": 5,
            "skills_per_episode": 8,
            "agents": {"trained": agent, "flat": copy.deepcopy(agent)},
        },
    )
    return line


def test_result_records_validate() -> None:
    assert rr.validate(_reach_line()) == [] and rr.validate(_hier_line()) == []
    bad = _reach_line() | {"kind": "nope"}
    assert rr.validate(bad) == ["kind 'nope', expected one of hier_policy, reach"]
    bad = _reach_line()
    bad["result"]["oracle_success_rate"] = 1.5
    assert rr.validate(bad) == ["result.oracle_success_rate: not a rate in [0, 1]"]
    bad = _reach_line()
    del bad["result"]["goals"]
    assert rr.validate(bad) == ["result lacks 'goals'"]
    bad = _hier_line()
    bad["result"]["seeds"] = [0, 1]  # a seed without its run
    assert rr.validate(bad) == [
        "result.agents.trained: needs a success rate and one run per seed",
        "result.agents.flat: needs a success rate and one run per seed",
    ]
    bad = _hier_line()
    bad["result"]["agents"]["flat"]["per_seed"][0]["success"] = -0.1
    assert rr.validate(bad) == ["result.agents.flat.per_seed: a success that is not a rate"]
    assert rr.validate(_reach_line() | {"extra": 1}) == ["unknown field 'extra'"]
    assert rr.validate(_reach_line() | {"version": 2}) == ["version 2, expected 1"]
    assert rr.validate(_reach_line() | {"update": "5"}) == ["update: str, expected int"]
    assert rr.validate(_reach_line() | {"result": []}) == ["result: list, expected dict"]
    bad = _reach_line()
    del bad["provenance"]["device"]
    assert rr.validate(bad) == ["provenance lacks 'device'"]


def test_read_names_a_bad_line(tmp_path: Path) -> None:
    path = tmp_path / "r.jsonl"
    path.write_text(json.dumps(_reach_line()) + "\n" + json.dumps({"kind": "reach"}) + "\n")
    with pytest.raises(Exception, match=r"r.jsonl:2: not a secli result record"):
        rr.read(path)
    path.write_text(json.dumps(_reach_line()) + '\n{"cut')  # a crash mid-write: skipped
    assert len(rr.read(path)) == 1
    path.write_text('{"cut\n' + json.dumps(_reach_line()) + "\n")  # not the last line: named
    with pytest.raises(Exception, match=r"r.jsonl:1: not JSON"):
        rr.read(path)


def test_the_shipped_records_are_valid() -> None:
    records = rr.read(SHIPPED)
    kinds = {(r.kind, r.domain, r.method) for r in records}
    assert ("reach", "four_rooms_nav", "skillset_empowerment") in kinds
    assert ("reach", "four_rooms_nav", "vic") in kinds
    tasks = {r.result["task"] for r in records if r.kind == "hier_policy"}
    assert "four_rooms_nav:visit_offsets" in tasks
    for r in records:
        if r.kind == "hier_policy" and r.result["task"].endswith("visit_offsets"):
            assert set(r.result["agents"]) == {"trained", "untrained", "flat", "vic"}
            assert len(r.result["seeds"]) == 3


def test_hier_policy_refuses_a_vic_run_that_is_not_vic(runner, run_dir: Path) -> None:
    result = runner.invoke(app, ["hier-policy", str(run_dir), "--vic", str(run_dir)])
    assert result.exit_code == 2
    [line] = result.stderr.splitlines()
    assert "--vic" in line and "a skillset_empowerment run; give a VIC run directory" in line


def test_hier_policy_refuses_a_bad_records_file(runner, run_dir: Path, tmp_path: Path) -> None:
    result = runner.invoke(app, ["hier-policy", str(run_dir), "--record", str(tmp_path)])
    assert result.exit_code == 2 and "not a file; give a .jsonl file path" in result.stderr
    bad = tmp_path / "bad.jsonl"
    bad.write_text('{"kind": "reach"}\n{}\n')
    result = runner.invoke(app, ["hier-policy", str(run_dir), "--record", str(bad)])
    assert result.exit_code == 2
    [line] = result.stderr.splitlines()
    assert "bad.jsonl:1: not a secli result record" in line


@pytest.mark.slow
def test_hier_policy_compares_four_agents_over_seeds(runner, run_dir: Path, tmp_path: Path) -> None:
    vic = tmp_path / "vic"
    sets = ["train.updates=4", "train.checkpoint_every=2", "train.log_every=2", "stages=[train]"]
    args = ["run", str(VIC_PIPELINE), "--run-dir", str(vic)]
    result = runner.invoke(app, [*args, *[x for s in sets for x in ("--set", s)]])
    assert result.exit_code == 0, result.output
    record = tmp_path / "records.jsonl"
    args = ["hier-policy", str(run_dir), "--task", "visit_offsets", "--iterations", "2"]
    args += ["--seed", "0", "--seed", "1", "--vic", str(vic), "--record", str(record)]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    out = run_dir / "hier" / "visit_offsets"
    summary = json.loads((out / "summary.json").read_text())
    assert summary["seeds"] == [0, 1] and summary["skills_per_episode"] == 8
    assert summary["primitive_steps"] == 2 * 64 * 8 * 5 and summary["vic_update"] == 4
    assert set(summary["agents"]) == {"trained", "untrained", "flat", "vic"}
    for agent in summary["agents"].values():
        per = [r["success"] for r in agent["per_seed"]]
        assert [r["seed"] for r in agent["per_seed"]] == [0, 1] and len(agent["curve"]) == 2
        assert agent["success"] == pytest.approx(sum(per) / 2)
    a, b = summary["agents"]["trained"]["per_seed"]
    assert a["curve"] != b["curve"]  # the seeds train different agents
    assert (out / "curves.png").stat().st_size > 10_000
    [line] = rr.read(record)
    assert line.kind == "hier_policy" and line.result["agents"]["vic"]["per_seed"][1]["seed"] == 1
    assert "--seed 0 --seed 1 --vic" in line.command and "mean of seeds 0, 1" in result.stdout


def test_the_tables_render_the_records() -> None:
    from secli.results import downstream_tables as dt

    hier = _hier_line()
    hier["result"].update(skill_steps=5, vic_run_dir="v", vic_update=7)
    hier["result"]["agents"]["flat"]["per_seed"][0]["success"] = 0.25
    vic_reach = _reach_line() | {"run_dir": "v", "update": 7, "mi_nats": 6.5}
    vic_reach["result"].update(default="training")
    records = [rr.from_dict(hier), rr.from_dict(vic_reach)]
    text = dt.render_downstream(records)
    assert "VIC skillset update 7 (Ĩ 6.50 nats)" in text and "Ĩ – nats" in text
    rows = [line for line in text.splitlines() if line.startswith("| hier") or "flat" in line]
    assert rows[0].startswith("| hierarchical, trained skillset | 0.500 | 0.500 |")
    assert rows[-1].startswith("| flat PPO (primitive actions) | 0.500 | 0.250 |")
    [row] = [line for line in dt.render_reach(records).splitlines() if "| vic |" in line]
    assert row.startswith("| four_rooms_nav | vic | 7 | 6.50 | – | – | 0.000 | 0.900 |")
    assert "1.000 (training)" in row
