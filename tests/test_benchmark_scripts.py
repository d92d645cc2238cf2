"""Every benchmark script answers --help (usage, options with their help) without running."""

from __future__ import annotations

import runpy
import subprocess
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).parents[1] / "benchmarks"
SCRIPTS = sorted([*BENCHMARKS.glob("*.py"), *BENCHMARKS.glob("probes/*.py")])


def test_the_scripts_are_where_the_index_says() -> None:
    index = (BENCHMARKS / "probes" / "README.md").read_text(encoding="utf-8")
    assert not [*BENCHMARKS.glob("probes/*.sh")], "a probe is a python script over the driver"
    for path in BENCHMARKS.glob("probes/*.py"):
        assert f"`{path.name}`" in index, f"{path.name} is not in benchmarks/probes/README.md"
    assert {p.name for p in BENCHMARKS.glob("*.py")} == {
        "checkpoint_curve.py",
        "migrate_records.py",
        "plot_curves.py",
        "table1.py",
    }


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda p: p.name)
def test_script_answers_help(script: Path, monkeypatch, capsys) -> None:
    monkeypatch.setattr(sys, "argv", [str(script), "--help"])
    monkeypatch.syspath_prepend(str(script.parent))
    with pytest.raises(SystemExit) as done:
        runpy.run_path(str(script), run_name="__main__")
    assert done.value.code in (0, None)
    out = capsys.readouterr().out
    assert "usage:" in out.lower() and "--help" in out


def test_plot_curves_draws_every_figure_from_the_shipped_records(tmp_path: Path) -> None:
    """Every figure's curves are in the records (plot_curves reads nothing else)."""
    done = subprocess.run(
        [sys.executable, str(BENCHMARKS / "plot_curves.py"), "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert "archive" not in (BENCHMARKS / "plot_curves.py").read_text(encoding="utf-8")
    names = {p.name for p in tmp_path.glob("*.png")}
    assert names == {p.name for p in (BENCHMARKS / "results" / "figures").glob("curves_*.png")} | {
        "table1_qr.png"
    }
    assert all(p.stat().st_size > 10_000 for p in tmp_path.glob("*.png"))


@pytest.mark.slow
@pytest.mark.skipif(
    __import__("importlib").util.find_spec("brax") is None, reason="needs the brax extra"
)
def test_the_device_ant_script_runs_a_tiny_pipeline(tmp_path: Path) -> None:
    """benchmarks/device/ant.sh, as an accelerator runs it, on the smoke pipeline: bench, a
    train.minutes-limited run and its evaluation, with each stage's time; a second call into the
    same folder is refused before anything runs."""
    out = tmp_path / "ant"
    script = BENCHMARKS / "device" / "ant.sh"
    args = ["bash", str(script), str(out), "pipelines/ant_smoke.yaml", "0.05"]
    done = subprocess.run(args, cwd=BENCHMARKS.parent, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-2000:]
    stages = [line.split()[0] for line in (out / "times.txt").read_text().splitlines()]
    assert stages == ["bench", "train", "eval"]
    assert "mi_nats" in (out / "eval.json").read_text() and (out / "bench.json").is_file()
    again = subprocess.run(args, cwd=BENCHMARKS.parent, capture_output=True, text=True)
    assert again.returncode == 2 and "exists" in again.stderr
