"""The `secli` command line: envs, validate, error reporting, startup imports."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any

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
        "for args in (['--help'], ['train', '--help'], ['eval', '--help'], ['--version']):\n"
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


# ------------------------------------------------------------ conventions: one name, one meaning


def _options() -> dict[str, dict[str, tuple[bool, str]]]:
    """Option name -> {command: (whether it is a flag, its value's type)}, over the app."""
    import typer.main

    group = typer.main.get_command(app)
    found: dict[str, dict[str, tuple[bool, str]]] = {}
    for name, cmd in [("secli", group), *group.commands.items()]:
        for param in cmd.params:
            kind = str(getattr(getattr(param, "type_descriptor", None), "annotation", ""))
            for opt in getattr(param, "opts", []):
                if opt.startswith("--"):
                    found.setdefault(opt, {})[name] = (bool(getattr(param, "is_flag", 0)), kind)
    return found


def test_each_option_name_has_one_meaning() -> None:
    """A name is a flag on every command or on none, `--json` is the print-JSON flag, and every
    file or folder a command writes is `--out` (the run directory of train and run aside,
    eval's extra samples file, and the records file hier-policy and reach append to); the one
    other path option is the VIC run hier-policy reads."""
    options = _options()
    mixed = {opt: cmds for opt, cmds in options.items() if len({f for f, _ in cmds.values()}) > 1}
    assert not mixed, mixed
    assert {"eval", "report", "bench"} <= set(options["--json"])
    assert all(flag for flag, _ in options["--json"].values())
    assert {"visualize", "hier-policy", "report", "bench"} <= set(options["--out"])
    paths = {opt for opt, cmds in options.items() if any("Path" in k for _, k in cmds.values())}
    assert paths == {"--out", "--run-dir", "--export-samples", "--record", "--vic"}, paths
    assert set(options["--record"]) == {"hier-policy", "reach"}
    seeded = {"train", "run", "validate", "eval", "visualize", "hier-policy"}
    assert seeded <= set(options["--seed"])


def test_help_shows_flags_without_a_value(runner) -> None:
    result = runner.invoke(app, ["eval", "--help"], env={"COLUMNS": "200"})
    assert result.exit_code == 0
    lines = result.stdout.splitlines()
    rows = [line for line in lines if line.startswith(("│ --json ", "│ --help "))]
    assert len(rows) == 2 and not any("<bool>" in row for row in rows), rows
    assert "<int" in result.stdout  # options that take a value still show its type
    assert "DESIGN.md" not in result.stdout and "docs/evaluation.md" in result.stdout


def test_version_is_fast_and_names_jax(capsys) -> None:
    from importlib.metadata import version

    from secli.cli import main

    with pytest.raises(SystemExit) as exit_info:
        main(["--version"])
    assert exit_info.value.code == 0
    assert capsys.readouterr().out == f"secli {version('secli')} (jax {version('jax')})\n"


def test_shell_completion_is_available(runner) -> None:
    result = runner.invoke(app, ["--show-completion", "bash"])
    assert result.exit_code == 0, result.output
    assert "complete" in result.stdout and "_SECLI_COMPLETE" in result.stdout.upper()


# --------------------------------------------------------------------------- seeds, run directories


@pytest.fixture
def trained(monkeypatch, tmp_path: Path) -> list[tuple[Any, Path]]:
    """`secli train` / `secli run` with training replaced by recording (config, run dir), in a
    fresh working directory."""
    import secli.run.pipeline
    import secli.run.train

    calls: list[tuple[Any, Path]] = []
    monkeypatch.chdir(tmp_path)
    record = lambda cfg, run_dir, **kw: calls.append((cfg, run_dir))  # noqa: E731
    monkeypatch.setattr(secli.run.train, "train", record)
    monkeypatch.setattr(secli.run.pipeline, "run_pipeline", record)
    monkeypatch.setattr("secli.cli.printers.print_train", lambda result: None)
    return calls


SMOKE = EXAMPLE.with_name("four_rooms_nav_smoke.yaml")


@pytest.mark.parametrize("command", ["train", "run"])
def test_two_seeds_get_two_run_directories(runner, trained, command: str) -> None:
    for args in (["--seed", "3"], ["--set", "seed=4"], []):
        result = runner.invoke(app, [command, str(SMOKE), *args])
        assert result.exit_code == 0, result.output
    assert [(cfg.seed, str(run_dir)) for cfg, run_dir in trained] == [
        (3, "checkpoints/four_rooms_nav_smoke/seed-3"),
        (4, "checkpoints/four_rooms_nav_smoke/seed-4"),
        (0, "checkpoints/four_rooms_nav_smoke/seed-0"),
    ]


def test_an_explicit_run_directory_is_used_as_given(runner, trained) -> None:
    """A run directory of the old layout, checkpoints/<name>/, still works when named."""
    result = runner.invoke(app, ["train", str(SMOKE), "--seed", "1", "--run-dir", "checkpoints/x"])
    assert result.exit_code == 0, result.output
    [(cfg, run_dir)] = trained
    assert (cfg.seed, run_dir) == (1, Path("checkpoints/x"))


@pytest.mark.parametrize("command", ["train", "run", "validate"])
def test_seed_given_twice_is_refused_in_one_line(runner, trained, command: str) -> None:
    result = runner.invoke(app, [command, str(SMOKE), "--seed", "1", "--set", "seed=2"])
    assert result.exit_code == 2
    assert result.stderr.splitlines() == [
        "secli: error: --seed 1 and --set seed=2 both give the seed; give one"
    ]
    assert trained == []


def test_a_method_switch_is_noted_on_stderr(runner) -> None:
    result = runner.invoke(app, ["validate", str(SMOKE), "--set", "method.id=vic"])
    assert result.exit_code == 0, result.output
    assert result.stdout.startswith("OK ") and "name=four_rooms_nav_smoke_vic" in result.stdout
    [note] = result.stderr.splitlines()
    assert note.startswith("secli: note: method.id skillset_empowerment -> vic: ")
    assert "train.updates=20 was chosen for skillset_empowerment" in note


# ----------------------------------------------------------------------------- report outputs


def _evaluated(root: Path, name: str, seed: int, mi: float) -> Path:
    """A fake evaluated run in the default layout: root/<name>/seed-<seed>/."""
    import json

    run_dir = root / name / f"seed-{seed}"
    run_dir.mkdir(parents=True)
    cfg = {"name": name, "seed": seed, "env": {"id": "four_rooms_nav"}, "method": {"id": "vic"}}
    (run_dir / "config.yaml").write_text(yaml.safe_dump(cfg))
    record = {"update": 10, "mi_nats": mi, "no_information_nats": -1.0}
    (run_dir / "eval.jsonl").write_text(json.dumps(record) + "\n")
    return run_dir


def test_report_reads_the_seed_layout_and_prints_json(runner, tmp_path: Path) -> None:
    import json

    _evaluated(tmp_path / "checkpoints", "v", 0, 5.0)
    _evaluated(tmp_path / "checkpoints", "v", 1, 6.0)
    for root in ("checkpoints", "checkpoints/v"):  # a folder of run folders, or of those
        out = tmp_path / "t.json"
        args = ["report", str(tmp_path / root), "--json", "--out", str(out), "--out", f"{out}.md"]
        result = runner.invoke(app, args)
        assert result.exit_code == 0, result.output
        [group] = json.loads(result.stdout)
        assert (group["method"], group["runs"], group["values"]) == ("vic", 2, [5.0, 6.0])
        assert abs(group["iqm"] - 5.5) < 1e-9
        assert json.loads(out.read_text()) == [group]
        assert "| four_rooms_nav |" in Path(f"{out}.md").read_text()


def test_resuming_a_run_of_the_earlier_layout_names_it(runner, trained, tmp_path: Path) -> None:
    old = tmp_path / "checkpoints" / "four_rooms_nav_smoke"
    old.mkdir(parents=True)
    (old / "config.yaml").write_text(SMOKE.read_text())
    result = runner.invoke(app, ["train", str(SMOKE), "--resume"])
    assert result.exit_code == 2 and trained == []
    assert result.stderr.splitlines() == [
        "secli: error: checkpoints/four_rooms_nav_smoke/seed-0: no run to resume;"
        " checkpoints/four_rooms_nav_smoke holds a run of the earlier layout"
        " (checkpoints/<name>/): pass --run-dir checkpoints/four_rooms_nav_smoke"
    ]
    again = ["train", str(SMOKE), "--resume", "--run-dir", "checkpoints/four_rooms_nav_smoke"]
    assert runner.invoke(app, again).exit_code == 0
    assert trained[0][1] == Path("checkpoints/four_rooms_nav_smoke")
