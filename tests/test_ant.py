"""Brax Ant: a few Skillset Empowerment updates, eval and the torso figure (needs the extra)."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import pytest
from typer.testing import CliRunner

from secli.cli import app

pytest.importorskip("brax", reason="the brax extra is not installed: pip install -e '.[brax]'")
warnings.filterwarnings("ignore", message="Brax System")

SMOKE = Path(__file__).parents[1] / "pipelines" / "ant_smoke.yaml"


def test_ant_trains_evaluates_and_draws_the_torso(tmp_path: Path) -> None:
    run_dir = tmp_path / "ant"
    result = CliRunner().invoke(app, ["run", str(SMOKE), "--run-dir", str(run_dir)])
    assert result.exit_code == 0, result.output
    [record] = [json.loads(line) for line in (run_dir / "eval.jsonl").read_text().splitlines()]
    assert record["env"] == "ant" and record["update"] == 3
    assert (run_dir / "figures" / "h_sn.png").stat().st_size > 10_000
    metrics = (run_dir / "metrics.jsonl").read_text().splitlines()
    assert len(metrics) == 3 and all(json.loads(m)["update"] for m in metrics)
