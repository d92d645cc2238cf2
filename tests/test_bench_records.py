"""The update-cost record schema: the committed file validates; a bad line is named."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from secli.errors import UserError
from secli.results import bench_records

BENCH = Path(__file__).parents[1] / "benchmarks" / "results" / "records" / "bench"
COMMITTED = [BENCH / "throughput.jsonl"]  # simulators.jsonl: tests/test_sim_records.py


def test_committed_bench_records_validate() -> None:
    assert sorted(p.name for p in BENCH.glob("*.jsonl")) == ["simulators.jsonl", "throughput.jsonl"]
    for path in COMMITTED:
        for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            assert bench_records.validate(json.loads(line)) == [], f"{path.name}:{i}"
        assert len(bench_records.read(path)) == 6


@pytest.mark.parametrize(
    "change, problem",
    [
        ({"version": 2}, "version 2"),
        ({"posterior": "both"}, "posterior 'both'"),
        ({"num_params": True}, "num_params: bool"),
        ({"ms_per_update": 0}, "must be positive"),
        ({"extra": 1}, "unknown field 'extra'"),
    ],
)
def test_bad_fields_are_named(change: dict, problem: str, tmp_path: Path) -> None:
    [good] = COMMITTED[0].read_text(encoding="utf-8").splitlines()[:1]
    data = {**json.loads(good), **change}
    assert any(problem in p for p in bench_records.validate(data))
    path = tmp_path / "b.jsonl"
    path.write_text(json.dumps(data) + "\n")
    with pytest.raises(UserError, match=r"b.jsonl:1: not a secli bench record"):
        bench_records.read(path)
