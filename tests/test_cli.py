"""The `secli` command line: envs, validate, error reporting, startup imports."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from secli.cli import app
from secli.config import config_from_dict, load_pipeline
from secli.envs import list_envs

EXAMPLE = Path(__file__).parents[1] / "pipelines" / "four_rooms_nav.yaml"


def _secli() -> list[str]:
    """The installed console script, or `python -m secli` if it is not on this venv's path."""
    script = Path(sys.executable).with_name("secli")
    return [str(script)] if script.exists() else [sys.executable, "-m", "secli"]


def test_envs_lists_every_env(runner) -> None:
    result = runner.invoke(app, ["envs"], env={"COLUMNS": "200"})  # a row per env, unwrapped
    assert result.exit_code == 0, result.output
    assert all(env_id in result.stdout for env_id in list_envs())
    assert "continuous" in result.stdout and "discrete" in result.stdout


def test_envs_lists_an_env_whose_extra_is_missing(runner, monkeypatch) -> None:
    """On the core install (no brax) `secli envs` lists ant with the extra it needs."""
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setitem(sys.modules, "brax", None)  # `import brax` now raises ImportError
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "brax" else real(name, *a)
    )
    monkeypatch.setenv("COLUMNS", "400")  # rich would wrap the note in a narrow table
    result = runner.invoke(app, ["envs"])
    assert result.exit_code == 0, result.output
    ant = next(line for line in result.stdout.splitlines() if " ant " in line)
    assert "needs: pip install -e '.[brax]'" in ant


def test_validate_ok(runner) -> None:
    result = runner.invoke(app, ["validate", str(EXAMPLE)])
    assert result.exit_code == 0, result.output
    assert result.stdout.splitlines() == [
        f"OK {EXAMPLE}: name=four_rooms_nav env=four_rooms_nav method=skillset_empowerment"
    ]


def test_validate_print_is_the_resolved_config(runner) -> None:
    overrides = ["train.updates=10", "env.id=qr_pnp", "method.policy_hidden=[8]"]
    args = ["validate", str(EXAMPLE), "--print"] + [f"--set={o}" for o in overrides]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert result.stderr.startswith("OK ")
    printed = config_from_dict(yaml.safe_load(result.stdout), "stdout")
    assert printed == load_pipeline(EXAMPLE, overrides)
    assert printed.train.updates == 10 and printed.env.id == "qr_pnp"


@pytest.mark.parametrize(
    ("text", "args"),
    [
        (None, []),  # missing file
        ("name: [\n", []),
        ("", []),
        ("- 1\n", []),
        ("name: t\nenv: {id: nope}\nmethod: {id: skillset_empowerment}\n", []),
        ("name: t\nenv: {id: qr_nav}\nmethod: {id: skillset_empowerment}\n", ["-s", "x"]),
        ("name: t\nenv: {id: qr_nav, horizon: -2}\nmethod: {id: skillset_empowerment}\n", []),
        ("name: t\nenv: {id: qr_nav}\nmethod: {id: skillset_empowerment}\n", ["--set", "a.b=1"]),
    ],
)
def test_validate_errors_are_one_line_with_exit_code_2(
    runner, tmp_path: Path, text: str | None, args: list[str]
) -> None:
    path = tmp_path / "pipe.yaml"
    if text is not None:
        path.write_text(text)
    result = runner.invoke(app, ["validate", str(path), *args, "--print"])
    assert result.exit_code == 2
    assert result.stdout == ""
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"secli: error: {path}: ")
    assert "Traceback" not in result.output


@pytest.mark.parametrize(
    "command", ["envs", "validate", "visualize", "hier-policy", "bench", "report"]
)
def test_every_command_help_has_an_example(runner, command: str) -> None:
    result = runner.invoke(app, [command, "--help"])
    assert result.exit_code == 0
    assert "Example: secli " + command in result.stdout


def test_python_m_secli_help() -> None:
    result = subprocess.run(
        [sys.executable, "-m", "secli", "--help"], capture_output=True, text=True, timeout=30
    )
    assert result.returncode == 0, result.stderr
    assert "validate" in result.stdout and "envs" in result.stdout


def test_help_imports_no_jax() -> None:
    """`secli --help` and a command's help stay fast because they never import JAX (timing them
    would measure the machine's load instead)."""
    check = (
        "import sys\n"
        "from secli.cli import main\n"
        "for args in (['--help'], ['train', '--help'], ['eval', '--help']):\n"
        "    try:\n"
        "        main(args)\n"
        "    except SystemExit as e:\n"
        "        assert e.code == 0, e.code\n"
        "heavy = [m for m in ('jax', 'orbax', 'matplotlib') if m in sys.modules]\n"
        "assert not heavy, heavy\n"
    )
    result = subprocess.run([sys.executable, "-c", check], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


@pytest.mark.parametrize(
    "args",
    [
        ["eval", "somewhere", "--samples", "0"],
        ["eval", "somewhere", "--repeats", "0"],
        ["eval", "somewhere", "--samples", "abc"],
        ["visualize", "somewhere", "--skills", "0"],
        ["hier-policy", "somewhere", "--task", "goal", "--iterations", "0"],
        ["frobnicate"],
        ["report"],
        ["train", str(EXAMPLE), "--no-such-option"],
    ],
)
def test_command_line_errors_are_one_line(args: list[str], capsys) -> None:
    from secli.cli import main

    with pytest.raises(SystemExit) as exit_info:
        main(args)
    assert exit_info.value.code == 2
    out, err = capsys.readouterr()
    [line] = err.splitlines()
    assert line.startswith("secli: error: ") and "--help" in line
    assert out == ""


def test_bare_secli_prints_the_help(capsys) -> None:
    from secli.cli import main

    with pytest.raises(SystemExit) as exit_info:
        main([])
    assert exit_info.value.code == 2
    assert "Commands" in capsys.readouterr().out
