"""Crashes lose nothing: the run-directory lock, SIGTERM / Ctrl-C / SIGKILL in a real process,
damaged checkpoints, and file-system errors as one line.

The signal tests run `secli train` in a subprocess on the smoke pipeline; the rest run in-process.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from secli.cli import app
from secli.run.checkpoint import Checkpoints
from secli.run.failures import stop_on_signal

TIMING = ("wall_s", "updates_per_s")


def _metrics(run_dir: Path) -> list[dict]:
    return [json.loads(line) for line in (run_dir / "metrics.jsonl").read_text().splitlines()]


def _same_metrics(got: list[dict], want: list[dict]) -> None:
    assert [r["update"] for r in got] == [r["update"] for r in want]
    for g, w in zip(got, want, strict=True):
        for key in g.keys() - set(TIMING):
            assert g[key] == pytest.approx(w[key], rel=1e-5, abs=1e-6), (g["update"], key)


def _secli(*args: str) -> list[str]:
    return [sys.executable, "-m", "secli", *args]


def _start(smoke_pipeline, run_dir: Path, *args: str) -> subprocess.Popen:
    """`secli train` of the smoke pipeline in a subprocess (SIGINT raises KeyboardInterrupt there,
    as in a terminal: pytest does not ignore it)."""
    env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
    return subprocess.Popen(
        _secli("train", str(smoke_pipeline), "--run-dir", str(run_dir), *args),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )


def _wait_for(predicate, timeout_s: float = 120.0, poll_s: float = 0.05) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(poll_s)


def _logged(run_dir: Path) -> bool:
    path = run_dir / "metrics.jsonl"
    return path.exists() and path.stat().st_size > 0


# ------------------------------------------------------------------------------------- the lock
def test_a_live_run_directory_is_refused_and_left_alone(
    smoke_cli, tmp_path: Path, reference: Path
) -> None:
    run_dir = tmp_path / "run"
    shutil.copytree(reference, run_dir)
    live = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)", "secli"])
    try:
        (run_dir / ".secli.lock").write_text(f"{socket.gethostname()} {live.pid}\n")
        before = sorted(p.name for p in (run_dir / "checkpoints").iterdir())
        for args in ([], ["--force"], ["--resume"]):
            result = smoke_cli(run_dir, *args)
            assert result.exit_code == 2, args
            [line] = result.stderr.splitlines()
            assert f"another secli process (PID {live.pid})" in line and "SIGTERM" in line
    finally:
        live.kill()
        live.wait()
    assert sorted(p.name for p in (run_dir / "checkpoints").iterdir()) == before
    assert (run_dir / "config.yaml").exists()


def test_a_lock_whose_pid_is_not_secli_is_called_so(smoke_cli, tmp_path: Path) -> None:
    """PID 1 (init, or whatever reused the PID of a killed run) is no "other secli process"."""
    if "secli" in Path("/proc/1/cmdline").read_bytes().decode(errors="replace"):
        pytest.skip("PID 1 is a secli process here")
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / ".secli.lock").write_text(f"{socket.gethostname()} 1\n")
    result = smoke_cli(run_dir)
    assert result.exit_code == 2
    [line] = result.stderr.splitlines()
    assert "(PID 1) is alive but is not secli" in line and "another secli process" not in line
    assert ".secli.lock" in line and (run_dir / ".secli.lock").exists()


def test_a_stale_lock_is_taken_over_and_released(smoke_cli, tmp_path: Path) -> None:
    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait()  # its PID names no process now
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / ".secli.lock").write_text(f"{socket.gethostname()} {gone.pid}\n")
    result = smoke_cli(run_dir, "--set", "train.updates=2")
    assert result.exit_code == 0, result.output
    assert not (run_dir / ".secli.lock").exists()


def test_a_refused_start_leaves_no_folder(smoke_cli, tmp_path: Path) -> None:
    result = smoke_cli(tmp_path / "missing", "--resume")
    assert result.exit_code == 2
    assert not (tmp_path / "missing").exists()


# ---------------------------------------------------------------------------------- signals
@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_saves_a_checkpoint_and_prints_the_resume_command(
    smoke_pipeline, tmp_path: Path, sig: signal.Signals
) -> None:
    """SIGTERM (schedulers, `kill`) behaves like Ctrl-C: a checkpoint, one line; exit 143 (130
    for Ctrl-C)."""
    run_dir = tmp_path / "run"
    proc = _start(
        smoke_pipeline,
        run_dir,
        "--set",
        "train.updates=1000000",
        "--set",
        "train.checkpoint_every=1000",
    )
    _wait_for(lambda: _logged(run_dir))
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == (143 if sig == signal.SIGTERM else 130), err
    [line] = err.splitlines()  # no traceback, no library log lines
    assert line.startswith("interrupted at update ") and "; checkpoint saved; resume with: " in line
    update = int(line.split()[3].rstrip(";"))
    assert update in Checkpoints(run_dir / "checkpoints").steps()
    assert not (run_dir / ".secli.lock").exists()


def test_the_first_signal_in_the_loop_is_a_request_and_a_second_interrupts() -> None:
    """Inside `stop_on_signal` SIGTERM or SIGINT only records a stop; a second one raises
    KeyboardInterrupt; the handlers from before come back afterwards."""
    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    with stop_on_signal() as stop:
        os.kill(os.getpid(), signal.SIGTERM)
        assert stop.signal == "SIGTERM"
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(1.0)  # the handler runs between bytecodes: well before this ends
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before


@pytest.mark.parametrize(
    ("update", "resumed"), [(10, "updates 10 -> 20"), (20, "already trained to update 20")]
)
def test_a_real_signal_during_a_save_does_not_cut_it_off(
    smoke_cli, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, update: int, resumed: str
) -> None:
    """A real SIGINT that arrives while secli saves update 10 (or the last, 20) lets the save
    finish, and training stops there with that update saved; --resume continues from it.
    (Raised inside the save, as a plain Ctrl-C handler would, it could leave orbax holding a
    lock: a hang.)"""
    real, finished = Checkpoints.save, []

    def save_with_a_signal(self, step, state, meta):
        if step == update and update not in finished:
            os.kill(os.getpid(), signal.SIGINT)
        real(self, step, state, meta)
        finished.append(step)

    monkeypatch.setattr(Checkpoints, "save", save_with_a_signal)
    run_dir = tmp_path / "run"
    result = smoke_cli(run_dir)
    assert result.exit_code == 130, result.output
    [line] = result.stderr.splitlines()
    assert line.startswith(f"interrupted at update {update}; checkpoint saved; resume with: "), line
    assert finished[-1] == update
    monkeypatch.setattr(Checkpoints, "save", real)
    assert update in Checkpoints(run_dir / "checkpoints").steps()
    result = smoke_cli(run_dir, "--resume")
    assert result.exit_code == 0, result.output
    assert resumed in result.stdout


@pytest.mark.parametrize("times", [1, 2])
def test_ctrl_c_while_orbax_writes_prints_one_line_and_keeps_the_checkpoint(
    smoke_cli, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, times: int
) -> None:
    """Ctrl-C arriving just after orbax started an asynchronous write (update 10), once or again
    while secli saves: no traceback or library log line, the write completes, and --resume
    continues from it."""
    real, interrupts = Checkpoints.save, []

    def save_then_interrupt(self, update, state, meta):
        real(self, update, state, meta)
        if update == 10 and len(interrupts) < times:
            interrupts.append(update)
            raise KeyboardInterrupt

    monkeypatch.setattr(Checkpoints, "save", save_then_interrupt)
    run_dir = tmp_path / "run"
    result = smoke_cli(run_dir)
    assert result.exit_code == 130, result.output
    [line] = result.stderr.splitlines()
    said = "checkpoint saved" if times == 1 else "interrupted again while saving it"
    assert line.startswith(f"interrupted at update 10; {said}") and "resume with: " in line, line
    monkeypatch.setattr(Checkpoints, "save", real)
    assert 10 in Checkpoints(run_dir / "checkpoints").steps()
    result = smoke_cli(run_dir, "--resume")
    assert result.exit_code == 0, result.output
    assert "updates 10 -> 20" in result.stdout


@pytest.mark.slow
def test_sigkill_while_a_checkpoint_is_written_then_resume(
    smoke_cli, smoke_pipeline, tmp_path: Path
) -> None:
    """A real SIGKILL while orbax writes a checkpoint; --resume finishes like an uninterrupted
    run (that one in-process)."""
    updates = ("--set", "train.updates=120")
    whole = tmp_path / "whole"
    assert smoke_cli(whole, *updates).exit_code == 0

    ckpts = tmp_path / "run" / "checkpoints"

    def writing() -> bool:  # a step folder that orbax has not finalised yet, past update 2
        names = os.listdir(ckpts) if ckpts.is_dir() else []
        return any("tmp" in n and int(n.split(".")[0]) > 2 for n in names)

    for _ in range(5):  # until the kill lands while a checkpoint is half-written
        run_dir = ckpts.parent
        shutil.rmtree(run_dir, ignore_errors=True)
        proc = _start(smoke_pipeline, run_dir, *updates, "--set", "train.checkpoint_every=1")
        _wait_for(writing, poll_s=0.001)
        proc.kill()
        proc.communicate(timeout=60)
        assert proc.returncode == -signal.SIGKILL
        if writing():  # still there after the kill: it cut a write off
            break
    else:
        pytest.fail("five SIGKILLs missed every checkpoint write")
    assert Checkpoints(ckpts).latest() < 120
    resumed = subprocess.run(
        _secli("train", str(smoke_pipeline), "--run-dir", str(run_dir), "--resume", *updates),
        capture_output=True,
        text=True,
        timeout=300,
        env={k: v for k, v in os.environ.items() if k != "XLA_FLAGS"},
    )
    assert resumed.returncode == 0, resumed.stderr
    _same_metrics(_metrics(run_dir), _metrics(whole))


# ----------------------------------------------------------------------- damaged checkpoints
def _no_metadata(step_dir: Path) -> None:
    (step_dir / "state" / "_METADATA").unlink()


def _truncated(step_dir: Path) -> None:
    for path in (step_dir / "state").rglob("*"):
        if path.is_file() and path.parent.name == "d":
            path.write_bytes(path.read_bytes()[:10])


@pytest.mark.parametrize("damage", [_no_metadata, _truncated])
def test_a_damaged_latest_checkpoint(
    smoke_cli, runner, tmp_path: Path, reference: Path, damage
) -> None:
    run_dir = tmp_path / "run"
    shutil.copytree(reference, run_dir)
    damage(run_dir / "checkpoints" / "20")
    result = runner.invoke(app, ["eval", str(run_dir), "--samples", "64", "--repeats", "1"])
    assert result.exit_code == 2
    [line] = result.stderr.splitlines()
    assert "checkpoints/20: cannot restore checkpoint" in line and "pass --step 15" in line
    if damage is _no_metadata:
        assert "_METADATA is missing" in line and "another version" not in line

    result = smoke_cli(run_dir, "--resume")  # sets the damaged one aside and redoes 15 -> 20
    assert result.exit_code == 0, result.output
    assert "warning: " in result.stdout and "damaged-checkpoints" in result.stdout
    assert (run_dir / "damaged-checkpoints" / "20").is_dir()
    assert Checkpoints(run_dir / "checkpoints").steps() == [0, 10, 15, 20]
    _same_metrics(_metrics(run_dir), _metrics(reference))


def test_no_checkpoint_restores(smoke_cli, tmp_path: Path, reference: Path) -> None:
    run_dir = tmp_path / "run"
    shutil.copytree(reference, run_dir)
    for step_dir in (run_dir / "checkpoints").iterdir():
        _no_metadata(step_dir)
    before = (run_dir / "metrics.jsonl").read_text()
    for _ in range(2):  # and again: a second --resume does not silently start over
        result = smoke_cli(run_dir, "--resume")
        assert result.exit_code == 2
        [line] = result.stderr.splitlines()
        assert "no checkpoint can be restored" in line and "--force" in line
        assert sorted(p.name for p in (run_dir / "checkpoints").iterdir()) == [
            "0",
            "10",
            "15",
            "20",
        ]
        assert not (run_dir / "damaged-checkpoints").exists()
        assert (run_dir / "metrics.jsonl").read_text() == before


# ----------------------------------------------------------------------- file-system errors
def test_a_file_where_the_run_directory_should_be(smoke_cli, tmp_path: Path) -> None:
    (tmp_path / "afile").write_text("")
    result = smoke_cli(tmp_path / "afile" / "run")
    assert result.exit_code == 2
    [line] = result.stderr.splitlines()
    assert line.startswith("secli: error: ") and "afile" in line


@pytest.mark.slow
def test_eval_prints_its_result_before_a_failing_write(
    runner, tmp_path: Path, reference: Path
) -> None:
    run_dir = tmp_path / "run"
    shutil.copytree(reference, run_dir)
    (run_dir / "eval.jsonl").unlink(missing_ok=True)
    (run_dir / "eval.jsonl").mkdir()  # the append fails
    result = runner.invoke(
        app, ["eval", str(run_dir), "--samples", "64", "--repeats", "1", "--json"]
    )
    assert result.exit_code == 5  # ExitCode.DISK: the result could not be written
    assert json.loads(result.stdout)["update"] == 20  # the result reached the user
    [line] = result.stderr.splitlines()
    assert line.startswith("secli: error: ") and "eval.jsonl" in line


def test_a_full_disk_is_one_line(runner, tmp_path: Path, reference: Path) -> None:
    if not Path("/dev/full").exists():
        pytest.skip("no /dev/full on this system")
    run_dir = tmp_path / "run"
    shutil.copytree(reference, run_dir)
    assert (
        runner.invoke(app, ["eval", str(run_dir), "--samples", "64", "--repeats", "1"]).exit_code
        == 0
    )
    result = runner.invoke(app, ["report", str(run_dir), "--out", "/dev/full"])
    assert result.exit_code == 5, result.output  # ExitCode.DISK
    [line] = result.stderr.splitlines()
    assert line.startswith("secli: error: ") and "No space left on device" in line


def test_out_of_memory_names_the_sizes(
    smoke_cli, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """XLA's allocation failure (here raised by hand: a real one needs ~100 GB) is one line."""
    from secli.run import train as stages

    def exhausted(*args, **kwargs):
        raise RuntimeError("RESOURCE_EXHAUSTED: Out of memory allocating 98412686280 bytes.\nmore")

    monkeypatch.setattr(stages, "compile_method", exhausted)
    result = smoke_cli(tmp_path / "run", "--set", "method.policy_hidden=[3000000]")
    assert result.exit_code == 4  # ExitCode.OUT_OF_MEMORY
    [line] = result.stderr.splitlines()
    assert "out of memory (RESOURCE_EXHAUSTED" in line
    assert "method.policy_hidden=[3000000]" in line and "method.batch=16" in line
