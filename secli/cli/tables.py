"""The commands that tabulate results: report, reproduce."""

from __future__ import annotations

import shlex
from pathlib import Path
from typing import Annotated

import typer

import secli.cli.policy as policy
from secli.cli.options import JsonOpt, OutFilesOpt, is_json, listed
from secli.cli.registry import command
from secli.errors import UserError
from secli.results.budgets import BUDGETS


@command
def report(
    run_dirs: Annotated[
        list[Path],
        typer.Argument(
            help="Evaluated run directories, or folders of them (e.g. checkpoints/ or"
            " checkpoints/<name>/).",
            show_default=False,
        ),
    ],
    out: OutFilesOpt = None,
    json_output: JsonOpt = False,
) -> None:
    """Tabulate evaluated runs like the paper's Table 1: Ĩ in nats per domain and method.

    Each run counts with its latest evaluation in eval.jsonl (run `secli
    eval` first).  A path without config.yaml stands for the runs in it or
    one level further down (checkpoints/ or checkpoints/<name>/ of the
    default checkpoints/<name>/seed-<S>/).  Runs are grouped by domain
    (env.id) and method (method.id; `skillset_empowerment_eq7` for
    posterior: current): the interquartile mean over runs with its 95 %
    stratified-bootstrap interval, every run's value (a run that collapsed
    to the no-information value is marked and left out of the estimate),
    the paper's figure in brackets; then per domain the no-information
    reading, mean updates, and the probability of improvement of Skillset
    Empowerment over VIC and over its eq. 7 ablation.
    --json prints the groups as JSON instead; --out writes the table (FILE.md)
    or the JSON (FILE.json).

    Example: secli report checkpoints/ --out table1.md --out table1.json
    """
    import json

    from rich.console import Console

    from secli.run import report as rp

    groups = rp.aggregate(rp.collect(run_dirs))
    as_json = json.dumps(rp.to_records(groups), indent=2) + "\n"
    if json_output:
        typer.echo(as_json, nl=False)
    else:
        console = Console()
        console.print(rp.to_table(groups))
        for line in rp.notes(groups):
            console.print(line, markup=False, highlight=False)
    for path in out or []:
        path.write_text(as_json if is_json(path) else rp.to_markdown(groups), encoding="utf-8")


@command
def reproduce(
    out: Annotated[
        Path,
        typer.Option(
            "--out",
            metavar="DIR",
            help="Folder for the runs, records and table1.md.",
            show_default=False,
        ),
    ],
    budget: Annotated[
        str,
        typer.Option(
            metavar="NAME", help="Named budget: quick (Table 1), converged, or smoke (minutes)."
        ),
    ] = "quick",
    domains: Annotated[
        list[str] | None,
        typer.Option(
            "--domains",
            metavar="D",
            help="Domains (env ids), repeatable or a comma list."
            r" \[default: all of the budget's]",
            show_default=False,
        ),
    ] = None,
    methods: Annotated[
        list[str] | None,
        typer.Option(
            "--methods",
            metavar="M",
            help="Methods: skillset_empowerment, skillset_empowerment_eq7 (the eq. 7 ablation),"
            r" vic, gcrl, rig; repeatable or a comma list. \[default: all of the budget's]",
            show_default=False,
        ),
    ] = None,
    seeds: Annotated[
        list[str] | None,
        typer.Option(
            "--seeds",
            metavar="S",
            help=r"Seeds, repeatable or a comma list. \[default: 0,1,2]",
            show_default=False,
        ),
    ] = None,
    dry_run: Annotated[
        bool,
        typer.Option(
            "--dry-run",
            help="List the runs (recorded, to continue or new), where each would be written and"
            " its expected training time; check everything; write nothing.",
        ),
    ] = False,
) -> None:
    """Reproduce Table 1 (or part of it) into a folder of your own.

    Trains every (domain, method, seed) run of the budget that DIR does not
    yet hold, scores its latest checkpoint with the evaluation protocol,
    appends one record per run to DIR/records/<budget>.jsonl (with the
    resolved config, the secli version and commit, jax and jaxlib, device
    and machine) and renders DIR/table1.md with the shipped figures and the
    paper's beside yours.  Run the same command again to continue after an
    interruption.  Budgets (wall clock on a 2-core laptop-class CPU): quick,
    about 3 h per seed; converged, about 4.5 h per seed; smoke, a few
    minutes (12 runs of 20 updates).  Every run's config is checked before
    any trains, and a DIR/table1.md that secli did not write is refused
    (move it away).  Ctrl-C or SIGTERM stops it (exit 130 or 143) with the
    command that continues.

    Example: secli reproduce --domains four_rooms_nav --methods gcrl --seeds 0 --out repro/
    """
    from rich.console import Console

    from secli.run.failures import advising
    from secli.run.reproduce import plan
    from secli.run.reproduce import reproduce as run_reproduce
    from secli.run.train import Interrupted

    try:
        seed_list = [int(s) for s in listed(seeds) or []] or None
    except ValueError:
        raise UserError(
            f"--seeds {','.join(seeds or [])}: not integers, e.g. --seeds 0,1,2"
        ) from None
    if dry_run:
        runs = plan(out, budget, listed(domains), listed(methods), seed_list)
        for run in runs:
            typer.echo(f"{run.label}: {run.state}; {run.estimate}; {run.run_dir}")
        todo = sum(not run.state.startswith("recorded") for run in runs)
        typer.echo(
            f"{todo} of {len(runs)} runs to train; budget {budget}: {BUDGETS[budget].expected}"
        )
        return
    chosen = [("--domains", domains), ("--methods", methods), ("--seeds", seeds)]
    again = ["secli", "reproduce", "--budget", budget, "--out", str(out)]
    again = shlex.join([*again, *(a for o, v in chosen if v for a in (o, ",".join(v)))])
    try:
        with advising(lambda: f"continue with: {again}"):
            table = run_reproduce(
                out,
                budget,
                listed(domains),
                listed(methods),
                seed_list,
                log=typer.echo,
                console=Console(),
            )
    except Interrupted as e:
        saved = "checkpoint saved" if e.saved else e.why_not
        line = f"interrupted at update {e.update}; {saved}; continue with: {again}"
        raise policy.say_interrupted(line, e.signal) from None
    except KeyboardInterrupt as e:  # a run's start or its scoring, or between runs
        line = f"interrupted; continue with: {again}"
        raise policy.say_interrupted(line, policy.interrupt_signal(e)) from None
    typer.echo(table.read_text(encoding="utf-8"))
    typer.echo(f"written: {table}")
