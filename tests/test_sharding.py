"""Sharding the per-coordinate work over devices (2 forced CPU devices, in a subprocess)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # every test here starts processes or compiles for long

ROOT = Path(__file__).parents[1]


def _run_on_two_devices(code: str) -> str:
    """Run `code` in a fresh interpreter that sees 2 CPU devices; returns its stdout."""
    env = {**os.environ, "XLA_FLAGS": "--xla_force_host_platform_device_count=2"}
    result = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=ROOT,
        env=env,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    return result.stdout


_CASES = {
    "padding": """
        # |π| = 51 odd: one padded coordinate.
        cases = {"candidate": ("four_rooms_nav_smoke", ["method.policy_hidden=[7]"])}
        # The eq. 7 scorer, and 5 coordinates drawn per update: one padded on 2 devices (one
        # case, one compile: the two are independent of each other).
        cases["current-subset"] = ("four_rooms_nav_smoke", [
            "method.policy_hidden=[7]", "method.posterior=current",
            "method.coordinates_per_update=5"])
        # Keypoint networks on qr_nav, the layered candidates: |π| = 6 + 35 = 41.
        cases["keypoint"] = ("qr_nav", ["method.policy_hidden=[3]", "method.posterior_hidden=[4]",
                                        "method.batch=8", "method.warm_start_samples=256"])
        """,
    # The MLP critics (fitted per coordinate after the sharded targets) and every posterior
    # weight refitted per candidate (the base posterior replicated into the shards): one case.
    "variants": """
        cases = {"mlp-full": ("four_rooms_nav_smoke", [
            "method.policy_hidden=[7]", "method.critic=mlp", "method.candidate_fit=full"])}
        """,
}
_NAMES = {
    "padding": ["candidate", "current-subset", "keypoint"],
    "variants": ["mlp-full"],
}


@pytest.mark.parametrize("group", sorted(_CASES))
def test_sharded_update_equals_unsharded_with_padding(group: str) -> None:
    out = _run_on_two_devices(
        """
        import jax, numpy as np
        from jax.sharding import NamedSharding, PartitionSpec
        from secli.algos.skillset_empowerment import SkillsetEmpowerment
        from secli.config import load_pipeline

        assert len(jax.devices()) == 2
        mesh = jax.make_mesh((2,), ("p",))
        """
        + _CASES[group]
        + """
        for name, (pipeline, overrides) in cases.items():
            cfg = load_pipeline(f"pipelines/{pipeline}.yaml", overrides)
            env = cfg.env.make()
            plain = SkillsetEmpowerment(env, env.default_params, cfg.run_method)
            sharded = SkillsetEmpowerment(env, env.default_params, cfg.run_method, mesh)
            assert plain.num_params % 2 == 1
            assert plain.layered == (name == "keypoint")
            state = jax.jit(plain.init)(jax.random.PRNGKey(0))
            a, ma = jax.jit(plain.update)(state, jax.random.PRNGKey(1))
            replicated = jax.device_put(state, NamedSharding(mesh, PartitionSpec()))
            b, mb = jax.jit(sharded.update)(replicated, jax.random.PRNGKey(1))
            for x, y in zip(jax.tree.leaves((a, ma)), jax.tree.leaves((b, mb))):
                atol = 1e-5 if plain.layered else 1e-6
                np.testing.assert_allclose(np.asarray(x), np.asarray(y), rtol=1e-5, atol=atol)
            assert a.critic.params.shape[0] == plain.num_params  # the padding never reaches them
            print(name, "ok")
        """
    )
    assert out.split() == [word for name in _NAMES[group] for word in (name, "ok")]


def test_checkpoints_cross_restore_between_device_counts(tmp_path: Path) -> None:
    out = _run_on_two_devices(
        f"""
        import json
        import numpy as np
        from rich.console import Console
        from secli.config import load_pipeline
        from secli.run.train import train

        def run(name, *legs):
            for leg, (updates, devices) in enumerate(legs):
                cfg = load_pipeline(
                    "pipelines/four_rooms_nav_smoke.yaml",
                    [f"train.updates={{updates}}", f"train.devices={{devices}}",
                     "train.checkpoint_every=2", "train.log_every=1",
                     "method.actor_lr_decay=6"],  # the whole run's length in every leg
                )
                train(cfg, "{tmp_path}/" + name, resume=leg > 0, console=Console(quiet=True))
            lines = open("{tmp_path}/" + name + "/metrics.jsonl").read().splitlines()
            return [json.loads(line)["mi_train"] for line in lines]

        reference = run("one", (6, "1"))
        for legs in [((4, "2"), (6, "1")), ((4, "1"), (6, "auto"))]:
            np.testing.assert_allclose(run("x".join(d for _, d in legs), *legs), reference,
                                       rtol=1e-4, atol=1e-5)
        print("ok")
        """
    )
    assert out.strip() == "ok"


def test_device_errors() -> None:
    out = _run_on_two_devices(
        """
        from secli.errors import UserError
        from secli.run.compiled import resolve_devices

        assert len(resolve_devices("auto", "skillset_empowerment")) == 2
        for setting, method in [(3, "skillset_empowerment"), (2, "vic")]:
            try:
                resolve_devices(setting, method)
            except UserError as e:
                print(e)
        """
    )
    lines = out.splitlines()
    assert lines[0] == "train.devices: 3 requested, 2 available (cpu); use auto or at most 2"
    assert lines[1].startswith("train.devices: vic runs on one device")


def test_bench_times_sizes_and_device_counts(tmp_path: Path) -> None:
    out = _run_on_two_devices(
        f"""
        import json
        from typer.testing import CliRunner
        from secli.cli import app

        args = ["bench", "pipelines/four_rooms_nav_smoke.yaml", "--sizes", "1", "--sizes", "2",
                "--repeats", "2", "--out", "{tmp_path}/b.json"]
        result = CliRunner().invoke(app, args)
        assert result.exit_code == 0, result.output
        rows = json.load(open("{tmp_path}/b.json"))["rows"]
        print(sorted((r["size_factor"], r["devices"]) for r in rows))
        print(sorted(r["num_params"] for r in rows))
        print([round(r["params_ratio"], 2) for r in rows if r["devices"] == 1])
        print(sorted(r["time_ratio"] for r in rows if r["size_factor"] == 1))
        # the rates are the counts over the time, and more devices do the same work
        print(all(abs(r["flops_per_s"] * r["ms_per_update"] / 1e3 / r["flops_per_update"] - 1)
                  < 1e-6 and 0.1 < r["ms_per_update"] < 1e4 for r in rows))
        by = {{(r["size_factor"], r["devices"]): r["flops_per_update"] for r in rows}}
        print(by[(1, 1)] == by[(1, 2)] and by[(2, 1)] == by[(2, 2)] > by[(1, 1)])
        """
    )
    assert out.splitlines() == [
        "[(1, 1), (1, 2), (2, 1), (2, 2)]",
        "[58, 58, 114, 114]",  # (2+2)·8+8 + 8·2+2 and (2+2)·16+16 + 16·2+2
        "[1.0, 1.97]",
        "[1.0, 1.0]",
        "True",
        "True",
    ]
