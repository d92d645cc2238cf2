"""Fixtures shared by the test modules."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from secli.cli import app

SMOKE = Path(__file__).parents[1] / "pipelines" / "four_rooms_nav_smoke.yaml"


@pytest.fixture(scope="session")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An uninterrupted run of the smoke pipeline: 20 updates, checkpoints 0, 10, 15, 20.

    Shared: tests copy it before changing it."""
    run_dir = tmp_path_factory.mktemp("reference") / "run"
    result = CliRunner().invoke(app, ["train", str(SMOKE), "--run-dir", str(run_dir)])
    assert result.exit_code == 0, result.output
    return run_dir
