"""The commands that read a trained run: eval, visualize, reach, hier-policy."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

import secli.cli.printers as printers
from secli.cli.options import RecordOpt
from secli.cli.registry import command
from secli.errors import UserError


@command(name="eval")
def eval_(
    checkpoint: Annotated[
        Path,
        typer.Argument(
            help="Run directory (its latest checkpoint) or a checkpoint folder RUN/checkpoints/N.",
            show_default=False,
        ),
    ],
    step: Annotated[
        int | None, typer.Option(help="Evaluate the checkpoint of this update.", show_default=False)
    ] = None,
    samples: Annotated[
        int | None,
        typer.Option(
            min=16,
            max=1 << 24,  # secli.config.fields.MAX_SAMPLES, eval.samples' cap
            help=r"Skills per repeat \[default: the run's eval.samples].",
            show_default=False,
        ),
    ] = None,
    repeats: Annotated[
        int | None,
        typer.Option(
            min=1,
            help=r"Independent repeats \[default: the run's eval.repeats].",
            show_default=False,
        ),
    ] = None,
    seed: Annotated[int, typer.Option(min=0, help="Evaluation random seed.")] = 0,
    json_output: Annotated[
        bool, typer.Option("--json", help="Print one JSON object instead of the summary.")
    ] = False,
    export: Annotated[
        Path | None,
        typer.Option(
            "--export-samples",
            metavar="FILE.npz",
            help="Also write rollouts of the skillset to this .npz (keys below).",
            show_default=False,
        ),
    ] = None,
    rep_skills: Annotated[int, typer.Option(min=1, help="Skills M in rep_z / rep_state_n.")] = 64,
    rep_rollouts: Annotated[
        int, typer.Option(min=1, help="Rollouts K of each of them in rep_state_n.")
    ] = 32,
) -> None:
    """Measure a checkpoint's skillset size in nats (held-out; docs/evaluation.md).

    Reports Ĩ(Z; S_n) as mean ± stderr over repeats, e^Ĩ, φ, H(Z), the
    training-time bound and the estimator's no-information reading, and
    appends the result to RUN/eval.jsonl.

    --export-samples writes an .npz with keys:
    z [N, d], obs_n [N, obs], state_n [N, underlying]: N = --samples i.i.d.
    skills; rep_z [M, d], rep_state_n [M, K, underlying]: M = --rep-skills
    skills rolled out K = --rep-rollouts times each; phi, mi_nats: scalars.

    Example: secli eval checkpoints/four_rooms_nav/seed-0 --step 500 --json
    """
    import json

    from secli.run.evaluate import evaluate_run

    evaluate_run(
        checkpoint,
        step=step,
        samples=samples,
        repeats=repeats,
        seed=seed,
        export=export,
        rep_skills=rep_skills,
        rep_rollouts=rep_rollouts,
        show=lambda record: (
            typer.echo(json.dumps(record)) if json_output else printers.print_eval(record)
        ),
    )


@command
def visualize(
    run_dir: Annotated[
        Path,
        typer.Argument(
            help="Run directory (its latest checkpoint) or a checkpoint folder RUN/checkpoints/N.",
            show_default=False,
        ),
    ],
    out: Annotated[
        Path | None,
        typer.Option(
            help=r"Output folder \[default: RUN_DIR/figures/].  The figures replace visualize's"
            " own earlier ones there; a file of the same name that secli did not write (not"
            " listed in the folder's .secli-outputs.json) is refused, before any rollout.",
            show_default=False,
        ),
    ] = None,
    untrained: Annotated[
        bool,
        typer.Option(
            "--untrained", help="Draw the skillset of update 0 (files named *_untrained.png)."
        ),
    ] = False,
    skills: Annotated[
        int | None,
        typer.Option(
            min=1,
            max=1 << 24,  # secli.config.fields.MAX_SAMPLES, visualize.skills' cap
            help=r"Skills in h_sn.png \[default: the run's visualize.skills].",
            show_default=False,
        ),
    ] = None,
    seed: Annotated[int, typer.Option(min=0, help="Random seed of the rollouts.")] = 0,
) -> None:
    """Draw the paper's entropy figures of a run's skillset as PNG files.

    h_sn.png (H(S_n): skill-terminating states of many skills), h_sn_given_z.png
    (H(S_n|Z): 4 skills x 12 rollouts), h_z.png (H(Z), H(Z|S_n): the skill cube
    and posterior samples), curve.png (training curves), rollout.png (QR
    domains: observations along one skill) and before_after.png (update 0 vs
    now).  Prints the paths written.

    Example: secli visualize checkpoints/four_rooms_nav_quick/seed-0 --untrained
    """
    from secli.run.visualize import visualize_run

    printers.print_figures(
        visualize_run(run_dir, out=out, untrained=untrained, skills=skills, seed=seed)
    )


@command(name="hier-policy")
def hier_policy(
    run_dir: Annotated[
        Path, typer.Argument(help="Run directory with a trained skillset.", show_default=False)
    ],
    task: Annotated[
        str | None,
        typer.Option(
            help=r"Downstream task, TASK or ENV:TASK \[default: the run's hier_policy.task];"
            " a name that is not one of the run's domain's tasks is refused with their list"
            " (secli.core.tasks).",
            show_default=False,
        ),
    ] = None,
    iterations: Annotated[
        int | None,
        typer.Option(
            min=1,
            help=r"PPO iterations per agent \[default: the run's hier_policy.iterations].",
            show_default=False,
        ),
    ] = None,
    seed: Annotated[
        list[int] | None,
        typer.Option(
            min=0,
            metavar="SEED",
            help=r"PPO seed of the agents; repeat it (--seed 0 --seed 1 --seed 2) to train each"
            r" agent once per seed and report the mean \[default: 0].",
            show_default=False,
        ),
    ] = None,
    vic: Annotated[
        Path | None,
        typer.Option(
            help="A VIC run directory of the same domain: adds an agent over its skillset.",
            show_default=False,
        ),
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option(
            help=r"Output folder \[default: RUN_DIR/hier/<task>/].  A file or folder there of"
            " the result's names that secli did not write (not listed in the folder's"
            " .secli-outputs.json) is refused, before anything trains.",
            show_default=False,
        ),
    ] = None,
    record: RecordOpt = None,
    force: Annotated[
        bool,
        typer.Option(
            "--force",
            help="Replace secli's earlier result in the output folder (refused without it,"
            " before anything trains); never a file secli did not write.",
        ),
    ] = False,
) -> None:
    """Train a hierarchical agent whose actions are the run's skills (appendix E).

    Trains PPO agents on the task for the same number of primitive environment
    steps: over the latest skillset, over the untrained (update 0) skillset,
    over a VIC run's skillset (with --vic), and a flat agent on primitive
    actions.  Writes summary.json (final success rates and returns, training
    curves; means over the seeds and per seed), curves.png and the agents'
    parameters (orbax) into the output folder.

    Example: secli hier-policy checkpoints/four_rooms_nav_quick/seed-0 --seed 0 --seed 1 --seed 2
    """
    from secli.results import result_records
    from secli.run.hier_policy import hier_policy_run

    seeds = seed or [0]
    _check_records_file(record)
    summary = hier_policy_run(
        run_dir, task=task, iterations=iterations, seed=seeds, vic=vic, out=out, force=force
    )
    printers.print_hier(summary)
    if record is not None:
        command = result_records.command_line(  # what ran, but --record
            "hier-policy",
            run_dir,
            *("--task", summary["task"].split(":")[1], "--iterations", summary["iterations"]),
            *(word for s in seeds for word in ("--seed", s)),
            *(("--vic", vic) if vic else ()),
            *(("--out", out) if out else ()),
            *(("--force",) if force else ()),
        )
        result_records.append(record, result_records.hier_record(summary, command))
        typer.echo(f"  recorded: {record}")


@command
def reach(
    run_dir: Annotated[
        Path,
        typer.Argument(
            help="Run directory (its latest checkpoint) or a checkpoint folder RUN/checkpoints/N.",
            show_default=False,
        ),
    ],
    goals: Annotated[
        int, typer.Option(min=1, max=1 << 24, help="Goals drawn from the goal space.")
    ] = 1000,
    seed: Annotated[int, typer.Option(min=0, help="Random seed of goals and rollouts.")] = 0,
    step: Annotated[
        int | None, typer.Option(help="Use the checkpoint of this update.", show_default=False)
    ] = None,
    oracle_skills: Annotated[
        int, typer.Option(min=1, max=1 << 24, help="Skills M the oracle picks from, per goal.")
    ] = 1024,
    oracle_rollouts: Annotated[
        int, typer.Option(min=1, help="Rollouts R of each of the oracle's skills.")
    ] = 8,
    json_output: Annotated[
        bool, typer.Option("--json", help="Print one JSON object instead of the summary.")
    ] = False,
    record: RecordOpt = None,
) -> None:
    """Zero-shot goal reaching: goals mapped to skills, executed once each.

    Draws --goals goals from the domain's goal space, maps each to a skill
    and runs it for n steps from the start (action and environment noise
    included); reports the success rate (within the goal space's tolerance)
    and mean distance of: the method's own map (training posterior; GCRL:
    its goal-conditioned policy), a fresh posterior q(z | goal) fitted to
    the skillset's rollouts, random skills, and an oracle (per goal the best
    of M skills, each rolled out R times).  success_rate is the method's own
    map where it has one, else the fresh posterior's.  An environment
    without a goal space (Env.goal_space) is refused.

    Example: secli reach checkpoints/four_rooms_nav_quick/seed-0 --goals 1000 --json
    """
    import json

    from secli.results import result_records
    from secli.run.reach import reach_run

    _check_records_file(record)
    r = reach_run(
        run_dir,
        step=step,
        goals=goals,
        seed=seed,
        oracle_skills=oracle_skills,
        oracle_rollouts=oracle_rollouts,
    )
    if json_output:
        typer.echo(json.dumps(r))
    else:
        printers.print_reach(r)
    if record is not None:
        command = result_records.command_line(  # what ran, but --record; the result: --json's
            "reach",
            run_dir,
            *("--goals", goals, "--seed", seed),
            *(("--step", step) if step is not None else ()),
            *("--oracle-skills", oracle_skills, "--oracle-rollouts", oracle_rollouts, "--json"),
        )
        where = Path(r["checkpoint"]).parents[1]  # the run directory
        result_records.append(record, result_records.reach_record(r, where, command))
        if not json_output:
            typer.echo(f"  recorded: {record}")


def _check_records_file(record: Path | None) -> None:
    """A records file the result can be appended to: a `UserError` naming it before any work."""
    from secli.results import result_records

    if record is None:
        return
    if record.exists() and not record.is_file():
        raise UserError(f"--record {record}: not a file; give a .jsonl file path")
    result_records.read(record)  # a file that is not records is named, with its line
