"""Pipeline config: defaults, round trip, --set overrides and one-line user errors."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from secli.config import (
    METHODS,
    EvalConfig,
    PipelineConfig,
    SkillsetEmpowermentConfig,
    TrainConfig,
    config_from_dict,
    config_to_dict,
    dump_yaml,
    load_pipeline,
)
from secli.envs import list_envs, param_defaults
from secli.errors import UserError

EXAMPLE = Path(__file__).parents[1] / "pipelines" / "four_rooms_nav.yaml"
MINIMAL = "name: t\nenv: {id: four_rooms_nav}\nmethod: {id: skillset_empowerment}\n"


@pytest.fixture
def write(tmp_path: Path):
    """Write YAML text to a pipeline file in tmp_path; returns its path."""

    def _write(text: str, name: str = "p.yaml") -> Path:
        path = tmp_path / name
        path.write_text(text)
        return path

    return _write


def test_example_pipeline_loads() -> None:
    cfg = load_pipeline(EXAMPLE)
    assert cfg.name == "four_rooms_nav"
    assert cfg.env.id == "four_rooms_nav"
    assert cfg.method.id == "skillset_empowerment"
    assert cfg.env.make().horizon == cfg.env.params["horizon"]


def test_minimal_pipeline_gets_every_default(write) -> None:
    cfg = load_pipeline(write(MINIMAL))
    assert cfg.seed == 0
    assert cfg.env.params == param_defaults("four_rooms_nav")
    assert cfg.method == SkillsetEmpowermentConfig()
    assert cfg.train == TrainConfig() and cfg.eval == EvalConfig()
    assert cfg.stages == ("train", "eval")
    assert isinstance(cfg.method, METHODS["skillset_empowerment"])
    # The defaults themselves, written out (the comparisons above hold whatever they are): the
    # paper's mechanism (eq. 16 with a refitted head, antithetic σ_p and σ_φ) and the protocol.
    m = cfg.method
    assert (m.posterior.form, m.posterior.fit, m.critic.form, m.coordinates_per_update) == (
        "candidate",
        "head",
        "linear",
        0,
    )
    assert (m.skill_dim, m.batch, m.perturb_std, m.phi_perturb_std, m.phi_init) == (
        2,
        64,
        0.05,
        0.1,
        0.0,
    )
    assert (m.actor_lr_decay, m.actor_lr_floor, m.sigma0) == ("updates", 0.1, 0.1)
    assert (cfg.eval.samples, cfg.eval.repeats) == (8192, 5)
    # The resolved dump names every key, env params included.
    data = config_to_dict(cfg)
    assert set(data) == {f for f in PipelineConfig.__dataclass_fields__}
    assert set(data["env"]) == {"id", *param_defaults("four_rooms_nav")}


def test_empty_sections_read_as_defaults(write) -> None:
    cfg = load_pipeline(write(MINIMAL + "train:\neval:\n"))
    assert cfg.train == TrainConfig() and cfg.eval == EvalConfig()


@pytest.mark.parametrize("env_id", list_envs())
def test_round_trip(write, env_id: str) -> None:
    cfg = load_pipeline(write(MINIMAL), [f"env.id={env_id}", "stages=[train, visualize]"])
    assert config_from_dict(config_to_dict(cfg)) == cfg
    assert config_from_dict(yaml.safe_load(dump_yaml(cfg)), "dump") == cfg
    assert hash(config_from_dict(config_to_dict(cfg))) == hash(cfg)  # usable as a jit static arg


def test_values_are_converted(write) -> None:
    cfg = load_pipeline(
        write(MINIMAL),
        ["env.room_half=4", "method.policy_hidden=[64, 64, 64]", "method.sigma0=1e-3"],
    )
    assert cfg.env.params["room_half"] == 4.0 and isinstance(cfg.env.params["room_half"], float)
    assert cfg.method.policy_hidden == (64, 64, 64)
    assert cfg.method.sigma0 == 0.001
    cfg = load_pipeline(write(MINIMAL), ["env.id=four_rooms_pnp", "env.object_start=[2, 1]"])
    assert cfg.env.params["object_start"] == (2.0, 1.0)


def test_set_overrides_nested_keys_and_creates_missing_ones(write) -> None:
    cfg = load_pipeline(
        write(MINIMAL), ["train.updates=10", "eval.repeats=2", "seed=7", "env.horizon=3"]
    )
    assert (cfg.train.updates, cfg.eval.repeats, cfg.seed) == (10, 2, 7)
    assert cfg.env.params["horizon"] == 3
    assert cfg.train.keep == TrainConfig().keep  # siblings of a created key keep defaults


def test_set_switches_env_id(write) -> None:
    cfg = load_pipeline(EXAMPLE, ["env.horizon=3", "env.id=mountain_car"])
    assert cfg.env.id == "mountain_car"
    # The file's four-rooms params are dropped; the --set ones are validated for mountain_car.
    assert cfg.env.params == param_defaults("mountain_car") | {"horizon": 3}
    cfg = load_pipeline(EXAMPLE, ["env.id=four_rooms_pnp"])
    assert cfg.env.params == param_defaults("four_rooms_pnp")
    with pytest.raises(UserError, match=r"env\.reach: unknown key"):
        load_pipeline(EXAMPLE, ["env.id=qr_nav", "env.reach=1"])


def test_set_switches_method_id(write) -> None:
    """--set method.id to another method: its dataclass, its defaults for the keys the file
    sets for the old method only, and the --set keys validated for the new one."""
    cfg = load_pipeline(EXAMPLE, ["method.id=vic", "method.skill_dim=4"])
    assert isinstance(cfg.method, METHODS["vic"]) and cfg.method.id == "vic"
    assert cfg.method.skill_dim == 4
    assert not hasattr(cfg.method, "perturb_std")  # Skillset Empowerment's keys are dropped
    with pytest.raises(UserError, match=r"method\.perturb_std: unknown key"):
        load_pipeline(EXAMPLE, ["method.id=vic", "method.perturb_std=0.1"])


def test_config_from_dict_leaves_its_input_alone() -> None:
    data = config_to_dict(load_pipeline(EXAMPLE))
    before = yaml.safe_dump(data)
    config_from_dict(data, "run", ["train.updates=1", "env.id=qr_nav"])
    assert yaml.safe_dump(data) == before


# (pipeline text, --set overrides, key path, expected message part)
ERRORS = [
    ("", [], "", "file is empty"),
    ("# just a comment\n", [], "", "file is empty"),
    ("name: t\nenv: [1,\n", [], "", "line 3: malformed YAML"),
    ("- a\n- b\n", [], "", "expected a mapping at the top level, got list"),
    ("nmae: t\n", [], "nmae", "unknown key (did you mean 'name'?)"),
    (MINIMAL + "train: {updats: 3}\n", [], "train.updats", "did you mean 'updates'?"),
    (MINIMAL + "train: {updates: ten}\n", [], "train.updates", "expected int, got str 'ten'"),
    (MINIMAL + "train: {updates: true}\n", [], "train.updates", "expected int, got bool"),
    (MINIMAL + "train: {updates: 1.5}\n", [], "train.updates", "expected int, got float 1.5"),
    (MINIMAL + "train: {updates: -3}\n", [], "train.updates", "expected an integer >= 0, got -3"),
    (MINIMAL + "train: 5\n", [], "train", "expected a mapping, got int 5"),
    (MINIMAL, ["env.horizon=-1"], "env.horizon", "expected an integer >= 1, got -1"),
    (MINIMAL, ["env.horizn=4"], "env.horizn", "did you mean 'horizon'?"),
    (MINIMAL, ["env.room_half=big"], "env.room_half", "expected float, got str 'big'"),
    (MINIMAL, ["env.id=four_rooms_pnp", "env.object_start=[1]"], "env.object_start", "2 values"),
    (MINIMAL, ["method.sigma0=0"], "method.sigma0", "expected a number > 0, got 0.0"),
    (MINIMAL, ["method.sigma0=.nan"], "method.sigma0", "expected a finite number"),
    (MINIMAL, ["method.policy_hidden=[32, 0]"], "method.policy_hidden[1]", ">= 1, got 0"),
    (MINIMAL, ["method.policy_hidden=32"], "method.policy_hidden", "expected a list of int"),
    (MINIMAL, ["method.posterior=cand"], "method.posterior", "candidate, current"),
    (MINIMAL, ["method.phi_init=-2"], "method.phi_init", "= (-2.0, 2.0), got -2.0"),
    (MINIMAL, ["method.actor_lr_floor=0"], "method.actor_lr_floor", "> 0 and <= 1, got 0.0"),
    (MINIMAL, ["method.actor_lr_floor=1.5"], "method.actor_lr_floor", "<= 1, got 1.5"),
    (MINIMAL, ["env.id=qr_nav", "env.qr_density=1.2"], "env.qr_density", "<= 1, got 1.2"),
    (MINIMAL, ["env.id=four_rooms_pnp", "env.object_start=[0, 5.5]"], "env.object_start", "[-5"),
    (MINIMAL, ["env.id=qr_nav", "env.agent_start=[0, 11]"], "env.agent_start", "[0, 10]"),
    (MINIMAL, ["env.id=qr_pnp", "env.size=8", "env.object_start=[7, 0]"], "env.object_start", "6"),
    (MINIMAL, ["env.id=four_room_nav"], "env.id", "did you mean 'four_rooms_nav'?"),
    (MINIMAL, ["method.id=diayn"], "method.id", "unknown method 'diayn'; valid:"),
    (MINIMAL, ["stages=[train, trian]"], "stages[1]", "visualize, hier_policy, got 'trian'"),
    (MINIMAL, ["name=my run"], "name", "expected a string matching"),
    (MINIMAL, ["name=a=b"], "name", "got 'a=b'"),  # VALUE is everything after the first '='
    (MINIMAL, ["name=.."], "name", "expected a string matching"),
    ("env: {id: qr_nav}\nmethod: {id: skillset_empowerment}\n", [], "name", "missing required"),
    ("name: t\nmethod: {id: skillset_empowerment}\n", [], "env", "missing required key"),
    ("name: t\nenv: {horizon: 3}\nmethod: {}\n", [], "env.id", "missing required key; one of"),
    ("name: t\nenv: {id: qr_nav}\n", [], "method", "missing required key"),
    (MINIMAL, ["train.updates"], "--set 'train.updates'", "expected KEY=VALUE"),
    (MINIMAL, ["=3"], "--set '=3'", "expected KEY=VALUE"),
    (MINIMAL, ["train..updates=3"], "--set", "expected KEY=VALUE"),
    (MINIMAL, ["name.x=1"], "--set", "name is not a mapping"),
    (MINIMAL, ["train.updates=[1"], "--set", "VALUE is not valid YAML"),
    # train.devices and seed
    (MINIMAL, ["train.devices=0"], "train.devices", ">= 1, got 0"),
    (MINIMAL, ["train.devices=all"], "train.devices", "matching auto, got 'all'"),
    (MINIMAL, ["train.devices=1.5"], "train.devices", "got float 1.5"),
    (MINIMAL + "train: {devices: 1.5}\n", [], "train.devices", "got float 1.5"),
    (MINIMAL, ["seed=-1"], "seed", ">= 0 and < 4294967296, got -1"),
    (MINIMAL, [f"seed={2**32}"], "seed", f"got {2**32}"),
    # the cross-section rules (one section's value needs another's)
    (MINIMAL, ["method.net=keypoint"], "method.net", "declares no image_shape (use mlp)"),
    (MINIMAL, ["eval.posterior_net=keypoint"], "eval.posterior_net", "declares no image_shape"),
    (MINIMAL, ["method.id=rig"], "method.id", "rig needs the environment's reachable"),
    (MINIMAL, ["method.id=gcrl", "env.id=qr_nav"], "method.id", "gcrl needs a reachable-goal"),
    (MINIMAL, ["method.id=gcrl", "method.skill_dim=3"], "method.skill_dim", "must be 2"),
    (
        MINIMAL,
        ["stages=[train, hier_policy]", "hier_policy.task=reach_flag"],
        "hier_policy.task",
        "no task 'reach_flag' for env four_rooms_nav",
    ),
]
ERRORS_IDS = [f"{i}-{case[2] or case[3]}" for i, case in enumerate(ERRORS)]


@pytest.mark.parametrize(("text", "overrides", "key", "expected"), ERRORS, ids=ERRORS_IDS)
def test_user_errors_are_one_line_naming_file_and_key(
    write, text: str, overrides: list[str], key: str, expected: str
) -> None:
    path = write(text, "bad_pipeline.yaml")
    with pytest.raises(UserError) as info:
        load_pipeline(path, overrides)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"{path}: {key}")
    assert expected in message


def test_error_message_format(write) -> None:
    path = write(MINIMAL + "train:\n  updates: -3\n")
    with pytest.raises(UserError) as info:
        load_pipeline(path)
    assert str(info.value) == f"{path}: train.updates: expected an integer >= 0, got -3"


def test_errors_from_set_say_so(write) -> None:
    with pytest.raises(UserError, match=r"train\.updates: .* \(from --set\)$"):
        load_pipeline(write(MINIMAL), ["train.updates=-1"])


def test_unknown_env_lists_all_ids(write) -> None:
    with pytest.raises(UserError) as info:
        load_pipeline(write(MINIMAL), ["env.id=cartpole"])
    assert all(env_id in str(info.value) for env_id in list_envs())


def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "nope.yaml"
    with pytest.raises(UserError, match="nope.yaml: no such file"):
        load_pipeline(path)
    with pytest.raises(UserError, match="cannot read"):
        load_pipeline(tmp_path)


def test_config_from_dict_names_its_source() -> None:
    with pytest.raises(UserError, match=r"^runs/x/config\.yaml: seed: expected int"):
        config_from_dict({"name": "x", "seed": "a"}, "runs/x/config.yaml")


def test_ant_without_brax_names_the_extra(write, monkeypatch) -> None:
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "brax" else real(name, *a)
    )
    path = write("name: t\nenv: {id: ant}\nmethod: {id: skillset_empowerment}\n")
    with pytest.raises(UserError, match=r"env.id: ant needs the optional brax extra: pip install"):
        load_pipeline(path)


def _alias_bomb(levels: int) -> str:
    """A flow list whose expansion holds 9**levels strings (9**9 took 55 s to render)."""
    parts = ["&a0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]"]
    parts += [f"&a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]" for i in range(1, levels)]
    return "[" + ", ".join(parts) + "]"


@pytest.mark.parametrize(
    "text",
    [
        "name: {bomb}\nenv: {{id: four_rooms_nav}}\nmethod: {{id: skillset_empowerment}}\n",
        "name: t\nenv: {{id: {bomb}}}\nmethod: {{id: skillset_empowerment}}\n",
        "name: t\nenv: {{id: four_rooms_nav}}\nmethod: {{id: skillset_empowerment,"
        " policy_hidden: {bomb}}}\n",
    ],
)
def test_an_alias_bomb_is_refused_quickly(tmp_path: Path, text: str) -> None:
    import time

    path = tmp_path / "bomb.yaml"
    path.write_text(text.format(bomb=_alias_bomb(10)))  # one level deeper than the 55 s one
    start = time.perf_counter()
    with pytest.raises(UserError) as e:
        load_pipeline(path)
    assert time.perf_counter() - start < 5.0
    assert len(str(e.value)) < 300 and "..." in str(e.value)
