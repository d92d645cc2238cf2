"""`secli reproduce`: the benchmark driver.  Expands a named budget's run specs
(`secli.results.budgets`) over domains, methods and seeds, trains and scores each run in a folder
the user names, and renders its Table 1 beside the shipped figures.

Layout of OUT:

    runs/<budget>/<domain>/<method>/seed-<S>/   one run directory each (config.yaml, metrics,
                                                checkpoints, eval.jsonl, provenance.json)
    records/<budget>.jsonl                      one `Record` per finished run
    table1.md                                   the rendered table of every budget in records/

Resumable: a run with a record is done; a run directory with a saved checkpoint resumes from its
latest, one without (a call killed as the run started) trains afresh; an interrupted call loses
at most the work since a run's last checkpoint.  Every run's config is checked, and a
table1.md that secli did not write refused, before anything runs.  A run is locked
(`secli.run.run_lock`) from before its record is looked up until it is recorded, so two calls
into one OUT never record one run twice.  The shipped records (benchmarks/results/) are read
only, for the reference column, and never consulted to skip a run.
"""

from __future__ import annotations

import dataclasses
import json
import statistics
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

import yaml

from secli.config import load_pipeline
from secli.config.shipped import shipped
from secli.errors import UserError
from secli.results import budgets, records, tables
from secli.results.budgets import NO_CAP, RunSpec
from secli.results.jsonl import read_records
from secli.run.checkpoint import Checkpoints, finished_steps
from secli.run.failures import stop_on_signal
from secli.run.files import write_whole
from secli.run.run_dir import CHECKPOINTS, CONFIG, EVALS, METRICS
from secli.run.run_lock import run_lock

PROVENANCE = "provenance.json"
TABLE = "table1.md"
TABLE_MARK = "<!-- rendered by `secli reproduce` from records/; it rewrites this file -->"
"""The first line of every table1.md secli writes: the only table1.md it replaces."""


def run_dir(out: Path, budget: str, spec: RunSpec, seed: int) -> Path:
    return out / "runs" / budget / spec.domain / spec.method / f"seed-{seed}"


def records_file(out: Path, budget: str) -> Path:
    return out / "records" / f"{budget}.jsonl"


def overrides(spec: RunSpec, seed: int) -> list[str]:
    """The spec's overrides and the seed; a wall-clock run of a pipeline whose actor rate decays
    over `train.updates` keeps its own schedule length (the cap is lifted, the decay is not),
    unless the spec sets `method.actor_lr_decay` itself."""
    extra = []
    own_decay = any(o.startswith("method.actor_lr_decay=") for o in spec.overrides)
    if NO_CAP in spec.overrides and not own_decay:
        own = load_pipeline(pipeline_path(spec))
        if getattr(own.method, "actor_lr_decay", None) == "updates":  # pin it to the file's
            extra.append(f"method.actor_lr_decay={own.method.decay_length(own.train.updates)}")
    return [*spec.overrides, *extra, f"seed={seed}"]


def pipeline_path(spec: RunSpec) -> Path:
    """The shipped pipeline file of `spec` (inside the package: any install runs it)."""
    return shipped()[spec.pipeline.removesuffix(".yaml")]


def check_out(out: Path) -> None:
    """Refuse an OUT inside the shipped results: the reference stays as committed."""
    results = tables.SHIPPED.parent.resolve()
    if out.resolve() == results or results in out.resolve().parents:
        raise UserError(
            f"--out {out}: inside the shipped results ({results}); name a folder of your own,"
            " e.g. --out reproduce/"
        )


def reproduce(
    out: Path,
    budget: str,
    domains: list[str] | None = None,
    methods: list[str] | None = None,
    seeds: list[int] | None = None,
    log: Callable[[str], None] = print,
    console: Any = None,
) -> Path:
    """Train and score every run of `budget` (restricted to `domains`, `methods`, `seeds`) not
    yet recorded in `out`; returns `out/table1.md`, rendered from all of `out`'s records.

    Refused (`UserError`) before anything runs: a run whose config does not validate, and an
    `out/table1.md` that secli did not write (`check_table`).  A signal stops it at a safe point:
    in training as `secli.run.train` does, at once while a run is scored, else before the next
    run; a second one at once."""
    runs = checked_runs(out, budget, domains, methods, seeds)
    path = records_file(out, budget)
    with stop_on_signal() as stop:
        for i, (spec, seed) in enumerate(runs, 1):
            stop.check()
            where = run_dir(out, budget, spec, seed)
            tag = f"[{i}/{len(runs)}] {budget} {spec.domain} {spec.method} seed {seed}"
            with run_lock(where):  # another call into `out` may have recorded it meanwhile
                done = {(r.domain, r.method, r.seed) for r in records.read(path)}
                if (spec.domain, spec.method, seed) in done:
                    log(f"{tag}: recorded in {path}, skipped")
                    continue
                log(f"{tag}: training in {where}")
                record = run_one(out, budget, spec, seed, console)
                records.append(path, record)
            log(f"{tag}: {record.mi_nats:.3f} nats at update {record.updates}")
        return write_table(out)


def checked_runs(
    out: Path,
    budget: str,
    domains: list[str] | None,
    methods: list[str] | None,
    seeds: list[int] | None,
) -> list[tuple[RunSpec, int]]:
    """The (spec, seed) runs `reproduce` would do, each config validated and `out` checked
    (`check_out`, `check_table`); a `UserError` before anything is written."""
    check_out(out)
    _check_choices(budget, domains, methods)
    runs = budgets.expand(budget, domains, methods, seeds)
    if not runs:
        raise UserError(
            f"budget {budget!r} has no run for --domains {','.join(domains or [])} and --methods"
            f" {','.join(methods or [])}; see `secli reproduce --help` for its cells"
        )
    for spec, seed in runs:
        cell_config(budget, spec, seed)
    check_table(out)
    return runs


class PlannedRun(NamedTuple):
    """One run of a `reproduce` call as `plan` sees it before anything runs."""

    label: str  # "domain method seed S"
    run_dir: Path
    state: str  # recorded (skipped), continues from a checkpoint, or new
    estimate: str  # the training time to expect


def plan(
    out: Path,
    budget: str,
    domains: list[str] | None = None,
    methods: list[str] | None = None,
    seeds: list[int] | None = None,
) -> list[PlannedRun]:
    """What `reproduce` with these arguments would do (`secli reproduce --dry-run`): every run,
    where it would be written, whether it is recorded already or would continue, and its
    expected training time (a wall-clock run's minutes, else the median of the shipped runs'
    recorded training time); validated as `reproduce` validates, nothing written."""
    runs = checked_runs(out, budget, domains, methods, seeds)
    done = {(r.domain, r.method, r.seed) for r in records.read(records_file(out, budget))}
    shipped_walls: dict[tuple[str, str], list[float]] = {}
    for r in tables.shipped(budget):
        if r.train_wall_s is not None:
            shipped_walls.setdefault((r.domain, r.method), []).append(r.train_wall_s)
    planned = []
    for spec, seed in runs:
        where = run_dir(out, budget, spec, seed)
        if (spec.domain, spec.method, seed) in done:
            state = "recorded: skipped"
        elif finished_steps(where / CHECKPOINTS):
            state = "continues from its checkpoint"
        else:
            state = "new"
        planned.append(
            PlannedRun(
                f"{spec.domain} {spec.method} seed {seed}",
                where,
                state,
                _estimate(spec, shipped_walls.get((spec.domain, spec.method), [])),
            )
        )
    return planned


def _estimate(spec: RunSpec, walls: list[float]) -> str:
    """A run's training time to expect: its `train.minutes`, or the shipped runs' median."""
    minutes = [o.partition("=")[2] for o in spec.overrides if o.startswith("train.minutes=")]
    if minutes:
        return f"{float(minutes[-1]):g} min of training"
    if walls:
        return f"about {statistics.median(walls) / 60:.0f} min (the shipped runs)"
    return "not measured"


def _check_choices(budget: str, domains: list[str] | None, methods: list[str] | None) -> None:
    if budget not in budgets.BUDGETS:
        known = ", ".join(budgets.BUDGETS)
        raise UserError(f"--budget {budget}: unknown; choose one of {known}")
    cells = budgets.BUDGETS[budget].specs
    for option, asked, known in (
        ("--domains", domains, list(dict.fromkeys(s.domain for s in cells))),
        ("--methods", methods, list(budgets.METHODS)),
    ):
        wrong = [a for a in asked or [] if a not in known]
        if wrong:
            raise UserError(f"{option} {','.join(wrong)}: unknown; choose from {', '.join(known)}")


def run_one(
    out: Path, budget: str, spec: RunSpec, seed: int, console: Any = None
) -> records.Record:
    """Train (or resume, from a saved checkpoint) and score one run; write its provenance;
    return its record."""
    where = run_dir(out, budget, spec, seed)
    sets = overrides(spec, seed)
    resume = bool(finished_steps(where / CHECKPOINTS))  # else what a killed start left goes
    trained = _stage(
        cell_config(budget, spec, seed), where, resume=resume, force=not resume, console=console
    )
    record = score(
        where, trained.update, budget, spec.pipeline, sets, spec.eval_samples, spec.eval_repeats
    )
    record = dataclasses.replace(
        record, train_wall_s=trained.wall_s, run_dir=str(where.relative_to(out))
    )
    if (record.domain, record.method) != (spec.domain, spec.method):
        raise UserError(f"{spec.pipeline}: trains {record.domain} / {record.method}, not {spec}")
    made = {**record.provenance, "budget": budget, "pipeline": spec.pipeline, "overrides": sets}
    text = json.dumps(made, indent=1) + "\n"
    write_whole(where / PROVENANCE, lambda tmp: tmp.write_text(text, encoding="utf-8"))
    return record


def cell_config(budget: str, spec: RunSpec, seed: int) -> Any:
    """The validated training config of one run (`PipelineConfig`); `UserError` naming the run."""
    try:
        return load_pipeline(pipeline_path(spec), [*overrides(spec, seed), "stages=[train]"])
    except UserError as e:
        raise UserError(f"{budget} {spec.domain} {spec.method} seed {seed}: {e}") from None


def score(
    where: Path,
    step: int,
    budget: str,
    pipeline: str,
    sets: list[str],
    samples: int | None = None,
    repeats: int | None = None,
) -> records.Record:
    """The record of checkpoint `step` of the run in `where`: its evaluation at (`samples`,
    `repeats`, default the run's eval section) from eval.jsonl, else (the latest checkpoint
    only) the pipeline's eval stage; the training wall clock of the last metrics line at or
    before `step`; this process's provenance."""
    config = yaml.safe_load((where / CONFIG).read_text(encoding="utf-8"))
    wanted = (samples or config["eval"]["samples"], repeats or config["eval"]["repeats"])
    scored = [
        r
        for r in read_records(where / EVALS)
        if r["update"] == step and (r.get("samples"), r.get("repeats")) == wanted
    ]
    if not scored and step != _latest_checkpoint(where):
        raise UserError(
            f"{where}: update {step} is not evaluated (`secli eval {where} --step {step}`)"
        )
    if not scored:
        protocol = [f"eval.samples={wanted[0]}", f"eval.repeats={wanted[1]}", "stages=[eval]"]
        scored = [_stage(load_pipeline(where / CONFIG, protocol), where)]
    return record_of(where, budget, pipeline, sets, scored[-1])


def record_of(
    where: Path, budget: str, pipeline: str, sets: list[str], result: dict[str, Any]
) -> records.Record:
    """The record of the evaluation `result` (an eval.jsonl line's keys: update, samples,
    repeats, seed, mi_nats, mi_stderr, per_repeat, no_information_nats) of a checkpoint of
    the run in `where`, with the run's config, its training wall clock up to that update and
    this process's provenance."""
    config = yaml.safe_load((where / CONFIG).read_text(encoding="utf-8"))
    step = result["update"]
    wall = [r["wall_s"] for r in read_records(where / METRICS) if r["update"] <= step]
    prov = records.provenance()
    method = records.method_of(config["method"])
    return records.Record(
        version=records.SCHEMA_VERSION,
        budget=budget,
        domain=config["env"]["id"],
        method=method,
        seed=config["seed"],
        pipeline=pipeline,
        overrides=list(sets),
        config=config,
        config_hash=records.config_hash(config),
        updates=step,
        train_wall_s=wall[-1] if wall else None,
        eval={
            "samples": result["samples"],
            "repeats": result["repeats"],
            "seed": result["seed"],
            "checkpoint_update": result["update"],
        },
        mi_nats=float(result["mi_nats"]),
        mi_stderr=float(result["mi_stderr"]),
        per_repeat=[float(v) for v in result["per_repeat"]],
        no_information_nats=float(result["no_information_nats"]),
        run_dir=str(where),
        provenance=prov,
    )


def _stage(cfg: Any, where: Path, **kwargs: Any) -> Any:
    """Run the one stage `cfg.stages` names in `where` (`run_pipeline`); return its result."""
    from secli.run.pipeline import run_pipeline

    results: list[Any] = []
    run_pipeline(cfg, where, report=lambda stage, result: results.append(result), **kwargs)
    return results[-1]


def _latest_checkpoint(where: Path) -> int:
    with Checkpoints(where / CHECKPOINTS) as kept:
        return kept.steps()[-1]


def check_table(out: Path) -> Path:
    """`out/table1.md`, which `write_table` may replace: missing, or a file whose first line is
    `TABLE_MARK`; else (the user's file, a link, a folder) a `UserError` naming it."""
    target = out / TABLE
    if not (target.exists() or target.is_symlink()):
        return target
    first = ""
    if target.is_file() and not target.is_symlink():
        with target.open(encoding="utf-8", errors="replace") as f:
            first = f.read(len(TABLE_MARK) + 1)
    if first != TABLE_MARK + "\n":
        raise UserError(
            f"{target}: not a table `secli reproduce` wrote (it would start with the line"
            f" {TABLE_MARK}), so it is not replaced; move it away or choose another --out"
        )
    return target


def write_table(out: Path) -> Path:
    """Render `out/table1.md` from every budget recorded in `out`, the shipped figures beside,
    in place of the one secli wrote before (`check_table`); written whole."""
    parts = []
    for name in budgets.BUDGETS:
        mine = records.read(records_file(out, name))
        if mine:
            reference = tables.shipped(name)
            text = tables.render_table1(mine, name, reference, str(records_file(out, name)))
            parts.append(f"## Budget `{name}`\n\n{text}")
    text = f"{TABLE_MARK}\n\n" + "\n".join(parts)
    return write_whole(check_table(out), lambda tmp: tmp.write_text(text, encoding="utf-8"))
