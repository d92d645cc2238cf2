"""Fixtures shared by the test modules: the smoke pipeline, a CLI runner, a smoke run; and one
XLA compilation cache for the whole session."""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path

import pytest
from typer.testing import CliRunner, Result

from secli.cli import app

_SMOKE = Path(__file__).parents[1] / "pipelines" / "four_rooms_nav_smoke.yaml"

# Many tests compile the same update again: in a subprocess (signals, multi-host, devices) or after
# `compile_method`'s cache evicted it.  A persistent cache, fresh for this session and inherited by
# subprocesses (set before JAX is imported), reads such a compile back: about half the CPU time
# of tests/test_crash_safety.py.  Compiled code is the same either way.
_XLA_CACHE = tempfile.mkdtemp(prefix="secli-tests-xla-")
atexit.register(shutil.rmtree, _XLA_CACHE, ignore_errors=True)
os.environ.setdefault("JAX_COMPILATION_CACHE_DIR", _XLA_CACHE)
os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "0")


@pytest.fixture(scope="session")
def smoke_pipeline() -> Path:
    """pipelines/four_rooms_nav_smoke.yaml: 20 updates, a checkpoint every 5, a log line every 2."""
    return _SMOKE


@pytest.fixture(scope="session")
def runner() -> CliRunner:
    """Runs `secli` commands in-process (`runner.invoke(app, [...])`)."""
    return CliRunner()


@pytest.fixture(scope="session")
def smoke_cli(runner: CliRunner, smoke_pipeline: Path) -> Callable[..., Result]:
    """`smoke_cli(run_dir, *args, command="train")` runs
    `secli COMMAND SMOKE_PIPELINE --run-dir RUN_DIR ARGS...` in-process."""

    def invoke(run_dir: Path, *args: str, command: str = "train") -> Result:
        return runner.invoke(app, [command, str(smoke_pipeline), "--run-dir", str(run_dir), *args])

    return invoke


@pytest.fixture(scope="session")
def reference(tmp_path_factory: pytest.TempPathFactory, smoke_cli: Callable[..., Result]) -> Path:
    """An uninterrupted run of the smoke pipeline: 20 updates, checkpoints 0, 10, 15, 20.

    Shared: tests copy it before changing it."""
    run_dir = tmp_path_factory.mktemp("reference") / "run"
    result = smoke_cli(run_dir)
    assert result.exit_code == 0, result.output
    return run_dir


@pytest.fixture(scope="session")
def smoke_run(tmp_path_factory: pytest.TempPathFactory, smoke_cli: Callable[..., Result]):
    """(run dir, output) of `secli run` of the smoke pipeline: trained to 20, then evaluated."""
    run_dir = tmp_path_factory.mktemp("smoke-run") / "run"
    result = smoke_cli(run_dir, command="run")
    assert result.exit_code == 0, result.output
    return run_dir, result.output
