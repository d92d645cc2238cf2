"""`secli bench` counts what the update evaluates: k of |π| coordinates, not all of them."""

from __future__ import annotations

from pathlib import Path

import pytest

from secli.algos import make_algorithm
from secli.cli import app
from secli.config import load_pipeline
from secli.run.bench import evaluated_coordinates, rollouts_per_update, to_markdown, update_flops

SMOKE = Path(__file__).parents[1] / "pipelines" / "four_rooms_nav_smoke.yaml"


def _algo(*overrides: str):
    cfg = load_pipeline(SMOKE, list(overrides))
    env = cfg.env.make()
    return make_algorithm(env, env.default_params, cfg.run_method)


@pytest.mark.parametrize("posterior", ["candidate", "current"])
def test_flops_and_rollouts_follow_k_not_the_policy_size(posterior: str) -> None:
    mode = f"method.posterior={posterior}"
    every = _algo(mode)
    num, batch = every.num_params, every.hp.batch
    assert num == 58 and evaluated_coordinates(every) == num
    assert rollouts_per_update(every) == (2 * num + 3) * batch
    flops = {k: update_flops(_algo(mode, f"method.coordinates_per_update={k}")) for k in (5, 10)}
    k5 = _algo(mode, "method.coordinates_per_update=5")
    assert evaluated_coordinates(k5) == 5 and rollouts_per_update(k5) == 13 * batch
    # every term that depends on the coordinates is linear in k: equal steps, equal increments
    step = flops[10] - flops[5]
    assert step > 0
    assert update_flops(every) == pytest.approx(flops[5] + step * (num - 5) / 5)
    # k >= |π| (or 0) evaluates every coordinate
    assert update_flops(_algo(mode, f"method.coordinates_per_update={num + 7}")) == (
        update_flops(every)
    )
    assert update_flops(every) / flops[5] > 3  # the old count overstated k = 5 of 58 this much


def test_markdown_shows_k_beside_the_policy_size() -> None:
    row = dict(
        num_params=193,
        coordinates=48,
        devices=1,
        compile_s=1.0,
        ms_per_update=2.0,
        time_ratio=1.0,
        params_ratio=1.0,
        rollouts_per_s=1e5,
        flops_per_s=2e9,
        fraction_of_matmul=0.1,
    )
    result = dict(pipeline="p.yaml", machine="m", device_kind="cpu", jax="0", rows=[row])
    text = to_markdown({**result, "matmul_flops_per_s": 2e10})
    assert "| 193 | 48 | 1 | 1.0 | 2.0 | 1.00 | 1.00 | 1e+05 | 2.0 | 10 % |" in text


@pytest.mark.parametrize(
    "args, message",
    [
        (["--sizes", "0"], "Invalid value for '--sizes'"),
        (["--sizes", "x"], "Invalid value for '--sizes'"),
        (["--repeats", "0"], "Invalid value for '--repeats'"),
        (["--devices", "99"], "--devices 99: this machine has"),
        (["--set", "method.batch=-1"], "method.batch: expected an integer >= 2"),
    ],
)
def test_bad_arguments_are_one_line(capsys, args: list[str], message: str) -> None:
    from secli.cli import main

    with pytest.raises(SystemExit) as exit_:
        main(["bench", str(SMOKE), *args])
    assert exit_.value.code == 2
    out, err = capsys.readouterr()
    [line] = err.splitlines()
    assert line.startswith("secli: error: ") and message in line and out == ""


def test_missing_pipeline_is_one_line(runner) -> None:
    result = runner.invoke(app, ["bench", "nope.yaml"])
    assert result.exit_code == 2
    [line] = result.stderr.splitlines()
    assert line.startswith("secli: error: nope.yaml: no such file, nor a shipped pipeline")
