"""The shipped pipelines by name, and a wheel of the repository run outside any clone."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from secli.cli import app
from secli.config.shipped import resolve, shipped

ROOT = Path(__file__).parents[1]


def test_every_shipped_pipeline_is_found_by_name_from_any_folder(tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    names = set(shipped())
    assert {"four_rooms_nav_quick", "ant_quick", "vic_ant_quick"} <= names
    assert names == {p.stem for p in (ROOT / "secli" / "pipelines").glob("*.yaml")}
    assert resolve("four_rooms_nav_smoke") == resolve("four_rooms_nav_smoke.yaml")
    result = CliRunner().invoke(app, ["validate", "four_rooms_nav_smoke"])
    assert result.exit_code == 0 and "name=four_rooms_nav_smoke" in result.output


def test_a_file_wins_over_a_name_and_an_unknown_name_is_one_line(tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    own = (
        (ROOT / "pipelines" / "four_rooms_nav_smoke.yaml")
        .read_text()
        .replace("name: four_rooms_nav_smoke", "name: mine")
    )
    (tmp_path / "four_rooms_nav_smoke").write_text(own)
    assert "name=mine" in CliRunner().invoke(app, ["validate", "four_rooms_nav_smoke"]).output
    result = CliRunner().invoke(app, ["validate", "four_rooms_nav_quik"])
    assert result.exit_code == 2
    [line] = result.output.strip().splitlines()
    assert "did you mean four_rooms_nav_quick" in line and "secli pipelines" in line


def test_the_listing_names_every_shipped_pipeline() -> None:
    result = CliRunner().invoke(app, ["pipelines"], env={"COLUMNS": "200"})
    assert result.exit_code == 0
    for name in shipped():
        assert name in result.output, name


@pytest.mark.slow
def test_a_wheel_runs_outside_the_clone(tmp_path: Path) -> None:
    """A wheel built from the repository, on this interpreter's dependencies, in an empty folder
    far from the clone: the smoke pipeline by name, one cell of `reproduce --budget smoke`,
    `eval` and `report`."""
    wheels, site, work = tmp_path / "wheels", tmp_path / "site", tmp_path / "work"
    work.mkdir()
    pip = [sys.executable, "-m", "pip", "-q"]
    subprocess.run([*pip, "wheel", "--no-deps", "-w", str(wheels), str(ROOT)], check=True)
    [wheel] = wheels.glob("secli-*.whl")
    subprocess.run([*pip, "install", "--no-deps", "--target", str(site), str(wheel)], check=True)
    env = {**os.environ, "PYTHONPATH": str(site)}

    def secli(*args: str) -> str:
        done = subprocess.run(
            [sys.executable, "-m", "secli", *args],
            cwd=work,
            env=env,
            capture_output=True,
            text=True,
        )
        assert done.returncode == 0, (args, done.stderr[-2000:])
        return done.stdout

    where = subprocess.run(
        [sys.executable, "-c", "import secli; print(secli.__file__)"],
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert where.startswith(str(site)), where  # the wheel's package, not the clone's
    secli("run", "four_rooms_nav_smoke", "--run-dir", "run", "--set", "stages=[train, eval]")
    secli("eval", "run", "--samples", "256", "--repeats", "2")
    assert "four_rooms_nav" in secli("report", "run")
    secli(
        "reproduce",
        "--budget",
        "smoke",
        "--domains",
        "four_rooms_nav",
        "--methods",
        "vic",
        "--seeds",
        "0",
        "--out",
        "repro",
    )
    assert (work / "repro" / "table1.md").is_file() and not (work / "checkpoints").exists()
