"""Brax Ant: a few Skillset Empowerment updates and an evaluation (needs the brax extra)."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import pytest
from typer.testing import CliRunner

from secli.cli import app

pytestmark = pytest.mark.slow  # every test here starts processes or compiles for long

pytest.importorskip("brax", reason="the brax extra is not installed: pip install -e '.[brax]'")
warnings.filterwarnings("ignore", message="Brax System")

SMOKE = Path(__file__).parents[1] / "pipelines" / "ant_smoke.yaml"


def test_ant_trains_and_evaluates(tmp_path: Path) -> None:
    """Train and eval on the real physics; its torso drawing is tested on synthetic states
    (tests/test_visualize.py), since each Brax rollout function compiles for 12–27 s here."""
    run_dir = tmp_path / "ant"
    args = ["run", str(SMOKE), "--run-dir", str(run_dir), "--set", "stages=[train, eval]"]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    [record] = [json.loads(line) for line in (run_dir / "eval.jsonl").read_text().splitlines()]
    assert record["env"] == "ant" and record["update"] == 3
    metrics = (run_dir / "metrics.jsonl").read_text().splitlines()
    assert len(metrics) == 3 and all(json.loads(m)["update"] for m in metrics)
