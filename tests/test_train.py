"""`secli train` / `secli run` and the checkpoints: run directory, resume, refusals, NaN, Ctrl-C.

All runs use the smoke pipeline (20 updates, a checkpoint every 5, a log line every 2); the
compiled update is shared by every run in the process (`secli.run.compiled.compile_method`).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from secli.cli import app
from secli.config import load_pipeline
from secli.run import train as stages
from secli.run.checkpoint import Checkpoints

TIMING = ("wall_s", "updates_per_s")


def _metrics(run_dir: Path) -> list[dict]:
    return [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]


def _assert_same_metrics(got: list[dict], want: list[dict]) -> None:
    assert [r["update"] for r in got] == [r["update"] for r in want]
    for g, w in zip(got, want, strict=True):
        assert g.keys() == w.keys()
        for key in g.keys() - set(TIMING):
            assert g[key] == pytest.approx(w[key], rel=1e-5, abs=1e-6), (g["update"], key)


def _steps(run_dir: Path) -> list[int]:
    return Checkpoints(run_dir / "checkpoints").steps()


def _patch_step(monkeypatch: pytest.MonkeyPatch, wrap) -> None:
    """Make every run's update go through `wrap(step, state, key, update)`."""
    real = stages.compile_method

    def compiled(cfg, devices=1):
        c = real(cfg, devices)
        return c._replace(update_at=lambda s, k, u: wrap(c.update_at, s, k, u))

    monkeypatch.setattr(stages, "compile_method", compiled)


def test_train_writes_the_run_directory(smoke_pipeline, reference: Path) -> None:
    assert load_pipeline(reference / "config.yaml") == load_pipeline(smoke_pipeline)
    lines = _metrics(reference)
    assert [r["update"] for r in lines] == list(range(2, 21, 2))
    assert {"update", "wall_s", "mi_train", "phi", "critic_loss", "updates_per_s"} <= set(lines[0])
    assert all(isinstance(v, int | float) for r in lines for v in r.values())
    assert lines[-1]["wall_s"] >= lines[0]["wall_s"] > 0
    assert _steps(reference) == [0, 10, 15, 20]  # keep 3, and update 0 always


def test_train_prints_devices_and_policy_size(smoke_cli, tmp_path: Path) -> None:
    result = smoke_cli(tmp_path / "run", "--set", "train.updates=2")
    assert result.exit_code == 0, result.output
    assert "devices: " in result.stdout and "|π| = 58" in result.stdout
    assert "update 2/2  mi " in result.stdout and " upd/s" in result.stdout


def test_checkpoint_round_trip(smoke_pipeline, tmp_path: Path) -> None:
    cfg = load_pipeline(smoke_pipeline)
    core = stages.compile_method(cfg)
    state = core.init(jax.random.PRNGKey(3))
    later = jax.tree.map(lambda x: x + 1, state)
    with Checkpoints(tmp_path / "ck", keep=2) as ckpt:
        for update in (0, 5, 10, 15):
            ckpt.save(update, later if update else state, {"update": update, "wall_s": 1.0})
        ckpt.save(15, state, {"update": -1})  # already saved: a no-op
    ckpt = Checkpoints(tmp_path / "ck")
    assert ckpt.steps() == [0, 10, 15]
    abstract = jax.eval_shape(core.init, jax.random.PRNGKey(0))
    for update, want in ((None, later), (0, state)):
        got, meta = ckpt.restore(abstract, update)
        assert type(got) is type(want)
        assert jax.tree.structure(got) == jax.tree.structure(want)
        for a, b in zip(jax.tree.leaves(got), jax.tree.leaves(want), strict=True):
            np.testing.assert_allclose(a, b)
        assert meta["update"] == (update if update is not None else 15)


# A run extended by --resume keeps an exact schedule when its length is a count: `updates` (the
# default) would stretch it to the new train.updates.
PINNED = ("--set", "method.actor_lr_decay=20")  # the reference's own length


def _final_state(run_dir: Path):
    cfg = load_pipeline(run_dir / "config.yaml")
    abstract = jax.eval_shape(stages.compile_method(cfg).init, jax.random.PRNGKey(cfg.seed))
    return Checkpoints(run_dir / "checkpoints").restore(abstract)


def test_resume_equals_uninterrupted(smoke_cli, tmp_path: Path, reference: Path) -> None:
    """Bit for bit: the whole state a resumed run ends with is the uninterrupted run's."""
    run_dir = tmp_path / "run"
    assert smoke_cli(run_dir, "--set", "train.updates=10", *PINNED).exit_code == 0
    result = smoke_cli(run_dir, "--resume", *PINNED)
    assert result.exit_code == 0, result.output
    _assert_same_metrics(_metrics(run_dir), _metrics(reference))
    assert load_pipeline(run_dir / "config.yaml").train.updates == 20
    (got, got_meta), (want, want_meta) = _final_state(run_dir), _final_state(reference)
    assert got_meta["update"] == want_meta["update"] == 20 and got_meta["key"] == want_meta["key"]
    assert jax.tree.structure(got) == jax.tree.structure(want)
    for a, b in zip(jax.tree.leaves(got), jax.tree.leaves(want), strict=True):
        assert np.array_equal(np.asarray(a), np.asarray(b)), "resume is not bit-for-bit"


def test_resume_after_a_hard_kill_between_checkpoints(
    smoke_cli, tmp_path: Path, reference: Path
) -> None:
    run_dir = tmp_path / "run"
    assert smoke_cli(run_dir, "--set", "train.updates=13", *PINNED).exit_code == 0
    # A kill after update 13's line but before its checkpoint landed, mid-way through a line:
    shutil.rmtree(run_dir / "checkpoints" / "13")
    with (run_dir / "metrics.jsonl").open("a") as out:
        out.write(json.dumps({"update": 14, "mi_train": 9.0}) + '\n{"update": 15, "mi_')
    result = smoke_cli(run_dir, "--resume", *PINNED)
    assert result.exit_code == 0, result.output
    _assert_same_metrics(_metrics(run_dir), _metrics(reference))


def test_refuses_an_existing_run_without_resume_or_force(
    smoke_cli, tmp_path: Path, reference: Path
) -> None:
    run_dir = tmp_path / "run"
    shutil.copytree(reference, run_dir)
    result = smoke_cli(run_dir)
    assert result.exit_code == 2
    [line] = result.stderr.splitlines()
    assert str(run_dir) in line and "--resume" in line and "--force" in line
    (run_dir / "eval.jsonl").write_text("{}\n")
    (run_dir / "figures").mkdir()
    (run_dir / "figures" / "h_sn.png").write_bytes(b"stale")
    (run_dir / "mine.txt").write_text("the user's")
    result = smoke_cli(run_dir, "--force", "--set", "train.updates=4")
    assert result.exit_code == 0, result.output
    assert not (run_dir / "eval.jsonl").exists() and not (run_dir / "figures").exists()
    assert (run_dir / "mine.txt").read_text() == "the user's"  # not a file secli writes
    assert _steps(run_dir) == [0, 4] and _metrics(run_dir)[-1]["update"] == 4


@pytest.mark.parametrize("config", [None, "not: [a, pipeline"])
def test_force_refuses_a_directory_secli_did_not_write(smoke_cli, tmp_path: Path, config) -> None:
    """--force deletes only a secli run: a user's own checkpoints/ survives, one line, exit 2."""
    precious = tmp_path / "checkpoints" / "precious_run" / "model.bin"
    precious.parent.mkdir(parents=True)
    precious.write_bytes(b"weights")
    if config is not None:
        (tmp_path / "config.yaml").write_text(config)
    result = smoke_cli(tmp_path, "--force")
    assert result.exit_code == 2
    [line] = result.stderr.splitlines()
    assert "--force deletes only" in line and "precious_run" in line
    assert precious.read_bytes() == b"weights"


@pytest.mark.parametrize("args", [[], ["--set", "train.updates=15"]])
def test_resume_of_a_finished_run_says_so_and_changes_nothing(
    smoke_cli, tmp_path: Path, reference: Path, args: list[str]
) -> None:
    """A no-op resume (even with a smaller train.updates) leaves config.yaml as the run was
    trained: its record must not say updates: 15 of a run trained to 20."""
    run_dir = tmp_path / "run"
    shutil.copytree(reference, run_dir)
    before = {name: (run_dir / name).read_text() for name in ("metrics.jsonl", "config.yaml")}
    result = smoke_cli(run_dir, "--resume", *args)
    assert result.exit_code == 0, result.output
    assert "already trained to update 20" in result.stdout
    assert {name: (run_dir / name).read_text() for name in before} == before


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--resume", "--set", "seed=1"], "differs from the run's config.yaml in seed"),
        (["--resume", "--set", "method.batch=8"], "in method.batch"),
        (["--resume", "--force"], "--resume and --force exclude each other"),
    ],
)
def test_resume_errors(smoke_cli, tmp_path: Path, args: list[str], message: str) -> None:
    run_dir = tmp_path / "run"
    assert smoke_cli(run_dir, "--set", "train.updates=1").exit_code == 0
    result = smoke_cli(run_dir, *args)
    assert result.exit_code == 2
    [line] = result.stderr.splitlines()
    assert message in line


def test_resume_of_nothing_is_an_error(smoke_cli, tmp_path: Path) -> None:
    result = smoke_cli(tmp_path / "missing", "--resume")
    assert result.exit_code == 2
    assert "not a run directory (no config.yaml)" in result.stderr


def test_nan_metric_stops_training_and_keeps_the_last_checkpoint(
    smoke_cli, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def poisoned(step, state, key, update):
        state, metrics = step(state, key, update)
        return state, {**metrics, "mi_train": jnp.where(update >= 6, jnp.nan, metrics["mi_train"])}

    _patch_step(monkeypatch, poisoned)
    run_dir = tmp_path / "run"
    result = smoke_cli(run_dir)
    assert result.exit_code == 3  # ExitCode.DIVERGED
    [line] = result.stderr.splitlines()
    assert "diverged at update 8" in line and "mi_train=nan" in line
    assert "last good checkpoint: update 5" in line
    assert _steps(run_dir) == [0, 5]
    assert [r["update"] for r in _metrics(run_dir)] == [2, 4, 6]


def test_non_finite_state_is_never_saved(
    smoke_cli, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def poisoned(step, state, key, update):
        state, metrics = step(state, key, update)
        if update >= 2:
            state = jax.tree.map(lambda x: x * jnp.nan if x.dtype == jnp.float32 else x, state)
        return state, metrics

    _patch_step(monkeypatch, poisoned)
    run_dir = tmp_path / "run"
    result = smoke_cli(run_dir, "--set", "train.log_every=100")
    assert result.exit_code == 3
    assert "diverged at update 5: non-finite state" in result.stderr
    assert _steps(run_dir) == [0]


def test_ctrl_c_saves_a_checkpoint_and_resume_continues(
    smoke_cli, tmp_path: Path, reference: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def interrupted(step, state, key, update):
        if update == 7:
            raise KeyboardInterrupt
        return step(state, key, update)

    _patch_step(monkeypatch, interrupted)
    run_dir = tmp_path / "run"
    result = smoke_cli(run_dir)
    assert result.exit_code == 130
    [line] = result.stderr.splitlines()
    assert line.startswith("interrupted at update 7; checkpoint saved; resume with: secli train ")
    assert line.endswith(f"--run-dir {run_dir} --resume")
    assert 7 in _steps(run_dir)
    monkeypatch.undo()
    result = smoke_cli(run_dir, "--resume")
    assert result.exit_code == 0, result.output
    _assert_same_metrics(_metrics(run_dir), _metrics(reference))


@pytest.mark.parametrize("command", ["train", "eval", "run"])
def test_help_has_an_example(runner, command: str) -> None:
    result = runner.invoke(app, [command, "--help"])
    assert result.exit_code == 0
    assert "Example: secli " + command in result.stdout


def test_train_minutes_stops_at_a_log_line_with_a_checkpoint(smoke_cli, tmp_path: Path) -> None:
    """train.minutes: a budget of the run's wall_s, checked at log lines; --resume extends it."""
    run_dir = tmp_path / "run"
    budget = ["--set", "train.updates=1000000", "--set", "train.log_every=5"]
    result = smoke_cli(run_dir, *budget, "--set", "train.minutes=0.000001")  # 60 µs: the first line
    assert result.exit_code == 0, result.output
    assert "or 1e-06 minutes of training" in result.stdout
    assert "trained to update 5/1000000 (train.minutes reached" in result.stdout
    assert _steps(run_dir) == [0, 5] and _metrics(run_dir)[-1]["update"] == 5
    result = smoke_cli(run_dir, *budget, "--set", "train.minutes=0.000001", "--resume")
    assert "already trained to update 5 (train.minutes = 1e-06)" in result.stdout
    wall = _metrics(run_dir)[-1]["wall_s"]
    result = smoke_cli(
        run_dir,
        *budget,
        "--set",
        f"train.minutes={(wall + 0.5) / 60}",
        "--resume",
    )
    assert result.exit_code == 0, result.output
    lines = _metrics(run_dir)
    assert lines[-1]["update"] > 5 and lines[-1]["wall_s"] >= wall + 0.5
    assert lines[-2]["wall_s"] < wall + 0.5  # it stopped at the first line past the budget
