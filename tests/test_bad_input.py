"""Bad input of every kind is one line with its exit code, never a traceback: absurd sizes (a
pipeline's, an option's) and a real out-of-memory error of every command that rolls out
skills, files that are not UTF-8 or hold a wrongly typed value, a pipeline that gives a key
twice or one setting in two spellings, and an XLA_FLAGS flag that XLA refuses.

Each defect has a test that runs `python -m secli` as a user would; a few quick in-process
tests pin down the details.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import typer.main
import yaml

from secli.cli import app
from secli.config import load_pipeline
from secli.config.fields import MAX_BATCH, MAX_SAMPLES, MAX_SKILL_DIM, MAX_WIDTH
from secli.errors import ExitCode, UserError
from secli.results.jsonl import text_lines

SMOKE = Path(__file__).parents[1] / "pipelines" / "four_rooms_nav_smoke.yaml"


def _env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("XLA_FLAGS", "JAX_PLATFORMS")}
    return {**env, **extra}


def _secli(
    *args: object,
    env: dict[str, str] | None = None,
    timeout: float = 300,
    memory_mb: int | None = None,
) -> subprocess.CompletedProcess:
    """`python -m secli ARGS`; with `memory_mb`, in a process that may map at most that much
    memory (`ulimit -v`: a small machine, where XLA's allocations fail as they would there)."""
    command = [sys.executable, "-m", "secli", *map(str, args)]
    if memory_mb is not None:
        command = ["sh", "-c", 'ulimit -v "$0" && exec "$@"', str(memory_mb << 10), *command]
    return subprocess.run(
        command, capture_output=True, text=True, env=_env() if env is None else env, timeout=timeout
    )


def _one_line(r: subprocess.CompletedProcess, code: int) -> str:
    assert r.returncode == code, r.stderr[-3000:]
    lines = r.stderr.splitlines()
    assert len(lines) == 1, r.stderr[-3000:]
    assert lines[0].startswith("secli: error: "), lines[0]
    return lines[0]


def _run_copy(reference: Path, tmp_path: Path) -> Path:
    run_dir = tmp_path / "run"
    shutil.copytree(reference, run_dir)
    return run_dir


# ---------------------------------------------------------------------------------- sizes
@pytest.mark.parametrize(
    ("setting", "field", "value", "cap"),
    [
        ("method.batch=100000000000", "method.batch", "100000000000", MAX_BATCH),
        (
            "method.policy_hidden=[100000000000000000000]",
            "method.policy_hidden[0]",
            "100000000000000000000",
            MAX_WIDTH,
        ),
        (
            "method.warm_start_samples=100000000000",
            "method.warm_start_samples",
            "100000000000",
            MAX_SAMPLES,
        ),
        ("method.skill_dim=100000", "method.skill_dim", "100000", MAX_SKILL_DIM),
    ],
    ids=["batch", "policy_hidden", "warm_start_samples", "skill_dim"],
)
def test_an_absurd_size_in_a_pipeline_is_refused_before_jax_sees_it(
    tmp_path: Path, setting: str, field: str, value: str, cap: int
) -> None:
    """Once a traceback of 54-81 lines (int64 overflow, XLA's failed allocation) or, for
    skill_dim, an XLA compilation that never ends: now the validator names the field, the
    value, the cap and why."""
    r = _secli("train", SMOKE, "--run-dir", tmp_path / "r", "--set", setting, timeout=120)
    line = _one_line(r, ExitCode.USAGE)
    assert f"{field}: expected an integer" in line and f"<= {cap}, got {value}" in line
    assert "sizes are capped" in line and line.endswith("(from --set)")
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize(
    ("args", "option", "cap"),
    [
        (("eval", "RUN", "--samples", "1000000000"), "--samples", MAX_SAMPLES),
        (("reach", "RUN", "--goals", "100000000"), "--goals", MAX_SAMPLES),
        (("reach", "RUN", "--goals", "1000000000000"), "--goals", MAX_SAMPLES),
        (("reach", "RUN", "--goals", "100000000000000000000"), "--goals", MAX_SAMPLES),
        (("reach", "RUN", "--oracle-skills", "1000000000"), "--oracle-skills", MAX_SAMPLES),
        (("visualize", "RUN", "--skills", "100000000", "--out", "FIG"), "--skills", MAX_SAMPLES),
        (("bench", SMOKE, "--sizes", "100000000", "--repeats", "1"), "--sizes", MAX_WIDTH),
    ],
    ids=["eval-samples", "goals-1e8", "goals-1e12", "goals-1e20", "oracle", "skills", "bench"],
)
def test_an_absurd_size_option_is_refused(
    tmp_path: Path, reference: Path, args: tuple, option: str, cap: int
) -> None:
    """Once an out-of-memory traceback (exit 1), an int64 overflow in JAX or an XLA abort
    (exit 134, bench): each size option has a maximum, the cap of its config field."""
    run_dir = _run_copy(reference, tmp_path)
    where = {"RUN": run_dir, "FIG": tmp_path / "fig"}
    r = _secli(*(where.get(a, a) for a in args))
    line = _one_line(r, ExitCode.USAGE)
    assert f"'{option}'" in line and str(cap) in line
    assert not (tmp_path / "fig").exists()


def test_a_bench_size_factor_that_makes_a_width_above_the_cap(tmp_path: Path) -> None:
    """--sizes 1000000 is below the option's maximum, but times the smoke policy's width 8 it
    is above the cap of a hidden width: named before anything is compiled."""
    r = _secli("bench", SMOKE, "--sizes", "1000000", "--repeats", "1", timeout=120)
    line = _one_line(r, ExitCode.USAGE)
    assert "--sizes 1000000: the policy's hidden widths [8] times 1000000" in line
    assert f"{MAX_WIDTH}" in line and f"at most {MAX_WIDTH // 8}" in line


def test_the_size_options_have_the_caps_of_their_config_fields() -> None:
    """The CLI writes the caps as numbers (importing secli.config would slow `--help`)."""
    commands = typer.main.get_command(app).commands
    maxima = {
        (command, p.name): p.max
        for command in ("eval", "reach", "visualize", "bench")
        for p in commands[command].params
        if getattr(p, "max", None) is not None
    }
    assert maxima == {
        ("eval", "samples"): MAX_SAMPLES,
        ("reach", "goals"): MAX_SAMPLES,
        ("reach", "oracle_skills"): MAX_SAMPLES,
        ("visualize", "skills"): MAX_SAMPLES,
        ("bench", "sizes"): MAX_WIDTH,
    }


@pytest.mark.slow
@pytest.mark.skipif(sys.platform != "linux", reason="ulimit -v limits memory on Linux only")
@pytest.mark.parametrize(
    ("args", "named"),
    [
        (
            ("train", SMOKE, "--run-dir", "NEW", "--set", "method.normalizer_samples=16000000"),
            "method.normalizer_samples=16000000",
        ),
        (("eval", "RUN", "--samples", "16000000", "--repeats", "1"), "16000000"),
        (("bench", SMOKE, "--sizes", "20000", "--repeats", "1"), "--sizes 20000"),
    ],
    ids=["train", "eval", "bench"],
)
def test_out_of_memory_is_one_line_for_every_command(
    tmp_path: Path, reference: Path, args: tuple, named: str
) -> None:
    """A size under its cap that this (2 GB) machine cannot hold: XLA's RESOURCE_EXHAUSTED, or
    its INTERNAL "Out of memory" of a computation being dispatched, is one line naming the
    sizes, exit 4; the warning of orbax's interrupted save (3 lines) is silenced.  `visualize`
    and `reach` go through the same wrapper (`secli.cli.registry.command`); visualize's largest
    skill count under the cap runs for minutes without exhausting 2 GB, and reach's oracle at
    16 M rollouts under 2 GB ends either in XLA's error or, some runs, in a C++ std::bad_alloc
    abort (exit 134): a known defect, so neither is a case here."""
    run_dir = _run_copy(reference, tmp_path)
    where = {"RUN": run_dir, "NEW": tmp_path / "new"}
    r = _secli(*(where.get(a, a) for a in args), env=_env(JAX_PLATFORMS="cpu"), memory_mb=2000)
    line = _one_line(r, ExitCode.OUT_OF_MEMORY)
    assert line.startswith("secli: error: out of memory (") and named in line


# ------------------------------------------------------------------------------ bad files
def _eval_run(root: Path, name: str, eval_lines: bytes) -> Path:
    """A run directory with a config.yaml of four_rooms_nav and the given eval.jsonl."""
    run_dir = root / name
    run_dir.mkdir(parents=True)
    config = {"seed": 0, "env": {"id": "four_rooms_nav"}, "method": {"id": "vic"}}
    (run_dir / "config.yaml").write_text(yaml.safe_dump(config), encoding="utf-8")
    (run_dir / "eval.jsonl").write_bytes(eval_lines)
    return run_dir


def _eval_line(update: int = 20, mi: object = 4.85) -> bytes:
    record = {"update": update, "mi_nats": mi, "no_information_nats": -0.35}
    return json.dumps(record).encode() + b"\n"


def test_a_non_utf8_eval_log_under_report_names_the_line(tmp_path: Path) -> None:
    run_dir = _eval_run(tmp_path, "a", _eval_line(10) + b"\xff\xfe not text\n" + _eval_line(20))
    line = _one_line(_secli("report", run_dir), ExitCode.USAGE)
    assert f"{run_dir / 'eval.jsonl'}:2: not UTF-8 text (byte 0xff at column 1)" in line
    assert "delete or repair that line" in line


def test_a_non_utf8_records_file_given_to_record(tmp_path: Path, reference: Path) -> None:
    run_dir = _run_copy(reference, tmp_path)
    records = tmp_path / "records.jsonl"
    records.write_bytes(b"caf\xe9\n")  # latin-1, not UTF-8
    line = _one_line(_secli("reach", run_dir, "--record", records), ExitCode.USAGE)
    assert f"{records}:1: not UTF-8 text (byte 0xe9 at column 4)" in line
    assert records.read_bytes() == b"caf\xe9\n"


def test_non_utf8_records_of_reproduce(tmp_path: Path) -> None:
    out = tmp_path / "out"
    (out / "records").mkdir(parents=True)
    (out / "records" / "smoke.jsonl").write_bytes(b"\x80\n")
    r = _secli(
        "reproduce",
        *("--budget", "smoke", "--domains", "four_rooms_nav"),
        *("--methods", "vic", "--seeds", "0", "--out", out),
    )
    line = _one_line(r, ExitCode.USAGE)
    assert f"{out / 'records' / 'smoke.jsonl'}:1: not UTF-8 text" in line


@pytest.mark.slow
def test_a_non_utf8_metrics_log_on_resume_names_the_line(tmp_path: Path, reference: Path) -> None:
    run_dir = _run_copy(reference, tmp_path)
    metrics = run_dir / "metrics.jsonl"
    lines = metrics.read_bytes().splitlines(keepends=True)
    metrics.write_bytes(b"".join([*lines[:2], b"\xc3\x28\n", *lines[2:]]))
    r = _secli("train", SMOKE, "--run-dir", run_dir, "--resume", "--set", "train.updates=22")
    line = _one_line(r, ExitCode.USAGE)
    assert f"{metrics}:3: not UTF-8 text (byte 0xc3 at column 1)" in line


def test_a_line_cut_short_by_a_crash_mid_character_is_dropped(tmp_path: Path) -> None:
    path = tmp_path / "metrics.jsonl"
    path.write_bytes(b'{"update": 1}\n{"update": 2, "phi": "\xe2\x82')  # a kill mid-write
    assert text_lines(path) == ['{"update": 1}']
    path.write_bytes(b'{"update": 1}\n{"update": 2, "phi": "\xe2\x82\n')  # a whole line
    with pytest.raises(UserError, match=r"metrics\.jsonl:2: not UTF-8 text"):
        text_lines(path)


@pytest.mark.parametrize("bad", ["oops", None, [4.8], True], ids=["str", "null", "list", "bool"])
def test_report_leaves_out_a_run_whose_mi_nats_is_not_a_number(tmp_path: Path, bad) -> None:
    """Once a ValueError or TypeError traceback that lost the whole report."""
    good = _eval_run(tmp_path, "good", _eval_line(20, 4.85))
    wrong = _eval_run(tmp_path, "wrong", _eval_line(10, 1.0) + _eval_line(20, bad))
    r = _secli("report", tmp_path, "--json")
    assert r.returncode == 0, r.stderr[-3000:]
    [warning] = r.stderr.splitlines()
    assert warning.startswith(f"secli: warning: {wrong / 'eval.jsonl'}:2: mi_nats is ")
    assert f"{wrong} is left out of the report" in warning
    [group] = json.loads(r.stdout)
    assert group["run_dirs"] == [str(good)] and group["values"] == [4.85]


def test_report_of_only_unusable_runs_is_refused(tmp_path: Path) -> None:
    _eval_run(tmp_path, "wrong", _eval_line(20, "oops"))
    r = _secli("report", tmp_path)
    assert r.returncode == ExitCode.USAGE, r.stderr[-3000:]
    warning, error = r.stderr.splitlines()
    assert warning.startswith("secli: warning: ") and error.startswith("secli: error: no run left")


# --------------------------------------------------------------------------- duplicate keys
def test_a_section_given_twice_in_a_pipeline_is_refused(tmp_path: Path) -> None:
    """YAML keeps the last of two `train:` sections silently (updates 20 -> 1000)."""
    text = SMOKE.read_text(encoding="utf-8") + "\ntrain:\n  updates: 1000\n"
    first = text.splitlines().index("train:") + 1
    second = len(text.splitlines()) - 1
    path = tmp_path / "twice.yaml"
    path.write_text(text, encoding="utf-8")
    line = _one_line(_secli("validate", path), ExitCode.USAGE)
    assert line.startswith(f"secli: error: {path}: line {second}: gives key 'train' twice")
    assert f"(first at line {first})" in line


def test_a_key_given_twice_in_a_section_or_a_set_value(tmp_path: Path) -> None:
    path = tmp_path / "twice.yaml"
    path.write_text(
        SMOKE.read_text(encoding="utf-8").replace("  batch: 16\n", "  batch: 16\n  batch: 64\n"),
        encoding="utf-8",
    )
    line = _one_line(_secli("validate", path), ExitCode.USAGE)
    assert "gives key 'batch' twice" in line
    value = "method={id: skillset_empowerment, batch: 16, batch: 32}"
    line = _one_line(_secli("validate", SMOKE, "--set", value), ExitCode.USAGE)
    assert f"--set '{value}': VALUE gives key 'batch' twice" in line


def test_a_key_a_merge_brings_in_may_be_set_beside_it(tmp_path: Path) -> None:
    """`<<:` merges a mapping whose keys the mapping itself may override: no duplicate."""
    path = tmp_path / "merge.yaml"
    merged = "method:\n  <<: {id: skillset_empowerment, batch: 16}\n  batch: 32\n"
    text = SMOKE.read_text(encoding="utf-8")
    start, end = text.index("method:\n"), text.index("train:\n")
    path.write_text(text[:start] + merged + text[end:], encoding="utf-8")
    assert load_pipeline(path).method.batch == 32


# ------------------------------------------------------------------- flat and grouped keys
@pytest.mark.parametrize(
    ("file_text", "sets"),
    [
        ("  critic: {form: mlp, lr: 0.01}\n", ["method.critic_lr=0.5"]),
        ("", ["method.critic=mlp", "method.critic.lr=0.01", "method.critic_lr=0.5"]),
        ("", ["method.critic=mlp", "method.critic_lr=0.5", "method.critic.lr=0.01"]),
        ("  critic: mlp\n  critic_lr: 0.5\n", ["method.critic.lr=0.01"]),
    ],
    ids=["file-grouped-set-flat", "set-grouped-then-flat", "set-flat-then-grouped", "file-flat"],
)
def test_a_flat_and_a_grouped_key_that_disagree_are_refused(
    tmp_path: Path, file_text: str, sets: list[str]
) -> None:
    """Once the flat critic_lr=0.5 won over critic.lr=0.01 silently when given with --set."""
    path = tmp_path / "both.yaml"
    text = SMOKE.read_text(encoding="utf-8").replace("  batch: 16\n", "  batch: 16\n" + file_text)
    path.write_text(text, encoding="utf-8")
    r = _secli("validate", path, *(w for s in sets for w in ("--set", s)))
    line = _one_line(r, ExitCode.USAGE)
    assert "method.critic_lr=0.5" in line and "method.critic.lr=0.01" in line
    assert "given twice, as critic_lr and as critic.lr, with different values" in line


def test_a_flat_and_a_grouped_posterior_key_that_disagree_are_refused(tmp_path: Path) -> None:
    r = _secli(
        "validate",
        SMOKE,
        *("--set", "method.posterior={form: candidate, lr: 0.01}"),
        *("--set", "method.candidate_lr=0.5"),
    )
    line = _one_line(r, ExitCode.USAGE)
    assert "method.candidate_lr=0.5 (from --set)" in line
    assert "method.posterior.lr=0.01 (from --set)" in line


def test_a_flat_and_a_grouped_key_that_agree_are_one_setting() -> None:
    sets = ["method.critic=mlp", "method.critic.lr=0.5", "method.critic_lr=0.5"]
    assert load_pipeline(SMOKE, sets).method.critic.lr == 0.5


# ------------------------------------------------------------------------------ XLA_FLAGS
@pytest.mark.parametrize(
    ("flags", "said"),
    [
        ("--xla_bogus_flag=1", "Unknown flag in XLA_FLAGS: --xla_bogus_flag=1"),
        ("--xla_gpu_autotune_level=x", "Couldn't interpret value x for flag xla_gpu_autotune"),
    ],
    ids=["unknown-flag", "bad-value"],
)
def test_a_flag_xla_refuses_is_one_line(tmp_path: Path, flags: str, said: str) -> None:
    """Well-formed but refused by XLA: once XLA's own fatal line and exit 1, or a usage dump."""
    r = _secli("train", SMOKE, "--run-dir", tmp_path / "r", env=_env(XLA_FLAGS=flags))
    line = _one_line(r, ExitCode.USAGE)
    assert line.startswith(f"secli: error: XLA_FLAGS='{flags}': XLA refuses it ({said}")
    assert line.endswith("fix or unset XLA_FLAGS")
    assert not (tmp_path / "r").exists()


def test_flags_xla_knows_are_accepted() -> None:
    flags = "--xla_cpu_enable_fast_math=false --xla_gpu_autotune_level=0"
    r = _secli("validate", SMOKE, env=_env(XLA_FLAGS=flags))
    assert r.returncode == 0, r.stderr


@pytest.mark.parametrize(
    ("args", "named"),
    [
        (("reach", "RUN", "--oracle-skills", "4096", "--oracle-rollouts", "100000"), "--oracle"),
        (
            ("eval", "RUN", "--export-samples", "OUT.npz", "--rep-skills", "1000000"),
            "--rep-skills 1000000 x --rep-rollouts 32",
        ),
    ],
)
def test_two_sizes_whose_product_is_absurd_are_refused_first(
    args: tuple, named: str, tmp_path: Path
) -> None:
    """Skills x rollouts of each: refused by their product before the run is read."""
    (tmp_path / "RUN").mkdir()
    args = tuple(str(tmp_path / a) if a in ("RUN", "OUT.npz") else a for a in args)
    line = _one_line(_secli(*args), ExitCode.USAGE)
    assert named in line and f"above {MAX_SAMPLES}" in line, line
