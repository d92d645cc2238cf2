"""Nothing lost, nothing silently restarted: what --force may delete, when --resume refuses,
the run's record after a no-op resume, signals at every moment of a start, the export's
destination, and environment variables that JAX cannot use, each as one line with its exit code.

In-process where no signal or environment variable is involved (`smoke_cli`, the shared
`reference` run); real subprocesses otherwise.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from secli.cli import app, main
from secli.config import dump_yaml, load_pipeline
from secli.errors import ExitCode
from secli.run import evaluate as eval_stage
from secli.run.checkpoint import Checkpoints

EVAL = ("--samples", "64", "--repeats", "1")


def _copy(reference: Path, tmp_path: Path) -> Path:
    run_dir = tmp_path / "run"
    shutil.copytree(reference, run_dir)
    return run_dir


def _snapshot(run_dir: Path) -> dict[str, bytes]:
    """Every file under `run_dir` (relative path -> bytes)."""
    return {str(p.relative_to(run_dir)): p.read_bytes() for p in run_dir.rglob("*") if p.is_file()}


def _one_line(result, code: int) -> str:
    assert result.exit_code == code, result.output
    [line] = result.stderr.splitlines()
    assert line.startswith("secli: error: ")
    return line


# ----------------------------------------------------------------------------------- --force
@pytest.mark.parametrize(
    "foreign", ["checkpoints/other_run/model.bin", "checkpoints/README.txt", "figures/notes.txt"]
)
def test_force_refuses_what_is_not_this_runs_checkpoint(
    smoke_cli, tmp_path: Path, reference: Path, foreign: str
) -> None:
    """A valid config.yaml does not make checkpoints/ (or figures/) all secli's: another run's
    folder or a user's file there is named, and nothing is deleted."""
    run_dir = _copy(reference, tmp_path)
    path = run_dir / foreign
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("the user's")
    before = _snapshot(run_dir)
    line = _one_line(smoke_cli(run_dir, "--force"), 2)
    assert "--force deletes only" in line and str(run_dir.joinpath(*foreign.split("/")[:2])) in line
    assert _snapshot(run_dir) == before


def test_force_deletes_step_and_temporary_folders(
    smoke_cli, tmp_path: Path, reference: Path
) -> None:
    run_dir = _copy(reference, tmp_path)
    (run_dir / "checkpoints" / "25.orbax-checkpoint-tmp-1766300000").mkdir()  # a killed save
    (run_dir / "damaged-checkpoints" / "30.1").mkdir(parents=True)  # set aside twice
    result = smoke_cli(run_dir, "--force", "--set", "train.updates=2")
    assert result.exit_code == 0, result.output
    assert Checkpoints(run_dir / "checkpoints").steps() == [0, 2]
    assert sorted(os.listdir(run_dir / "checkpoints")) == ["0", "2"]
    assert not (run_dir / "damaged-checkpoints").exists()


# ---------------------------------------------------------------------------------- --resume
def _delete_checkpoints(run_dir: Path) -> None:
    shutil.rmtree(run_dir / "checkpoints")


def _file_for_checkpoints(run_dir: Path) -> None:
    _delete_checkpoints(run_dir)
    (run_dir / "checkpoints").write_text("")


def _empty_checkpoints(run_dir: Path) -> None:
    _delete_checkpoints(run_dir)
    (run_dir / "checkpoints").mkdir()


@pytest.mark.parametrize(
    ("damage", "found"),
    [
        (_delete_checkpoints, "checkpoints is missing"),
        (_file_for_checkpoints, "checkpoints is a file"),
        (_empty_checkpoints, "checkpoints holds no saved checkpoint"),
    ],
)
def test_resume_without_a_checkpoint_refuses_and_changes_nothing(
    smoke_cli, tmp_path: Path, reference: Path, damage, found: str
) -> None:
    """--resume never starts over silently, and writes nothing before a restore succeeded (it
    used to truncate metrics.jsonl to the new run's lines)."""
    run_dir = _copy(reference, tmp_path)
    damage(run_dir)
    before = _snapshot(run_dir)
    for _ in range(2):
        line = _one_line(smoke_cli(run_dir, "--resume"), 2)
        assert "nothing to resume" in line and found in line and "--force" in line
        assert _snapshot(run_dir) == before


def test_a_run_that_never_saved_is_started_by_a_plain_train(
    smoke_cli, runner, smoke_pipeline: Path, tmp_path: Path
) -> None:
    """config.yaml and an empty checkpoints/ (a run stopped before its first save): --resume says
    how to start it, a plain train of the same pipeline starts it; another pipeline's is refused
    with advice."""
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    config = runner.invoke(app, ["validate", str(smoke_pipeline), "--print"]).stdout
    (run_dir / "config.yaml").write_text(config)
    (run_dir / "checkpoints").mkdir()
    line = _one_line(smoke_cli(run_dir, "--resume"), 2)
    assert "nothing to resume" in line and "start the run without --resume" in line
    line = _one_line(smoke_cli(run_dir, "--set", "seed=7"), 2)
    assert "config.yaml is another pipeline's config" in line and "--force" in line
    result = smoke_cli(run_dir, "--set", "train.updates=2")
    assert result.exit_code == 0, result.output
    assert Checkpoints(run_dir / "checkpoints").steps() == [0, 2]


def test_a_corrupt_meta_is_set_aside_on_resume(
    smoke_cli, runner, tmp_path: Path, reference: Path
) -> None:
    run_dir = _copy(reference, tmp_path)
    (run_dir / "checkpoints" / "20" / "meta" / "metadata").write_text("{not json")
    line = _one_line(runner.invoke(app, ["eval", str(run_dir), *EVAL]), 2)
    assert "checkpoints/20: cannot restore checkpoint" in line and "pass --step 15" in line
    result = smoke_cli(run_dir, "--resume")
    assert result.exit_code == 0, result.output
    assert "warning: " in result.stdout and (run_dir / "damaged-checkpoints" / "20").is_dir()
    assert "updates 15 -> 20" in result.stdout


def test_a_checkpoint_of_another_structure_is_one_line(
    runner, tmp_path: Path, reference: Path
) -> None:
    """A checkpoint whose state does not fit the run's config (another network size)."""
    run_dir = _copy(reference, tmp_path)
    config = run_dir / "config.yaml"
    config.write_text(dump_yaml(load_pipeline(config, ["method.policy_hidden=[7]"])))
    line = _one_line(runner.invoke(app, ["eval", str(run_dir), *EVAL]), 2)
    assert "cannot restore checkpoint" in line and "no checkpoint of this run restores" in line


def test_step_against_a_step_folder(runner, tmp_path: Path, reference: Path) -> None:
    line = _one_line(
        runner.invoke(app, ["eval", str(reference / "checkpoints" / "15"), "--step", "10"]), 2
    )
    assert "is the checkpoint of update 15, not 10" in line


def test_eval_of_a_checkpoint_that_retention_deletes_reads_the_new_latest(
    runner, tmp_path: Path, reference: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A live run with keep: 1 deletes the checkpoint eval is about to read: not "partial or
    damaged", not "--step 0": the new latest is read."""
    run_dir = _copy(reference, tmp_path)
    real = Checkpoints.restore

    def retention_first(self, abstract, update=None):
        if update == 20 and (run_dir / "checkpoints" / "20").exists():
            shutil.rmtree(run_dir / "checkpoints" / "20")  # as the live run's retention does
        return real(self, abstract, update)

    monkeypatch.setattr(Checkpoints, "restore", retention_first)
    result = runner.invoke(app, ["eval", str(run_dir), *EVAL, "--json"])
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["update"] == 15 and result.stderr == ""


# ----------------------------------------------------------------------------- --export-samples
def test_export_destination_is_checked_before_evaluating(
    runner, tmp_path: Path, reference: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def no_evaluation(*args, **kwargs):
        raise AssertionError("evaluated before the destination was checked")

    monkeypatch.setattr(eval_stage, "load_skillset", no_evaluation)
    missing = tmp_path / "missing" / "out.npz"
    line = _one_line(
        runner.invoke(app, ["eval", str(reference), *EVAL, "--export-samples", str(missing)]), 2
    )
    assert f"no such directory {missing.parent}" in line


def test_export_into_a_folder_and_a_failed_write(
    runner, tmp_path: Path, reference: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A folder gets `<name>_update<N>.npz` inside it (not `DIR.npz` beside it); a write that
    fails (a full disk) prints the result first, names the file, leaves no file, and the result
    still reaches eval.jsonl."""
    run_dir = _copy(reference, tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    result = runner.invoke(app, ["eval", str(run_dir), *EVAL, "--export-samples", str(out)])
    assert result.exit_code == 0, result.output
    written = out / "four_rooms_nav_smoke_update20.npz"
    assert sorted(os.listdir(out)) == [written.name] and not (tmp_path / "out.npz").exists()
    assert set(np.load(written)) >= {"z", "state_n", "rep_state_n", "phi", "mi_nats"}

    def full(file, **arrays):
        file.write(b"PK partial")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(np, "savez", full)
    target = tmp_path / "full.npz"
    args = ["eval", str(run_dir), *EVAL, "--json", "--export-samples", str(target)]
    result = runner.invoke(app, args)
    line = _one_line(result, ExitCode.DISK)
    assert str(target) in line and "No space left on device" in line
    printed = json.loads(result.stdout)
    assert printed["update"] == 20  # the result reached the user first
    assert not target.exists() and sorted(os.listdir(tmp_path)) == ["out", "run"]
    last = json.loads((run_dir / "eval.jsonl").read_text().splitlines()[-1])
    assert last["mi_nats"] == printed["mi_nats"] and last["export"] is None


# ------------------------------------------------------------------------ arguments, messages
def test_an_empty_run_dir_is_refused(smoke_pipeline: Path, tmp_path: Path, capsys) -> None:
    """`--run-dir ""` would be the working directory."""
    for args in (["--run-dir", ""], ["--run-dir="]):
        with pytest.raises(SystemExit) as exit_:
            main(["train", str(smoke_pipeline), *args])
        assert exit_.value.code == 2
        [line] = capsys.readouterr().err.splitlines()
        assert line.startswith("secli: error: --run-dir: empty value")


def test_a_full_disk_while_saving_names_the_folder(
    smoke_cli, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """tensorstore reports a full disk as RESOURCE_EXHAUSTED, its path cut: secli names the
    checkpoints folder, exit 5."""
    from secli.run import train as stages

    def full(*args, **kwargs):
        raise ValueError('RESOURCE_EXHAUSTED: Error writing local file "/tmp/x/checkpoints/5.orb')

    monkeypatch.setattr(stages, "compile_method", full)
    run_dir = tmp_path / "run"
    line = _one_line(smoke_cli(run_dir), ExitCode.DISK)
    assert f"{run_dir / 'checkpoints'}: cannot write a checkpoint" in line and "--resume" in line


# ------------------------------------------------------------------------------- subprocesses
def _env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("XLA_FLAGS", "JAX_PLATFORMS")}
    return {**env, **extra}


def _secli(*args: str, env: dict[str, str], timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "secli", *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=timeout,
    )


@pytest.mark.parametrize(
    ("variable", "value", "said"),
    [
        ("XLA_FLAGS", "garbage", "neither a flag"),
        ("XLA_FLAGS", "--xla_force_host_platform_device_count=0", "devices >= 1"),
        ("JAX_PLATFORMS", "cdua", "unknown platform 'cdua'"),
    ],
)
def test_an_unusable_jax_variable_is_one_line(
    smoke_pipeline: Path, tmp_path: Path, variable: str, value: str, said: str
) -> None:
    """Checked before JAX is imported: XLA aborts the process on a malformed XLA_FLAGS."""
    r = _secli(
        "train",
        str(smoke_pipeline),
        "--run-dir",
        str(tmp_path / "r"),
        env=_env(**{variable: value}),
    )
    assert r.returncode == 2, r.stderr
    [line] = r.stderr.splitlines()
    assert line.startswith(f"secli: error: {variable}=") and said in line
    assert not (tmp_path / "r").exists()


@pytest.mark.slow
def test_a_platform_this_machine_lacks_is_one_line(smoke_pipeline: Path, tmp_path: Path) -> None:
    import jax

    if any(d.platform != "cpu" for d in jax.devices()):
        pytest.skip("this machine has an accelerator")
    r = _secli(
        "train",
        str(smoke_pipeline),
        "--run-dir",
        str(tmp_path / "r"),
        env=_env(JAX_PLATFORMS="cuda"),
    )
    assert r.returncode == 2, r.stderr
    [line] = r.stderr.splitlines()
    assert line.startswith("secli: error: JAX cannot start a backend")
    assert "JAX_PLATFORMS='cuda'" in line
    assert not (tmp_path / "r").exists()


@pytest.mark.slow
def test_the_corrupt_checkpoint_fallback_prints_no_traceback(
    smoke_pipeline: Path, tmp_path: Path, reference: Path
) -> None:
    """tensorstore's reads of the checkpoint that failed finish after orbax's event loop closed
    (hundreds of lines of 'Event loop is closed'); the user sees one warning."""
    run_dir = _copy(reference, tmp_path)
    for path in (run_dir / "checkpoints" / "20" / "state").rglob("*"):
        if path.is_file() and path.parent.name == "d":
            path.write_bytes(path.read_bytes()[:10])
    r = _secli("train", str(smoke_pipeline), "--run-dir", str(run_dir), "--resume", env=_env())
    assert r.returncode == 0, r.stderr
    assert r.stderr == "", r.stderr[:2000]
    assert "warning: " in r.stdout and "updates 15 -> 20" in r.stdout


def _dir_is_accepted(smoke_cli, run_dir: Path) -> None:
    """A plain `secli train` (or, with a saved checkpoint, `--resume`) accepts `run_dir`."""
    saved = (run_dir / "checkpoints").is_dir() and Checkpoints(run_dir / "checkpoints").steps()
    args = ["--resume"] if saved else []
    result = smoke_cli(run_dir, "--set", "train.updates=2", *args)
    assert result.exit_code == 0, (args, result.output)


@pytest.mark.slow
def test_a_signal_at_any_moment_of_the_start_exits_cleanly(
    smoke_cli, smoke_pipeline: Path, tmp_path: Path
) -> None:
    """SIGINT or SIGTERM while Python and JAX import, while the update compiles, during the first
    update: its exit code (130 or 143), one line, no crash (it used to segfault, exit 139, after
    a KeyboardInterrupt raised inside JAX), and a directory a plain `secli train` accepts."""
    moments = [(0.3, signal.SIGTERM, 1), (1.5, signal.SIGINT, 1), (4.0, signal.SIGTERM, 1)]
    # Twice: the second one interrupts at once, inside XLA's work; the interpreter's teardown
    # then crashed (exit -11) until secli exits without it after a signal.
    moments += [(7.0, signal.SIGINT, 1), (9.0, signal.SIGINT, 2), (11.0, signal.SIGTERM, 1)]
    for i, (delay, sig, times) in enumerate(moments):
        run_dir = tmp_path / f"run{i}"
        proc = subprocess.Popen(
            [sys.executable, "-m", "secli", "train", str(smoke_pipeline), "--run-dir", str(run_dir)]
            + ["--set", "train.updates=100000", "--set", "train.checkpoint_every=1000"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=_env(),
        )
        time.sleep(delay)
        for _ in range(times):
            proc.send_signal(sig)
            time.sleep(0.3)
        _, err = proc.communicate(timeout=300)
        want = 143 if sig == signal.SIGTERM else 130
        assert proc.returncode == want, (delay, sig, times, proc.returncode, err[-3000:])
        [line] = err.splitlines()
        assert line.startswith("interrupted"), (delay, line)
        assert not (run_dir / ".secli.lock").exists()
        if run_dir.exists():
            _dir_is_accepted(smoke_cli, run_dir)


def test_a_signal_during_the_eval_stage_of_run(
    smoke_cli, tmp_path: Path, reference: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Not "before training started; nothing saved": training is whole, the line gives the
    command that runs the remaining stages, and the exit code is the signal's."""
    from secli.run import pipeline

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt("SIGTERM")

    monkeypatch.setattr(pipeline, "evaluate_run", interrupted)
    run_dir = _copy(reference, tmp_path)
    result = smoke_cli(run_dir, "--resume", command="run")
    assert result.exit_code == ExitCode.SIGTERM, result.output
    [line] = result.stderr.splitlines()
    assert line.startswith("interrupted after training to update 20 (saved)"), line
    assert line.endswith(f"--run-dir {run_dir} --resume") and "secli run " in line
