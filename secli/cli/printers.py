"""The human-readable summaries the commands print (--json prints the result itself)."""

from __future__ import annotations

import math
import shlex
from pathlib import Path
from typing import Any

import typer


def print_train(result: Any) -> None:
    if result.trained:
        limit = "train.minutes reached, " if result.update < result.updates else ""
        typer.echo(
            f"trained to update {result.update}/{result.updates} ({limit}{result.wall_s:.1f} s of"
            f" training in all); evaluate with: secli eval {shlex.quote(str(result.run_dir))}"
        )


def print_eval(r: dict[str, Any]) -> None:
    d = r["skill_dim"]
    bound = (
        f"{r['train_bound_nats']:.3f} nats (mi_train logged at update {r['train_bound_update']})"
        if r["train_bound_nats"] is not None
        else "none logged at or before this update"
    )
    lines = [
        f"{r['name']} at update {r['update']} ({r['checkpoint']})",
        f"  skillset size   {r['mi_nats']:.3f} ± {r['mi_stderr']:.3f} nats  (held-out; mean ±"
        f" stderr over {r['repeats']} repeats × {r['samples']} samples)",
        f"                  ≈ {r['skills_approx']:.1f} distinguishable skills (e^MI);"
        f" posterior: {r['posterior_net']}",
        f"  underlying      {r['mi_underlying_nats']:.3f} ± {r['mi_underlying_stderr']:.3f} nats"
        "  (the same protocol, posterior on the underlying state s_n)",
        f"  phi             {r['phi']:.4f}  (skills z in [-{math.exp(r['phi']):.3g},"
        f" {math.exp(r['phi']):.3g}]^{d})",
        f"  H(Z)            {r['h_z_nats']:.3f} nats",
        f"  training bound  {bound}",
        f"  no information  {r['no_information_nats']:.3f} nats: what this estimator reads for a"
        f" skillset whose s_n tells nothing about z (a Gaussian posterior fitted to uniform"
        f" skills loses {-r['no_information_nats'] / d:.3f} nats per dimension, d = {d})",
    ]
    if r["export"]:
        lines.append(f"  samples         written to {r['export']}")
    typer.echo("\n".join(lines))


def print_figures(paths: list[Path]) -> None:
    typer.echo("\n".join(str(p) for p in paths))


def print_hier(s: dict[str, Any]) -> None:
    lines = [
        f"{s['task']} over {s['run_dir']} (skillset update {s['update']}),"
        f" {s['primitive_steps']} primitive steps per agent"
        + (f", mean of seeds {', '.join(map(str, s['seeds']))}:" if len(s["seeds"]) > 1 else ":")
    ]
    lines += [
        f"  {name:<10} success {a['success']:.3f}  return {a['return']:.3f}"
        for name, a in s["agents"].items()
    ]
    lines.append(f"  written: {s['summary']}, {s['figure']}")
    typer.echo("\n".join(lines))


def print_reach(r: dict[str, Any]) -> None:
    def row(label: str, rate: float | None, stderr: float | None, distance: float | None) -> str:
        if rate is None:
            return f"  {label:<18} none (the method keeps no map from states to skills)"
        return f"  {label:<18} success {rate:.3f} ± {stderr:.3f}   mean distance {distance:.3f}"

    lines = [
        f"{r['name']} at update {r['update']} ({r['checkpoint']}): {r['goals']} goals,"
        f" reached within {r['tolerance']:g} {r['distance_units']}",
        row(
            "training posterior",
            r["success_rate_training_posterior"],
            r["success_stderr_training_posterior"],
            r["mean_distance_training_posterior"],
        ),
        row(
            "fresh posterior",
            r["success_rate_fresh_posterior"],
            r["success_stderr_fresh_posterior"],
            r["mean_distance_fresh_posterior"],
        ),
        row(
            "random skills",
            r["random_success_rate"],
            r["random_success_stderr"],
            r["random_mean_distance"],
        ),
        row(
            f"oracle ({r['oracle_skills']}x{r['oracle_rollouts']})",
            r["oracle_success_rate"],
            r["oracle_success_stderr"],
            r["oracle_mean_distance"],
        ),
    ]
    if r["training_chooser"]:
        lines.append(f"  training posterior: {r['training_chooser']}")
    typer.echo("\n".join(lines))
