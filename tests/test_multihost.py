"""A multi-host run: two `secli train` processes on this machine, joined by `jax.distributed`."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from secli.results.jsonl import read_records

pytestmark = pytest.mark.slow  # every test here starts processes or compiles for long

ROOT = Path(__file__).parents[1]
TRAIN = [sys.executable, "-m", "secli", "train", "pipelines/four_rooms_nav_smoke.yaml"]
SETS = [
    "--set",
    "train.updates=4",
    "--set",
    "train.log_every=1",
    "--set",
    "train.checkpoint_every=2",
    "--set",
    "method.actor_lr_decay=6",  # the extended run's length: every leg on one schedule
]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _env() -> dict[str, str]:
    # One CPU device per process, so the run's mesh spans both processes.
    env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
    return {**env, "JAX_PLATFORMS": "cpu"}


def _train_two_processes(run_dir: Path, *extra: str) -> list[subprocess.CompletedProcess]:
    address = f"127.0.0.1:{_free_port()}"
    procs = [
        subprocess.Popen(
            [
                *TRAIN,
                *SETS,
                *extra,
                "--run-dir",
                str(run_dir),
                "--coordinator",
                address,
                "--num-processes",
                "2",
                "--process-id",
                str(i),
            ],
            cwd=ROOT,
            env=_env(),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for i in range(2)
    ]
    results = []
    for p in procs:
        out, err = p.communicate(timeout=600)
        results.append(subprocess.CompletedProcess(p.args, p.returncode, out, err))
    return results


def _metrics(run_dir: Path) -> dict[int, dict]:
    return {r["update"]: r for r in read_records(run_dir / "metrics.jsonl")}


def test_two_process_run_matches_one_process_and_resumes(tmp_path: Path) -> None:
    multi, single = tmp_path / "multi", tmp_path / "single"
    results = _train_two_processes(multi, "--set", "train.devices=auto")
    for r in results:
        assert r.returncode == 0, r.stderr[-3000:]
    assert "devices: cpu:0, cpu:" in results[0].stdout  # one device of each process
    assert "devices:" not in results[1].stdout and "trained" not in results[1].stdout
    six = ["--set", "train.updates=6"]
    subprocess.run(
        [*TRAIN, *SETS, *six, "--run-dir", str(single)], cwd=ROOT, env=_env(), check=True
    )

    def assert_same(a: dict[int, dict], b: dict[int, dict]) -> None:
        for update in a:
            for key in ("mi_train", "phi", "critic_loss"):
                np.testing.assert_allclose(a[update][key], b[update][key], rtol=1e-4, atol=1e-5)

    a, b = _metrics(multi), _metrics(single)
    assert sorted(a) == [1, 2, 3, 4]  # one line per update: written once
    assert_same(a, b)
    assert sorted(int(p.name) for p in (multi / "checkpoints").iterdir()) == [0, 2, 4]

    # The two-process checkpoint resumes in one process on one device, and continues as the
    # one-process run did.
    more = [*TRAIN, *SETS, *six, "--run-dir", str(multi), "--resume"]
    subprocess.run(more, cwd=ROOT, env=_env(), check=True)
    a = _metrics(multi)
    assert sorted(a) == sorted(b) == [1, 2, 3, 4, 5, 6]
    assert_same(a, b)


def test_multihost_flags_errors(tmp_path: Path) -> None:
    cases = [
        (["--coordinator", "nohost"], "--coordinator: 'nohost' is not HOST:PORT"),
        (["--coordinator", "h:1", "--num-processes", "2", "--process-id", "2"], "--process-id: 2"),
        (["--num-processes", "2"], "--num-processes and --process-id need --coordinator"),
    ]
    for flags, message in cases:
        r = subprocess.run(
            [*TRAIN, "--run-dir", str(tmp_path / "x"), *flags],
            cwd=ROOT,
            env=_env(),
            capture_output=True,
            text=True,
        )
        assert r.returncode == 2 and message in r.stderr, r.stderr
        assert "Traceback" not in r.stderr and not (tmp_path / "x").exists()


def test_devices_must_cover_every_process(tmp_path: Path) -> None:
    results = _train_two_processes(tmp_path / "run")  # train.devices = 1 of 2
    for r in results:
        assert r.returncode == 2, r.stderr[-3000:]
        assert "uses all 2 devices of all of them: set train.devices=auto" in r.stderr
    assert not (tmp_path / "run").exists()
