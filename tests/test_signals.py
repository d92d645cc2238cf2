"""A SIGINT or SIGTERM at any moment of a command: its exit code (130, 143) and one line, no
traceback and no lost work; and what `secli reproduce` may do to its folder (one record per
run, every cell checked first, a table1.md of the user's never replaced).

Real subprocesses throughout.  A moment inside the start or the save is reached exactly by a
short prelude that wraps one library or secli function of that process to send the signal to
itself when it is called (`_secli_with`); nothing in secli knows about it.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from secli.results import records
from secli.run import reproduce

SMOKE_CELL = ["--budget", "smoke", "--methods", "skillset_empowerment", "--seeds", "0"]
CELL = Path("runs", "smoke", "four_rooms_nav", "skillset_empowerment", "seed-0")


def _env() -> dict[str, str]:
    """This environment without XLA_FLAGS (one CPU device), Python's output unbuffered."""
    env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
    return {**env, "PYTHONUNBUFFERED": "1"}


def _secli(*args: str) -> list[str]:
    return [sys.executable, "-m", "secli", *args]


def _secli_with(prelude: str, *args: str) -> list[str]:
    """`python -m secli ARGS` after `prelude` ran in the same process: `send(sig)` there sends
    `sig` to the process itself, whose Python handler runs right after."""
    head = "import os, signal, sys\ndef send(sig):\n    os.kill(os.getpid(), sig)\n"
    tail = f"sys.argv = ['secli', *{list(args)!r}]\nfrom secli.__main__ import main\nmain()\n"
    return [sys.executable, "-c", head + prelude + "\n" + tail]


def _run(command: list[str], timeout_s: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run(command, capture_output=True, text=True, timeout=timeout_s, env=_env())


def _one_line(done: subprocess.CompletedProcess, code: int) -> str:
    """The one stderr line of a process that exited with `code` (the whole stderr if not)."""
    assert done.returncode == code, (done.returncode, done.stderr[-3000:])
    lines = done.stderr.splitlines()
    assert len(lines) == 1, done.stderr[-3000:]
    return lines[0]


def _wrap(target: str, attribute: str, when: str, sig: str = "signal.SIGTERM") -> str:
    """Prelude: `target.attribute` (a module or class, imported) sends `sig` when it is called
    and `when` (an expression of its arguments `a`) holds, the first time only, then runs."""
    module, _, owner = target.partition(":")
    where = f"{module.rsplit('.', 1)[-1]}_"
    get = f"{where}.{owner}" if owner else where
    return (
        f"import {module} as {where}\n"
        f"_real = {get}.{attribute}\n"
        "_sent = []\n"
        "def _wrapped(*a, **k):\n"
        f"    if not _sent and ({when}):\n"
        "        _sent.append(1)\n"
        f"        send({sig})\n"
        "    return _real(*a, **k)\n"
        f"{get}.{attribute} = _wrapped\n"
    )


def _on_import(module: str, sig: str) -> str:
    """Prelude: `sig` is sent as the import of `module` begins (inside the import machinery)."""
    return (
        "class _Hook:\n"
        "    def find_spec(self, name, path=None, target=None):\n"
        f"        if name == {module!r}:\n"
        "            sys.meta_path.remove(self)\n"
        f"            send({sig})\n"
        "        return None\n"
        "sys.meta_path.insert(0, _Hook())\n"
    )


def _after(target: str, attribute: str, sig: str) -> str:
    """Prelude: `target.attribute` sends `sig` just after it returns."""
    module, _, owner = target.partition(":")
    get = f"{module.rsplit('.', 1)[-1]}_.{owner}"
    return (
        f"import {module} as {module.rsplit('.', 1)[-1]}_\n"
        f"_real = {get}.{attribute}\n"
        "def _wrapped(*a, **k):\n"
        "    result = _real(*a, **k)\n"
        f"    send({sig})\n"
        "    return result\n"
        f"{get}.{attribute} = _wrapped\n"
    )


# --------------------------------------------------------------- 1: every moment of the start
STARTING = "interrupted while starting; nothing done"


@pytest.mark.parametrize(
    ("prelude", "code", "said"),
    [
        # the reported failure: inside Typer's lookup of the commands, a traceback and exit -2
        (_wrap("typer.main", "get_group_from_info", "True"), 143, STARTING),
        # between the held imports of `python -m secli` and the command's own handler: exit -15
        (_on_import("secli.run.failures", "signal.SIGTERM"), 143, STARTING),
        (_on_import("secli.cli.registry", "signal.SIGINT"), 130, STARTING),
        (_wrap("typer._click.core:Command", "parse_args", "True"), 143, STARTING),
        (_wrap("secli.cli.policy", "check_jax_environment", "True"), 143, "interrupted"),
        # after the command returned, before the process ended: a traceback
        (_after("typer.main:Typer", "__call__", "signal.SIGTERM"), 143, None),
    ],
    ids=["typer-lookup", "entry-handover", "cli-import", "parsing", "command", "after"],
)
def test_a_signal_at_each_moment_of_the_start_is_one_line(
    smoke_pipeline: Path, prelude: str, code: int, said: str | None
) -> None:
    """Sent exactly at each moment of a command's start (and just after its end): the signal's
    code and one `interrupted` line, never a traceback or a death by the signal."""
    done = _run(_secli_with(prelude, "validate", str(smoke_pipeline)), timeout_s=120)
    line = _one_line(done, code)
    if said is None:  # it had finished: its output stands, and the line says so
        assert (
            done.stdout.startswith("OK ")
            and line == "interrupted as secli exited; the command had finished"
        )
    else:
        assert line == said


# -------------------------------------------- 2: a signal while the last checkpoint is written
SAVING = _wrap("secli.run.checkpoint:Checkpoints", "close", "True")  # the first close: training's


@pytest.mark.slow
def test_a_signal_while_run_saves_stops_it_after_the_save(
    smoke_pipeline: Path, tmp_path: Path
) -> None:
    """`secli run`: the save finishes, the eval stage does not start, and the line gives the
    command that continues."""
    run_dir = tmp_path / "run"
    done = _run(_secli_with(SAVING, "run", str(smoke_pipeline), "--run-dir", str(run_dir)))
    line = _one_line(done, 143)
    assert line.startswith("interrupted at update 20; checkpoint saved; resume with: secli run ")
    assert line.endswith(f"--run-dir {run_dir} --resume")
    assert (run_dir / "checkpoints" / "20").is_dir() and not (run_dir / "eval.jsonl").exists()
    assert not (run_dir / ".secli.lock").exists()


@pytest.mark.slow
def test_a_signal_while_reproduce_saves_stops_it_after_the_save(tmp_path: Path) -> None:
    """`secli reproduce`: no evaluation, no record, no next cell; the line continues it."""
    done = _run(_secli_with(SAVING, "reproduce", *SMOKE_CELL, "--out", str(tmp_path)))
    line = _one_line(done, 143)
    assert line.startswith("interrupted at update 20; checkpoint saved; continue with: ")
    assert not (tmp_path / CELL / "eval.jsonl").exists()
    assert not reproduce.records_file(tmp_path, "smoke").exists()


# ------------------------------------------------------ 3: reproduce stopped by SIGTERM: 143
@pytest.mark.slow
def test_reproduce_stopped_by_sigterm_exits_143_with_one_line(tmp_path: Path) -> None:
    """A SIGTERM while update 10 is saved: exit 143 (not 130), one line (not a second, false
    "interrupted while starting"), and the same command continues the run."""
    prelude = _wrap("secli.run.checkpoint:Checkpoints", "save", "a[1] == 10")
    done = _run(_secli_with(prelude, "reproduce", *SMOKE_CELL, "--out", str(tmp_path)))
    line = _one_line(done, 143)
    again = f"secli reproduce --budget smoke --out {tmp_path} --methods skillset_empowerment"
    assert line == f"interrupted at update 10; checkpoint saved; continue with: {again} --seeds 0"
    assert (tmp_path / CELL / "checkpoints" / "10").is_dir()


# ------------------------------------------------- 4: SIGKILL in a cell's start, then again
@pytest.mark.slow
def test_reproduce_killed_while_a_run_starts_is_continued_by_the_same_command(
    tmp_path: Path,
) -> None:
    """Killed after its config.yaml and checkpoints/ exist, before update 0 is saved: the same
    command trains the run from the start (it used to demand a --resume it cannot give)."""
    kill = _wrap("secli.run.checkpoint:Checkpoints", "save", "a[1] == 0", sig="signal.SIGKILL")
    killed = _run(_secli_with(kill, "reproduce", *SMOKE_CELL, "--out", str(tmp_path)))
    assert killed.returncode == -signal.SIGKILL, killed.stderr[-3000:]
    cell = tmp_path / CELL
    assert (cell / "config.yaml").is_file() and (cell / "checkpoints").is_dir()
    assert not [n for n in os.listdir(cell / "checkpoints") if n.isdigit()]
    again = _run(_secli("reproduce", *SMOKE_CELL, "--out", str(tmp_path)))
    assert again.returncode == 0, again.stderr[-3000:]
    [record] = records.read(reproduce.records_file(tmp_path, "smoke"))
    assert record.updates == 20


# ------------------------------------ 5: a second signal stops at once, inside a computation
@pytest.mark.slow
def test_a_second_signal_stops_at_once_inside_a_long_computation(
    smoke_cli, smoke_pipeline: Path, tmp_path: Path
) -> None:
    """The main thread waits minutes for one XLA computation before update 0 is saved (as with
    a huge policy), where no Python handler runs: the first SIGTERM waits for it, the second
    ends the process within seconds, with one line, and leaves no lock; the same command then
    starts the run afresh."""
    run_dir, computing = tmp_path / "run", tmp_path / "computing"
    prelude = (
        "import jax, jax.numpy as jnp, numpy as np\n"
        "import secli.run.checkpoint as c\n"
        "_real = c.Checkpoints.save\n"
        "def _save(self, update, state, meta):\n"
        "    x = jnp.full((1500, 1500), 1e-3)\n"
        "    step = lambda i, y: jnp.tanh(y @ x)\n"
        "    y = jax.jit(lambda x: jax.lax.fori_loop(0, 10**4, step, x))(x)\n"
        f"    open({str(computing)!r}, 'w').close()\n"
        "    np.asarray(y)  # as orbax waits for the state it saves: no handler runs meanwhile\n"
        "    return _real(self, update, state, meta)\n"
        "c.Checkpoints.save = _save\n"
    )
    args = ["train", str(smoke_pipeline), "--run-dir", str(run_dir)]
    proc = subprocess.Popen(
        _secli_with(prelude, *args),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=_env(),
    )
    try:
        deadline = time.monotonic() + 120
        while not computing.exists():
            assert proc.poll() is None and time.monotonic() < deadline, proc.poll()
            time.sleep(0.05)
        time.sleep(1.0)
        proc.send_signal(signal.SIGTERM)
        time.sleep(1.0)
        proc.send_signal(signal.SIGTERM)
        second = time.monotonic()
        _, err = proc.communicate(timeout=20)
    finally:
        proc.kill()
        proc.wait()
    assert time.monotonic() - second < 10
    assert proc.returncode == 143, (proc.returncode, err[-3000:])
    [line] = err.splitlines()
    assert line == (
        "interrupted again: stopped at once; nothing saved; the same command starts the run afresh"
    )
    assert not (run_dir / ".secli.lock").exists()
    assert smoke_cli(run_dir, "--set", "train.updates=2").exit_code == 0


# --------------------------------------- 6: two reproduce calls into one --out: one record
@pytest.mark.slow
def test_two_reproduce_calls_record_a_finished_run_once(tmp_path: Path) -> None:
    """The first call has trained the run and is about to score it; a second call meanwhile
    neither scores nor records it (it is refused with one line, naming the first)."""
    paused, go = tmp_path / "paused", tmp_path / "go"
    prelude = (
        "import time\n"
        "import secli.run.reproduce as r\n"
        "_real = r.score\n"
        "def _score(*a, **k):\n"
        f"    open({str(paused)!r}, 'w').close()\n"
        f"    while not os.path.exists({str(go)!r}):\n"
        "        time.sleep(0.05)\n"
        "    return _real(*a, **k)\n"
        "r.score = _score\n"
    )
    out = tmp_path / "out"
    first = subprocess.Popen(
        _secli_with(prelude, "reproduce", *SMOKE_CELL, "--out", str(out)),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=_env(),
    )
    try:
        deadline = time.monotonic() + 240
        while not paused.exists():
            assert first.poll() is None and time.monotonic() < deadline, first.poll()
            time.sleep(0.1)
        second = _run(_secli("reproduce", *SMOKE_CELL, "--out", str(out)))
        go.touch()
        _, err = first.communicate(timeout=240)
    finally:
        go.touch()
        first.kill()
        first.wait()
    assert first.returncode == 0, err[-3000:]
    if second.returncode != 0:
        line = _one_line(second, 2)
        assert f"another secli process (PID {first.pid})" in line, line
    assert len(records.read(reproduce.records_file(out, "smoke"))) == 1


# ---------------------------------------------- 7: every cell is checked before any runs
def test_a_bad_seed_is_refused_before_any_run(tmp_path: Path) -> None:
    args = ["--budget", "smoke", "--methods", "skillset_empowerment", "--seeds", "0,-1"]
    line = _one_line(_run(_secli("reproduce", *args, "--out", str(tmp_path))), 2)
    assert line.startswith("secli: error: ") and "seed -1" in line and "seed: expected" in line
    assert not (tmp_path / "runs").exists() and not (tmp_path / "records").exists()


# -------------------------------------- 8: a table1.md that secli did not write is the user's
def test_a_table_of_the_users_is_refused_before_any_work(tmp_path: Path) -> None:
    mine = tmp_path / "table1.md"
    mine.write_text("# my notes\n", encoding="utf-8")
    line = _one_line(_run(_secli("reproduce", *SMOKE_CELL, "--out", str(tmp_path))), 2)
    assert line.startswith(f"secli: error: {mine}: ") and "--out" in line, line
    assert mine.read_text(encoding="utf-8") == "# my notes\n"
    assert sorted(os.listdir(tmp_path)) == ["table1.md"]
