"""`secli eval` (and `secli run`): the result record, the sample export, targets and errors."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from secli.cli import app

KEYS = {
    "mi_nats",
    "mi_stderr",
    "mi_underlying_nats",
    "mi_underlying_stderr",
    "posterior_net",
    "per_repeat",
    "skills_approx",
    "phi",
    "skill_dim",
    "h_z_nats",
    "train_bound_nats",
    "no_information_nats",
    "samples",
    "repeats",
    "env",
    "method",
    "update",
}


def _eval(runner, *args: str):
    return runner.invoke(app, ["eval", *map(str, args)])


def _evals(run_dir: Path) -> list[dict]:
    return [json.loads(line) for line in (run_dir / "eval.jsonl").read_text().splitlines()]


@pytest.fixture(scope="module")
def run_dir(smoke_cli, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A smoke run made by `secli run` (train, then eval)."""
    run_dir = tmp_path_factory.mktemp("eval") / "run"
    result = smoke_cli(run_dir, command="run")
    assert result.exit_code == 0, result.output
    assert "trained to update 20/20" in result.stdout
    assert "skillset size" in result.stdout and "distinguishable skills" in result.stdout
    assert "no information  -0.353 nats" in result.stdout
    return run_dir


def test_run_evaluates_the_latest_checkpoint(run_dir: Path) -> None:
    [record] = _evals(run_dir)
    assert set(record) >= KEYS
    assert record["update"] == 20 and record["samples"] == 512 and record["repeats"] == 2
    assert len(record["per_repeat"]) == 2
    assert record["mi_nats"] == pytest.approx(np.mean(record["per_repeat"]))
    assert record["skills_approx"] == pytest.approx(np.exp(record["mi_nats"]))
    last = json.loads((run_dir / "metrics.jsonl").read_text().splitlines()[-1])
    assert record["train_bound_nats"] == last["mi_train"]


def test_eval_json_on_a_step_folder_with_export(runner, run_dir: Path, tmp_path: Path) -> None:
    before = sorted(p.relative_to(run_dir) for p in run_dir.rglob("*"))
    npz = tmp_path / "samples.npz"
    result = _eval(
        runner,
        run_dir / "checkpoints" / "10",
        "--json",
        *("--samples", 64, "--repeats", 2, "--seed", 1),
        *("--export-samples", npz, "--rep-skills", 4, "--rep-rollouts", 3),
    )
    assert result.exit_code == 0, result.output
    record = json.loads(result.stdout)  # stdout is exactly one JSON object
    assert set(record) >= KEYS
    assert (record["update"], record["samples"], record["repeats"]) == (10, 64, 2)
    assert record["no_information_nats"] == pytest.approx(-0.353, abs=1e-3)
    at_10 = [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]
    assert record["train_bound_nats"] == next(r["mi_train"] for r in at_10 if r["update"] == 10)
    with np.load(npz) as f:
        shapes = {key: f[key].shape for key in f.files}
        assert float(f["mi_nats"]) == pytest.approx(record["mi_nats"])
    assert shapes == {
        "z": (64, 2),
        "obs_n": (64, 2),
        "state_n": (64, 2),
        "rep_z": (4, 2),
        "rep_state_n": (4, 3, 2),
        "phi": (),
        "mi_nats": (),
    }
    # The only write into the run directory is one more eval.jsonl line.
    assert sorted(p.relative_to(run_dir) for p in run_dir.rglob("*")) == before
    assert _evals(run_dir)[-1]["update"] == 10


def test_eval_update_zero_has_no_training_bound(runner, run_dir: Path) -> None:
    result = _eval(runner, run_dir, "--step", 0, "--samples", 64, "--repeats", 1)
    assert result.exit_code == 0, result.output
    assert "at update 0" in result.stdout and "none logged at or before" in result.stdout
    assert _evals(run_dir)[-1]["train_bound_nats"] is None


def _broken(run_dir: Path, tmp_path: Path, how: str) -> Path:
    copy = tmp_path / "copy"
    shutil.copytree(run_dir, copy)
    if how == "no checkpoints":
        shutil.rmtree(copy / "checkpoints")
    elif how == "corrupt":
        for path in (copy / "checkpoints" / "20" / "state").iterdir():
            if path.is_dir():
                shutil.rmtree(path)
            else:
                path.write_bytes(b"garbage")
    elif how == "bad config":
        text = (copy / "config.yaml").read_text().replace("batch: 16", "batch: -1")
        (copy / "config.yaml").write_text(text)
    return copy


@pytest.mark.parametrize(
    ("how", "args", "message"),
    [
        ("missing", [], "no such directory"),
        ("no checkpoints", [], "no checkpoint"),
        ("ok", ["--step", 7], "no checkpoint at update 7; available: 0, 10, 15, 20"),
        ("corrupt", [], "cannot restore checkpoint"),
        ("bad config", [], "config.yaml: method.batch: expected an integer >= 2, got -1"),
        ("not a run", [], "neither a run directory"),
        ("ok", ["--export-samples", "/no/such/folder/x"], "no such directory /no/such/folder"),
    ],
)
def test_eval_errors_are_one_line(
    runner, run_dir: Path, tmp_path: Path, how: str, args: list, message: str
) -> None:
    target = {
        "missing": tmp_path / "nope",
        "not a run": tmp_path,
        "ok": run_dir,
    }.get(how) or _broken(run_dir, tmp_path, how)
    result = _eval(runner, target, *args)
    assert result.exit_code == 2, result.output
    [line] = result.stderr.splitlines()
    assert line.startswith("secli: error: ") and message in line
