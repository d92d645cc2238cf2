"""Switching `method.id` with --set: the new method's own defaults, a fair budget, its own run
directory, and a one-line notice of what was kept."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import yaml

from secli.config import METHODS, VICConfig, load_pipeline
from secli.config.validate import NO_CAP
from secli.run.run_dir import default_run_dir

ROOT = Path(__file__).parents[1]
SMOKE = ROOT / "pipelines" / "four_rooms_nav_smoke.yaml"  # Skillset Empowerment, 20 updates
DRIFT = ROOT / "examples" / "drift_arena.yaml"  # 3000 updates, train.minutes: 3


@pytest.fixture
def drift(monkeypatch) -> Path:
    monkeypatch.syspath_prepend(str(ROOT / "examples"))  # PYTHONPATH=examples
    return DRIFT


def _load(path: Path, *overrides: str) -> tuple[object, list[str]]:
    notes: list[str] = []
    return load_pipeline(path, overrides, note=notes.append), notes


def test_vic_defaults_to_its_swept_rate() -> None:
    """The method table's VIC rate is the one every shipped VIC pipeline uses (the sweep); the
    other PPO-trained methods keep theirs."""
    shipped = {
        yaml.safe_load(p.read_text())["method"]["policy_lr"]
        for p in (ROOT / "pipelines").glob("vic_*.yaml")
    }
    assert shipped == {VICConfig().policy_lr} == {1e-3}
    assert METHODS["gcrl"]().policy_lr == METHODS["rig"]().policy_lr == 3e-4


def test_a_switch_takes_the_new_methods_defaults_not_the_files(drift: Path) -> None:
    cfg, [note] = _load(drift, "method.id=vic")
    assert cfg.method == VICConfig()  # the file's batch, actor_lr, ... were Skillset Empowerment's
    assert note.startswith("method.id skillset_empowerment -> vic: vic trains with its own")
    kept, _ = _load(drift, "method.id=vic", "method.batch=32")
    assert kept.method == dataclasses.replace(VICConfig(), batch=32)


def test_a_switch_keeps_the_wall_clock_budget_and_lifts_the_update_count(drift: Path) -> None:
    ours, notes = _load(drift)
    assert (ours.train.updates, ours.train.minutes, notes) == (3000, 3, [])
    cfg, [note] = _load(drift, "method.id=vic")
    assert (cfg.train.updates, cfg.train.minutes) == (NO_CAP, 3)
    assert "its budget is train.minutes=3, as skillset_empowerment's" in note
    assert "train.updates=3000, chosen for skillset_empowerment, is lifted" in note
    chosen, [note] = _load(drift, "method.id=vic", "train.updates=500")
    assert (chosen.train.updates, chosen.train.minutes) == (500, 3)
    assert "lifted" not in note and "train.updates" not in note


def test_a_switch_to_skillset_empowerment_under_a_time_budget_says_its_rates_decay(
    drift: Path,
) -> None:
    _, [note] = _load(
        ROOT / "pipelines" / "vic_four_rooms_nav_quick.yaml",
        "method.id=skillset_empowerment",
        "train.minutes=2",
    )
    assert "actor rates decay over train.updates" in note


def test_a_switch_under_an_update_budget_says_it_was_chosen_for_the_other_method() -> None:
    cfg, [note] = _load(SMOKE, "method.id=vic")
    assert cfg.train.updates == 20
    assert "train.updates=20 was chosen for skillset_empowerment" in note
    assert "--set train.minutes=M" in note
    _, [note] = _load(SMOKE, "method.id=vic", "train.updates=100")
    assert "chosen for" not in note


def test_the_switched_run_gets_its_own_run_directory(drift: Path) -> None:
    ours, _ = _load(drift)
    vic, [note] = _load(drift, "method.id=vic")
    assert default_run_dir(ours) == Path("checkpoints/drift_arena/seed-0")
    assert default_run_dir(vic) == Path("checkpoints/drift_arena_vic/seed-0")
    assert "the run is named drift_arena_vic" in note
    named, [note] = _load(drift, "method.id=vic", "name=mine")
    assert named.name == "mine" and "named" not in note


@pytest.mark.parametrize(
    "overrides",
    [[], ["method.id=skillset_empowerment"], ["method.skill_dim=3"], ["seed=2"]],
)
def test_no_switch_no_notice(overrides: list[str]) -> None:
    cfg, notes = _load(SMOKE, *overrides)
    assert notes == [] and cfg.name == "four_rooms_nav_smoke"


def test_a_saved_switched_config_reads_back_unchanged(drift: Path) -> None:
    """A run's config.yaml (written resolved) loads without a second switch or rename: --resume
    compares it with the same command's config."""
    from secli.config import config_from_dict, dump_yaml

    cfg, _ = _load(drift, "method.id=vic")
    notes: list[str] = []
    assert config_from_dict(yaml.safe_load(dump_yaml(cfg)), "saved", note=notes.append) == cfg
    assert notes == []


def test_minutes_given_with_set_also_lift_the_update_count() -> None:
    cfg, [note] = _load(SMOKE, "method.id=vic", "train.minutes=2")
    assert (cfg.train.updates, cfg.train.minutes) == (NO_CAP, 2)
    assert "train.updates=20, chosen for skillset_empowerment, is lifted" in note
