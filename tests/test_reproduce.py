"""`secli reproduce`: budgets expand into runs, the driver resumes, records and renders."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from secli.cli import app
from secli.errors import UserError
from secli.results import budgets, records, tables
from secli.results.records import EQ7
from secli.run import reproduce


def test_the_documented_example_is_one_run() -> None:
    [(spec, seed)] = budgets.expand("quick", ["four_rooms_nav"], ["gcrl"], [0])
    assert (spec.pipeline, spec.overrides, seed) == ("gcrl_four_rooms_nav_quick.yaml", (), 0)


def test_budgets_cover_table1_with_the_eq7_ablation() -> None:
    quick = {(s.domain, s.method) for s in budgets.BUDGETS["quick"].specs}
    for domain in ("four_rooms_nav", "four_rooms_pnp", "qr_nav", "qr_pnp"):
        assert {(domain, "skillset_empowerment"), (domain, EQ7), (domain, "vic")} <= quick
    eq7 = [s for s in budgets.BUDGETS["converged"].specs if s.method == EQ7]
    assert all(s.overrides[-1] == "method.posterior=current" for s in eq7)
    for b in budgets.BUDGETS.values():
        for spec in b.specs:
            assert reproduce.pipeline_path(spec).is_file(), spec.pipeline
    assert len(budgets.expand("quick")) == 3 * len(budgets.BUDGETS["quick"].specs)


def test_a_wall_clock_run_keeps_its_own_rate_schedule() -> None:
    [(spec, _)] = budgets.expand("quick", ["qr_nav"], ["skillset_empowerment"], [0])
    assert spec.wall_clock and "train.minutes=10" in spec.overrides
    sets = reproduce.overrides(spec, 4)
    assert sets[-1] == "seed=4" and budgets.NO_CAP in sets
    assert "method.actor_lr_decay=16000" in sets  # qr_nav.yaml's own length, not the cap's


def test_a_spec_that_sets_the_rate_decay_keeps_it() -> None:
    spec = budgets.RunSpec(
        "qr_nav", "skillset_empowerment", "qr_nav.yaml", ("method.actor_lr_decay=0", budgets.NO_CAP)
    )
    sets = reproduce.overrides(spec, 0)
    assert [o for o in sets if "actor_lr_decay" in o] == ["method.actor_lr_decay=0"]


def test_out_inside_the_shipped_results_is_refused() -> None:
    with pytest.raises(UserError, match="inside the shipped results"):
        reproduce.check_out(tables.SHIPPED)
    with pytest.raises(UserError, match="unknown; choose from"):
        reproduce.reproduce(Path("/tmp/x"), "quick", methods=["nope"])


def _fake(out: Path, budget: str, spec, seed: int, console=None) -> records.Record:
    config = {"seed": seed}
    return records.Record(
        version=records.SCHEMA_VERSION,
        budget=budget,
        domain=spec.domain,
        method=spec.method,
        seed=seed,
        pipeline=spec.pipeline,
        overrides=list(spec.overrides),
        config=config,
        config_hash=records.config_hash(config),
        updates=10,
        train_wall_s=1.0,
        eval={"samples": 1, "repeats": 1, "seed": 0, "checkpoint_update": 10},
        mi_nats=float(seed),
        mi_stderr=0.0,
        per_repeat=[float(seed)],
        no_information_nats=-0.35,
        run_dir="x",
        provenance={k: None for k in records.PROVENANCE_KEYS},
    )


def test_driver_trains_what_the_folder_lacks_never_the_shipped(tmp_path, monkeypatch) -> None:
    """The shipped records hold quick/four_rooms_nav/gcrl seed 0; the driver still runs it."""
    trained = []

    def fake(*args, **kwargs):
        trained.append(args[2:4])
        return _fake(*args, **kwargs)

    monkeypatch.setattr(reproduce, "run_one", fake)
    lines: list[str] = []
    table = reproduce.reproduce(
        tmp_path, "quick", ["four_rooms_nav"], ["gcrl"], [0, 1], lines.append
    )
    assert [(s.method, seed) for s, seed in trained] == [("gcrl", 0), ("gcrl", 1)]
    assert lines[0].startswith("[1/2] quick four_rooms_nav gcrl seed 0: training in")
    text = table.read_text()
    # the user's two seeds, the shipped figure beside them, the paper's
    assert (
        "| four_rooms_nav | gcrl | 0.50 [0.00, 1.00] | 0.00, 1.00 | 10 | ≤ 9.92: 5 % |"
        " 2.04 [1.78, 2.26] (3) |" in text
    )
    trained.clear()
    reproduce.reproduce(tmp_path, "quick", ["four_rooms_nav"], ["gcrl"], [0, 1, 2], lines.append)
    assert [seed for _, seed in trained] == [2]  # resumed: only the missing seed
    assert (
        "recorded in" in lines[-3]
        and len(records.read(reproduce.records_file(tmp_path, "quick"))) == 3
    )


def test_cli_options_repeat_or_take_comma_lists(runner, tmp_path: Path, monkeypatch) -> None:
    ran = []
    monkeypatch.setattr(
        reproduce, "run_one", lambda *a, **k: ran.append((a[2].method, a[3])) or _fake(*a, **k)
    )
    args = ["reproduce", "--out", str(tmp_path), "--domains", "four_rooms_nav"]
    args += ["--methods", "gcrl,vic", "--methods", "skillset_empowerment", "--seeds", "0,1"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert sorted(ran) == sorted(
        (m, s) for m in ("gcrl", "vic", "skillset_empowerment") for s in (0, 1)
    )
    assert f"written: {tmp_path / 'table1.md'}" in result.stdout


def test_an_interrupt_names_the_command_that_continues(runner, tmp_path: Path, monkeypatch) -> None:
    from secli.run.train import Interrupted

    def stop(*args, **kwargs):
        raise Interrupted(7, tmp_path, True)

    monkeypatch.setattr(reproduce, "run_one", stop)
    args = ["reproduce", "--out", str(tmp_path), "--methods", "gcrl", "--seeds", "3"]
    result = runner.invoke(app, args)
    assert result.exit_code == 130
    assert " ".join(result.stderr.split()) == (
        f"interrupted at update 7; checkpoint saved; continue with: secli reproduce --budget"
        f" quick --out {tmp_path} --methods gcrl --seeds 3"
    )


SMOKE = ["reproduce", "--budget", "smoke", "--methods", "skillset_empowerment", "--seeds", "0"]


@pytest.mark.slow  # about 20 s of CPU: two compiles (train, eval)
def test_smoke_end_to_end(tmp_path: Path, runner) -> None:
    """Train, score, record and render one smoke run; a second call trains nothing."""
    result = runner.invoke(app, [*SMOKE, "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    [record] = records.read(tmp_path / "records" / "smoke.jsonl")
    assert records.validate(dataclasses.asdict(record)) == []
    assert record.config["name"] == "four_rooms_nav_smoke" and record.config["seed"] == 0
    assert record.updates == 20 and record.train_wall_s > 0 and len(record.per_repeat) == 2
    assert record.provenance["jax"] and record.provenance["machine"]
    provenance = json.loads((tmp_path / record.run_dir / "provenance.json").read_text())
    assert provenance["jaxlib"] == record.provenance["jaxlib"]
    table = (tmp_path / "table1.md").read_text()
    assert f"| four_rooms_nav | skillset_empowerment | {record.mi_nats:.2f} |" in table
    assert "skipped" not in result.stdout

    again = runner.invoke(app, [*SMOKE, "--out", str(tmp_path)])
    assert again.exit_code == 0 and "recorded in" in again.stdout
    assert "training in" not in again.stdout


@pytest.mark.slow
def test_a_lost_record_is_rebuilt_without_retraining(tmp_path: Path, runner) -> None:
    """Killed between training and recording: the next call resumes the finished run, reuses
    its evaluation and writes the record."""
    assert runner.invoke(app, [*SMOKE, "--out", str(tmp_path)]).exit_code == 0
    [record] = records.read(tmp_path / "records" / "smoke.jsonl")
    run = tmp_path / record.run_dir
    metrics = (run / "metrics.jsonl").read_text()
    (tmp_path / "records" / "smoke.jsonl").unlink()
    third = runner.invoke(app, [*SMOKE, "--out", str(tmp_path)])
    assert third.exit_code == 0, third.output
    assert (run / "metrics.jsonl").read_text() == metrics  # not retrained
    assert len((run / "eval.jsonl").read_text().splitlines()) == 1  # not re-evaluated
    [again] = records.read(tmp_path / "records" / "smoke.jsonl")
    assert again.mi_nats == record.mi_nats


@pytest.mark.slow
def test_checkpoint_curve_scores_kept_checkpoints_as_records(tmp_path: Path, runner) -> None:
    import subprocess
    import sys

    from secli.run.checkpoint import Checkpoints

    assert runner.invoke(app, [*SMOKE, "--out", str(tmp_path)]).exit_code == 0
    [record] = records.read(tmp_path / "records" / "smoke.jsonl")
    script = tables.ROOT / "benchmarks" / "checkpoint_curve.py"
    curve = tmp_path / "curve.jsonl"
    args = [sys.executable, str(script), str(tmp_path / record.run_dir), "--name", "curve"]
    done = subprocess.run([*args, "--out", str(curve)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    points = records.read(curve)
    with Checkpoints(tmp_path / record.run_dir / "checkpoints") as kept:
        assert [p.updates for p in points] == kept.steps() and points[0].updates == 0
    assert points[-1].mi_nats == record.mi_nats  # the driver's evaluation, reused
    assert points[-1].pipeline == "four_rooms_nav_smoke.yaml" and points[-1].train_wall_s > 0
    again = subprocess.run([*args, "--out", str(curve)], capture_output=True, text=True)
    assert again.returncode == 0 and len(records.read(curve)) == len(points)  # resumable


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--budget", "nope"], "--budget nope: unknown"),
        (["--seeds", "a,1"], "--seeds a,1: not integers"),
        (["--domains", "mars"], "--domains mars: unknown"),
    ],
)
def test_bad_options_are_one_line(runner, tmp_path: Path, extra: list[str], message: str) -> None:
    result = runner.invoke(app, ["reproduce", "--out", str(tmp_path), *extra])
    assert result.exit_code == 2
    [line] = result.stderr.splitlines()
    assert line.startswith("secli: error: ") and message in line


def test_a_dry_run_lists_the_runs_checks_them_and_writes_nothing(runner, tmp_path: Path) -> None:
    out = tmp_path / "repro"
    args = ["reproduce", "--budget", "quick", "--domains", "qr_nav", "--methods", "vic"]
    result = runner.invoke(app, [*args, "--seeds", "0,1", "--out", str(out), "--dry-run"])
    assert result.exit_code == 0, result.output
    lines = result.output.strip().splitlines()
    assert lines[0] == (
        f"qr_nav vic seed 0: new; 10 min of training; {out}/runs/quick/qr_nav/vic/seed-0"
    )
    assert lines[-1].startswith("2 of 2 runs to train; budget quick: about 3 h per seed")
    assert not out.exists()
    bad = runner.invoke(app, [*args, "--seeds", "0,-1", "--out", str(out), "--dry-run"])
    assert bad.exit_code == 2 and not out.exists()


def test_a_table_secli_wrote_is_replaced(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Training faked: the second call rewrites the table the first one wrote."""
    monkeypatch.setattr(reproduce, "run_one", _fake)
    table = reproduce.reproduce(tmp_path, "smoke", methods=["gcrl"], seeds=[0], log=str)
    first = table.read_text(encoding="utf-8")
    again = reproduce.reproduce(tmp_path, "smoke", methods=["gcrl"], seeds=[0, 1], log=str)
    assert again == table and table.read_text(encoding="utf-8") != first
    assert first.splitlines()[0] == table.read_text(encoding="utf-8").splitlines()[0]
    assert [r.seed for r in records.read(reproduce.records_file(tmp_path, "smoke"))] == [0, 1]
