"""Settings grouped by variant: `critic: {form: ...}` and `posterior: {form: ...}`, their flat
spellings (accepted as aliases, as every earlier config.yaml writes them) and the one-line error
for a setting that the chosen form does not use."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from secli.cli import app
from secli.config import config_from_dict, dump_yaml, load_pipeline
from secli.config.methods import (
    CandidatePosterior,
    CurrentPosterior,
    LinearCritic,
    MLPCritic,
    form_of,
)
from secli.errors import ExitCode, UserError

MINIMAL = "name: t\nenv: {id: four_rooms_nav}\nmethod: {id: skillset_empowerment}\n"

# The method section of a config.yaml as the earlier, flat schema wrote it: every key, those the
# chosen forms do not use (critic_hidden.. with critic: linear) at their defaults.
EARLIER = """\
name: four_rooms_nav_smoke
seed: 0
env: {id: four_rooms_nav, horizon: 5}
method:
  id: skillset_empowerment
  skill_dim: 2
  policy_hidden: [8]
  posterior: candidate
  posterior_hidden: [16]
  posterior_lr: 0.001
  posterior_steps: 2
  candidate_steps: 2
  candidate_fit: head
  candidate_lr: 0.01
  warm_start_samples: 256
  batch: 16
  actor_hidden: [8]
  actor_lr_decay: updates
  critic: linear
  critic_rate: 0.2
  critic_hidden: [16]
  critic_lr: 0.01
  critic_steps: 5
  candidate_chunk: 256
  normalizer_samples: 256
"""


@pytest.fixture
def write(tmp_path: Path):
    def _write(text: str, name: str = "p.yaml") -> Path:
        path = tmp_path / name
        path.write_text(text)
        return path

    return _write


def _method(write, *sets: str, text: str = MINIMAL):
    return load_pipeline(write(text), list(sets)).method


@pytest.mark.parametrize(
    ("flat", "grouped", "expected"),
    [
        ([], ["method.critic={form: linear}"], LinearCritic()),
        (
            ["method.critic_rate=0.3"],
            ["method.critic={form: linear, rate: 0.3}"],
            LinearCritic(rate=0.3),
        ),
        (
            [
                "method.critic=mlp",
                "method.critic_hidden=[4]",
                "method.critic_lr=0.1",
                "method.critic_steps=3",
            ],
            ["method.critic={form: mlp, hidden: [4], lr: 0.1, steps: 3}"],
            MLPCritic(hidden=(4,), lr=0.1, steps=3),
        ),
        (["method.critic=mlp"], ["method.critic={form: mlp}"], MLPCritic()),
        (
            ["method.candidate_fit=full", "method.candidate_steps=3", "method.candidate_lr=0.5"],
            ["method.posterior={form: candidate, fit: full, steps: 3, lr: 0.5}"],
            CandidatePosterior(fit="full", steps=3, lr=0.5),
        ),
        (["method.posterior=current"], ["method.posterior={form: current}"], CurrentPosterior()),
        (["method.posterior=candidate"], ["method.posterior={fit: head}"], CandidatePosterior()),
        (
            ["method.candidate_fit=full"],
            ["method.posterior.fit=full"],
            CandidatePosterior(fit="full"),
        ),
        (
            ["method.critic=mlp", "method.critic_steps=9"],
            ["method.critic=mlp", "method.critic.steps=9"],
            MLPCritic(steps=9),
        ),
    ],
)
def test_flat_keys_are_aliases_of_the_grouped_ones(write, flat, grouped, expected) -> None:
    a, b = _method(write, *flat), _method(write, *grouped)
    assert a == b
    group = "critic" if isinstance(expected, LinearCritic | MLPCritic) else "posterior"
    assert getattr(a, group) == expected


def test_the_resolved_config_writes_the_grouped_form_and_reads_back(write) -> None:
    cfg = load_pipeline(write(MINIMAL), ["method.critic=mlp", "method.posterior=current"])
    data = yaml.safe_load(dump_yaml(cfg))
    assert data["method"]["critic"] == {"form": "mlp", "hidden": [16], "lr": 0.01, "steps": 5}
    assert data["method"]["posterior"] == {"form": "current"}
    assert not {"critic_rate", "critic_hidden", "candidate_fit", "candidate_lr"} & set(
        data["method"]
    )
    assert config_from_dict(data) == cfg


def test_an_earlier_full_config_reads_as_before(write) -> None:
    """Every flat key, the unused ones at their defaults: what an earlier config.yaml holds."""
    cfg = load_pipeline(write(EARLIER))
    assert (cfg.method.critic, cfg.method.posterior) == (LinearCritic(), CandidatePosterior())
    smoke = load_pipeline(Path(__file__).parents[1] / "pipelines/four_rooms_nav_smoke.yaml")
    assert cfg.method == smoke.method
    # and a --set that switches a form takes the file's keys for the new form
    mlp = load_pipeline(
        write(EARLIER.replace("critic_steps: 5", "critic_steps: 7")), ["method.critic=mlp"]
    )
    assert mlp.method.critic == MLPCritic(steps=7)
    current = load_pipeline(write(EARLIER), ["method.posterior=current"])
    assert current.method.posterior == CurrentPosterior()


MEANINGLESS = [
    (
        ["method.critic_hidden=[32]"],
        "method.critic_hidden",
        "means nothing with critic: linear",
        "set critic: mlp",
    ),
    (
        ["method.critic=mlp", "method.critic_rate=0.5"],
        "method.critic_rate",
        "critic: mlp",
        "set critic: linear",
    ),
    (
        ["method.posterior=current", "method.candidate_fit=full"],
        "method.candidate_fit",
        "posterior: current",
        "set posterior: candidate",
    ),
    (
        ["method.posterior=current", "method.candidate_steps=2"],
        "method.candidate_steps",
        "posterior: current",
        "remove it",
    ),
    (
        ["method.posterior={form: current, lr: 0.1}"],
        "method.posterior.lr",
        "means nothing with form current",
        "set posterior: candidate",
    ),
    (
        ["method.critic={form: linear, steps: 3}"],
        "method.critic.steps",
        "a key of form mlp",
        "set critic: mlp",
    ),
    (
        ["method.critic.hidden=[3]"],
        "method.critic.hidden",
        "means nothing with form linear",
        "set critic: mlp",
    ),
    (
        ["method.critic={form: mlp, rte: 1}"],
        "method.critic.rte",
        "unknown key; valid keys: hidden, lr, steps",
        "",
    ),
    (
        ["method.posterior={form: candidat}"],
        "method.posterior.form",
        "did you mean 'candidate'",
        "",
    ),
    (["method.posterior=[1]"], "method.posterior", "or a mapping with form, got list", ""),
    (["method.critic={form: mlp, lr: 0}"], "method.critic.lr", "expected a number > 0", ""),
]


@pytest.mark.parametrize(
    ("sets", "key", "what", "fix"), MEANINGLESS, ids=[m[1] for m in MEANINGLESS]
)
def test_a_setting_the_form_does_not_use_is_a_one_line_error(write, sets, key, what, fix) -> None:
    path = write(MINIMAL)
    with pytest.raises(UserError) as info:
        load_pipeline(path, sets)
    message = str(info.value)
    assert "\n" not in message and message.startswith(f"{path}: {key}: ")
    assert what in message and fix in message and message.endswith("(from --set)")


def test_the_same_setting_given_twice_in_a_file(write) -> None:
    text = MINIMAL.replace(
        "method: {id: skillset_empowerment}",
        "method: {id: skillset_empowerment, critic_steps: 3, critic: {form: mlp, steps: 4}}",
    )
    with pytest.raises(
        UserError, match=r"method\.critic_steps: given twice, as critic_steps and as critic\.steps"
    ):
        load_pipeline(write(text))
    # the same value both ways is no conflict; a --set that disagrees with the file is refused
    same = text.replace("steps: 4", "steps: 3")
    assert _method(write, text=same).critic == MLPCritic(steps=3)
    with pytest.raises(
        UserError, match=r"method\.critic_steps=8 \(from --set\), method\.critic\.steps=3"
    ):
        _method(write, "method.critic_steps=8", text=same)


def test_the_command_line_exits_2_with_one_line(write) -> None:
    path = write(MINIMAL)
    result = CliRunner().invoke(app, ["validate", str(path), "--set", "method.critic_lr=0.1"])
    assert result.exit_code == ExitCode.USAGE
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("secli: error: ")
    assert "method.critic_lr: means nothing with critic: linear" in lines[0]


def test_form_of_reads_both_spellings() -> None:
    assert form_of("current") == form_of({"form": "current"}) == "current"
    assert form_of(None) is None


def test_the_run_length_reaches_the_schedule_where_the_run_is_compiled(write) -> None:
    """`actor_lr_decay: updates` stays a word in the config; the compiled update gets the
    run's `train.updates` (or a pinned count) as its traced decay length."""
    import numpy as np

    from secli.algos.skillset_empowerment import _actor_rate
    from secli.run.compiled import compile_method

    cfg = load_pipeline(write(MINIMAL), ["train.updates=37"])
    assert cfg.method.actor_lr_decay == "updates" and cfg.method.decay_length(37) == 37
    assert compile_method(cfg).update_at.keywords == {"decay_steps": np.float32(37)}
    pinned = load_pipeline(write(MINIMAL), ["train.updates=37", "method.actor_lr_decay=5"])
    assert compile_method(pinned).update_at.keywords == {"decay_steps": np.float32(5)}
    constant = load_pipeline(write(MINIMAL), ["method.actor_lr_decay=0"])
    assert constant.method.split_traced(37) == (constant.method, {})
    assert cfg.method.split_traced(37)[0] == pinned.method.split_traced(37)[0]  # one compile
    with pytest.raises(TypeError, match="needs the run's length"):
        _actor_rate(1e-4, cfg.method)
