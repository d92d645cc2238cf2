"""Every shipped pipeline validates, one update of its algorithm runs on its domain, and the smoke
pipeline runs end to end."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import jax
import numpy as np
import pytest

from secli.algos import make_algorithm
from secli.algos.skillset_empowerment import SkillsetEmpowerment
from secli.cli import app
from secli.config import load_pipeline

PIPELINES = sorted((Path(__file__).parents[1] / "pipelines").glob("*.yaml"))
NEEDS_BRAX = pytest.mark.skipif(
    importlib.util.find_spec("brax") is None, reason="the brax extra is not installed"
)
TINY = [
    "method.batch=4",
    "method.warm_start_samples=64",
    "method.normalizer_samples=64",
    "method.posterior_hidden=[8]",
]


@pytest.mark.parametrize(
    "path",
    [pytest.param(p, marks=NEEDS_BRAX) if "ant" in p.stem.split("_") else p for p in PIPELINES],
    ids=lambda p: p.stem,
)
def test_pipeline_validates(path):
    assert load_pipeline(path).name == path.stem


def _assert_one_update_runs(cfg) -> None:
    """One update of cfg's method from its initial state counts 1 and gives finite metrics."""
    env = cfg.env.make()
    algo = make_algorithm(env, env.default_params, cfg.run_method)
    state = jax.jit(algo.init)(jax.random.PRNGKey(0))
    state, metrics = jax.jit(algo.update)(state, jax.random.PRNGKey(1))
    assert int(state.update) == 1
    assert all(np.isfinite(float(v)) for v in metrics.values()), metrics


@pytest.mark.parametrize(
    ("env_id", "posterior"),
    [
        *(
            (env_id, "candidate")
            for env_id in ("four_rooms_pnp", "qr_nav", "qr_pnp", "mountain_car")
        ),
        ("qr_pnp", "current"),  # the eq. 7 ablation's path is the same on every domain
    ],
)
@pytest.mark.slow
def test_one_update_runs_on_every_domain(env_id, posterior):
    path = Path(__file__).parents[1] / "pipelines" / f"{env_id}_quick.yaml"
    cfg = load_pipeline(path, [*TINY, "method.policy_hidden=[2]", f"method.posterior={posterior}"])
    _assert_one_update_runs(cfg)


@pytest.mark.parametrize("option", ["method.critic=mlp", "method.candidate_fit=full"])
@pytest.mark.slow
def test_method_options_run(option):
    path = Path(__file__).parents[1] / "pipelines" / "four_rooms_nav_smoke.yaml"
    cfg = load_pipeline(path, [*TINY, option])
    env = cfg.env.make()
    algo = SkillsetEmpowerment(env, env.default_params, cfg.run_method)
    state = jax.jit(algo.init)(jax.random.PRNGKey(0))
    step = jax.jit(algo.update)
    for i in range(3):
        state, metrics = step(state, jax.random.PRNGKey(i))
    assert all(np.isfinite(float(v)) for v in metrics.values()), metrics


@pytest.mark.parametrize("option", ["method.candidate_fit=full", "method.net=mlp"])
@pytest.mark.slow
def test_qr_options_run(option):
    """The rendered candidate path (full refits) and the old MLP design on QR (MLP critics do
    not depend on the env: test_method_options_run)."""
    path = Path(__file__).parents[1] / "pipelines" / "qr_pnp_quick.yaml"
    _assert_one_update_runs(load_pipeline(path, [*TINY, "method.policy_hidden=[2]", option]))


VIC_PIPELINES = [PIPELINES[0].parent / f"vic_{d}_quick.yaml" for d in ("four_rooms_pnp", "qr_pnp")]


@pytest.mark.parametrize("path", VIC_PIPELINES, ids=lambda p: p.stem)
@pytest.mark.slow
def test_one_vic_update_runs(path):
    _assert_one_update_runs(load_pipeline(path, ["method.batch=4", "method.normalizer_samples=64"]))


def _records(path: Path) -> list[dict]:
    """The JSON lines of `path`, wall-clock fields dropped."""
    clock = ("wall_s", "updates_per_s", "time")
    rows = [json.loads(line) for line in path.read_text().splitlines()]
    return [{k: v for k, v in r.items() if k not in clock} for r in rows]


def test_smoke_pipeline_runs_end_to_end(runner, smoke_run, reference: Path) -> None:
    """`secli run` trains as `secli train` does (the same metrics, update for update) and then
    evaluates the final checkpoint; `secli eval` of it again gives the same record (the
    evaluation compiled once serves both, and repeats its result exactly)."""
    run_dir, output = smoke_run
    assert "trained to update 20/20" in output and "skillset size" in output
    assert _records(run_dir / "metrics.jsonl") == _records(reference / "metrics.jsonl")
    [record] = _records(run_dir / "eval.jsonl")
    assert record["update"] == 20 and np.isfinite(record["mi_nats"])
    result = runner.invoke(app, ["eval", str(run_dir), "--json"])
    assert result.exit_code == 0, result.output
    again = json.loads(result.stdout)
    assert {k: again[k] for k in record} == record


def test_every_figure_in_a_pipeline_header_is_on_the_page_it_cites() -> None:
    """A pipeline's header comments state measured figures only: each number given in nats
    appears on a docs page the header cites."""
    import re

    root = Path(__file__).parents[1]
    for path in PIPELINES:
        header = "".join(
            line[1:]
            for line in path.read_text(encoding="utf-8").splitlines(True)
            if line.startswith("#")
        )
        header = " ".join(header.split())
        pages = re.findall(r"docs/[\w/.-]+\.md", header)
        numbers = [
            n.replace("−", "-")
            for group in re.findall(
                r"((?:[-−]?\d+\.\d+(?: ±[\d.]+)?[,/ ]*(?:and )?)+) ?nats", header
            )
            for n in re.findall(r"[-−]?\d+\.\d+", group)
        ]
        if not numbers:
            continue
        assert pages, f"{path.name}: figures {numbers} without the page that holds them"
        text = " ".join((root / page).read_text(encoding="utf-8") for page in pages)
        text = text.replace("−", "-")
        missing = [n for n in numbers if not re.search(rf"(?<![\d.]){re.escape(n)}(?!\d)", text)]
        assert not missing, f"{path.name}: {missing} are not on {', '.join(pages)}"
