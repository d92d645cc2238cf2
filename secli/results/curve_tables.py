"""The results tables besides Table 1, rendered from the shipped records.

- `render_curves`: every learning-curve run, one row per run (pipeline, method, seed), its
  untrained value and each scored checkpoint against the run's training clock or its updates.
- `render_equal_compute`: the eq. 7 ablation trained for the compute of the candidate
  posteriors (four_rooms_pnp), per seed, and both re-evaluated with more samples.
- `render_versus`: one method's Table 1 runs beside Skillset Empowerment's, per budget.
- `render_budgets`: Skillset Empowerment at the Table 1 budget beside the shipped CPU pipelines.
- `render_pipelines`: each Skillset Empowerment pipeline as shipped, per seed.
- `render_update_cost`: `BenchRecord`s, the time and FLOPs of one update per policy size.
- `render_runs`: one row per run of a comparison on one environment (docs/compare-methods.md):
  its method, seed, updates, training seconds and held-out Ĩ.

Each shows every seed's value, marks a collapsed run (`cells.COLLAPSED`) and leaves it out of
an estimate.  `BLOCKS` names them for `tables.rewrite`.
"""

from __future__ import annotations

from collections import Counter, defaultdict
from collections.abc import Callable
from pathlib import Path

from secli.results import bench_records
from secli.results.bench_records import BenchRecord
from secli.results.budgets import BUDGETS, METHODS
from secli.results.cells import COLLAPSED, estimate, group, machines, order, paper, per_seed, value
from secli.results.paper import DOMAINS, OURS
from secli.results.records import EQ7, Record, read

ROOT = Path(__file__).parents[2]
RECORDS = ROOT / "benchmarks" / "results" / "records"
SHOWN = "benchmarks/results/records"  # the folder as a reader of the repo sees it
NAMES = {OURS: "Skillset Empowerment", EQ7: "eq. 7 ablation", "vic": "VIC", "gcrl": "GCRL"}
NAMES |= {"rig": "RIG"}


def _protocol(r: Record) -> tuple:
    return r.eval["samples"], r.eval["seed"]


def runs_of(records: list[Record]) -> dict[tuple, list[Record]]:
    """Each run's checkpoints (sorted by update), the runs in the paper's order: one protocol
    per run, its usual (samples, eval seed); a checkpoint scored twice by it, its first
    record."""
    runs: dict[tuple, list[Record]] = defaultdict(list)
    for r in sorted(records, key=lambda r: r.seed):
        runs[r.domain, r.method, r.seed, r.run_dir].append(r)
    out = {}
    for key, points in runs.items():
        usual = Counter(_protocol(p) for p in points).most_common(1)[0][0]
        by_update: dict[int, Record] = {}
        for p in points:
            if _protocol(p) == usual:
                by_update.setdefault(p.updates, p)
        out[key] = [by_update[u] for u in sorted(by_update)]
    return dict(
        sorted(out.items(), key=lambda kv: (order(kv[0][0], DOMAINS), order(kv[0][1], METHODS)))
    )


def _point(p: Record) -> str:
    """`updates (minutes): value` of one checkpoint, the minutes where recorded."""
    minutes = "" if p.train_wall_s is None else f" ({p.train_wall_s / 60:.1f} min)"
    return f"{p.updates}{minutes}: {value(p)}"


def render_curves(records: list[Record], source: str) -> str:
    """Markdown: one row per learning-curve run of `records` (see the module docstring)."""
    lines = [
        "Held-out Ĩ(Z; S_n) in nats at every scored checkpoint of each run, as `updates"
        " (training minutes, compile included, evaluations excluded, where the run recorded"
        " them): Ĩ`, the last in bold; ms/update is the last checkpoint's training time over"
        f" its updates (a run that shared the machine reads slower). {COLLAPSED} marks a checkpoint"
        f" at the no-information value. Machine: {machines(records)}. Records: `{source}`.",
        "",
        "| pipeline | method | seed | untrained | checkpoints | ms/update | paper | run |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    notes = []
    for (domain, method, seed, run_dir), points in runs_of(records).items():
        start = [p for p in points if p.updates == 0]
        trained = [p for p in points if p.updates > 0]
        marks = [_point(p) for p in trained]
        if marks:
            head, _, tail = marks[-1].rpartition(": ")
            marks[-1] = f"{head}: **{tail}**"
        last = trained[-1] if trained else None
        ms = "–"
        if last is not None and last.train_wall_s is not None:
            ms = f"{1000 * last.train_wall_s / last.updates:.0f}"
        untrained = value(start[-1]) if start else "–"
        lines.append(
            f"| {points[0].pipeline} | {method} | {seed} | {untrained} | {' · '.join(marks)} |"
            f" {ms} | {paper(domain, method)} | `{run_dir}` |"
        )
        notes += [f"- `{run_dir}`: {p}" for p in dict.fromkeys(p.note for p in points) if p]
    return "\n".join([*lines, "", *notes]).rstrip() + "\n"


def _final(records: list[Record], domain: str, method: str) -> dict[int, Record]:
    """Per seed, the last checkpoint of the learning-curve run of (`domain`, `method`)."""
    return {
        seed: points[-1]
        for (d, m, seed, _), points in runs_of(records).items()
        if d == domain and m == method
    }


def _at(r: Record | None) -> str:
    if r is None:
        return "–"
    minutes = "" if r.train_wall_s is None else f", {r.train_wall_s / 60:.1f} min"
    return f"{value(r)} ({r.updates} updates{minutes})"


def render_equal_compute(
    curves: list[Record], equal: list[Record], domain: str = "four_rooms_pnp"
) -> str:
    """Markdown: per seed on `domain`, the eq. 7 ablation's run of `equal` beside the candidate
    posteriors' run of `curves`, each at its last checkpoint, then both re-evaluated with the
    larger sample count of `equal`'s re-evaluations."""
    trained = [r for r in equal if r.run_dir.startswith("archive/")]
    again = [r for r in equal if r not in trained and r.eval["samples"]]
    ours, eq7 = _final(curves, domain, OURS), _final(trained, domain, EQ7)
    samples = max((r.eval["samples"] for r in again), default=None)
    reeval = {}
    for r in sorted(again, key=lambda r: r.updates):
        if r.eval["samples"] == samples:
            reeval[r.method, r.seed] = r
    head = f"{samples} × {again[0].eval['repeats']} samples" if again else "more samples"
    lines = [
        f"{domain}: the eq. 7 ablation for about the compute of the candidate posteriors"
        " (eq. 16), per seed: Ĩ in nats at the last checkpoint (updates, training minutes"
        f" where recorded), then the same checkpoints re-evaluated with {head}."
        f" {COLLAPSED} marks a collapsed run. Machine: {machines([*curves, *equal])}."
        f" Records: `{SHOWN}/equal_compute.jsonl`, `{SHOWN}/curves.jsonl`.",
        "",
        f"| seed | eq. 7 | eq. 16 | eq. 7, {head} | eq. 16, {head} |",
        "| --- | --- | --- | --- | --- |",
    ]
    for seed in sorted({*ours, *eq7}):
        cells = [_at(eq7.get(seed)), _at(ours.get(seed))]
        cells += [_at(reeval.get((m, seed))) for m in (EQ7, OURS)]
        lines.append(f"| {seed} | {' | '.join(cells)} |")
    return "\n".join(lines) + "\n"


def _cell(runs: list[Record] | None) -> str:
    """`per seed (updates)` and, over two or more seeds, the estimate."""
    if not runs:
        return "–"
    steps = sorted({r.updates for r in runs})
    span = f"{steps[0]}" if len(steps) == 1 else f"{steps[0]}–{steps[-1]}"
    text = f"{per_seed(runs)} ({span} updates)"
    return text + (f"; IQM {estimate(runs)}" if len(runs) > 1 else "")


def render_versus(tables: dict[str, list[Record]], method: str, other: str = OURS) -> str:
    """Markdown: per budget of `tables` (budget -> records) and domain where `method` ran, its
    runs beside `other`'s: every seed's value (seeds in order), the updates, the interquartile
    mean [95 % bootstrap interval] of the runs that did not collapse, the paper's figures."""
    a, b = NAMES.get(method, method), NAMES.get(other, other)
    lines = [
        f"Held-out Ĩ(Z; S_n) in nats of {'the ' * (method == EQ7)}{a} beside {b}, per seed"
        " (in seed order), with the"
        " interquartile mean [95 % stratified-bootstrap interval] over the seeds that did"
        f" not collapse ({COLLAPSED}: collapsed, shown, not averaged). Records:"
        f" {', '.join(f'`{SHOWN}/{k}.jsonl`' for k in tables)}.",
        "",
        f"| domain | budget | {a} | {b} | paper: {a} / {b} |",
        "| --- | --- | --- | --- | --- |",
    ]
    for budget, records in tables.items():
        cells = group(r for r in records if r.budget == budget)
        for (domain, m), runs in cells.items():
            if m != method:
                continue
            lines.append(
                f"| {domain} | `{budget}` | {_cell(runs)} | {_cell(cells.get((domain, other)))} |"
                f" {paper(domain, method)} / {paper(domain, other)} |"
            )
    budgets = [f"`{k}`: {BUDGETS[k].title}" for k in tables if k in BUDGETS]
    return "\n".join([*lines, "", *(f"- {t}" for t in budgets)]) + "\n"


def render_budgets(quick: list[Record], converged: list[Record], curves: list[Record]) -> str:
    """Markdown: per domain, Skillset Empowerment's runs at the `quick` budget beside the
    shipped CPU pipeline trained to its own length (the `converged` records, else the last
    checkpoint of the learning-curve runs of `curves`)."""
    short, full = group(quick), group(converged)
    lines = [
        "Held-out Ĩ(Z; S_n) in nats of Skillset Empowerment, per seed (in seed order): at the"
        " Table 1 budget, and the shipped CPU pipeline (`pipelines/<domain>.yaml`) trained"
        f" to its length (the last checkpoint of its learning curve where the converged"
        f" records lack the domain). {COLLAPSED}: collapsed, shown, not averaged. Records:"
        f" `{SHOWN}/quick.jsonl`, `{SHOWN}/converged.jsonl`, `{SHOWN}/curves.jsonl`.",
        "",
        "| domain | Table 1 budget | shipped CPU pipeline | paper |",
        "| --- | --- | --- | --- |",
    ]
    domains = sorted(
        {d for d, m in [*short, *full] if m == OURS} | {r.domain for r in curves},
        key=lambda d: order(d, DOMAINS),
    )
    for domain in domains:
        runs = full.get((domain, OURS))
        if runs is None:
            finals = _final([r for r in curves if r.method == OURS], domain, OURS)
            runs = [finals[s] for s in sorted(finals)]
        lines.append(
            f"| {domain} | {_cell(short.get((domain, OURS)))} | {_cell(runs)} |"
            f" {paper(domain, OURS)} |"
        )
    return "\n".join(lines) + "\n"


def render_pipelines(quick: list[Record], curves: list[Record]) -> str:
    """Markdown: per Skillset Empowerment pipeline, its runs as shipped (the `quick` records
    without overrides, the last checkpoint of each learning-curve run of `curves`): updates,
    every seed's value, the training minutes where recorded."""
    runs: dict[str, list[Record]] = defaultdict(list)
    for r in sorted(quick, key=lambda r: r.seed):
        if r.method == OURS and not r.overrides:
            runs[r.pipeline].append(r)
    for (_, method, _, _), points in runs_of(curves).items():
        if method == OURS:
            runs[points[-1].pipeline].append(points[-1])
    lines = [
        "Held-out Ĩ(Z; S_n) in nats of each Skillset Empowerment pipeline as shipped, per seed"
        " (latest checkpoint; training minutes where the run recorded them, compile included)."
        f" {COLLAPSED}: collapsed. Records: `{SHOWN}/quick.jsonl`, `{SHOWN}/curves.jsonl`.",
        "",
        "| pipeline | updates | Ĩ, seeds | training minutes |",
        "| --- | --- | --- | --- |",
    ]
    for pipeline, rs in runs.items():
        steps = sorted({r.updates for r in rs})
        span = f"{steps[0]}" if len(steps) == 1 else f"{steps[0]}–{steps[-1]}"
        seeds = ", ".join(str(r.seed) for r in rs)
        minutes = ", ".join(
            "–" if r.train_wall_s is None else f"{r.train_wall_s / 60:.1f}" for r in rs
        )
        if all(r.train_wall_s is None for r in rs):
            minutes = "not recorded"
        lines.append(f"| `{pipeline}` | {span} | {per_seed(rs)} (seeds {seeds}) | {minutes} |")
    return "\n".join(lines) + "\n"


def render_update_cost(rows: list[BenchRecord], source: str) -> str:
    """Markdown: one row per timed configuration (posterior, |π|), in the records' order."""
    domains = ", ".join(sorted({r.domain for r in rows}))
    shared = set.intersection(*(set(r.overrides) for r in rows)) if rows else set()
    settings = ", ".join(sorted(shared))
    matmul = ", ".join(f"{v / 1e9:.0f}" for v in sorted({r.matmul_flops_per_s for r in rows}))
    machine = "; ".join(sorted({r.provenance.get("machine") or "not recorded" for r in rows}))
    jax = ", ".join(sorted({str(r.provenance.get("jax")) for r in rows}))
    lines = [
        f"One update of Skillset Empowerment on {domains} ({settings}), median wall clock"
        " after compilation, at several policy sizes |π| (one hidden layer of the widths in"
        " the records); FLOPs counted from the network shapes; the last column against a"
        f" dense float32 matrix multiply measured in the same run ({matmul} GFLOP/s)."
        f" Machine: {machine}, jax {jax}."
        f" Records: `{source}`.",
        "",
        "| posterior | \\|π\\| | ms/update | rollouts/s | GFLOP/update | GFLOP/s | of matmul |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        lines.append(
            f"| {r.posterior} | {r.num_params} | {r.ms_per_update:.1f} |"
            f" {r.rollouts_per_s:.2g} | {r.flops_per_update / 1e9:.2f} |"
            f" {r.flops_per_s / 1e9:.1f} | {r.flops_per_s / r.matmul_flops_per_s:.0%} |"
        )
    return "\n".join(lines) + "\n"


def render_runs(records: list[Record], source: str) -> str:
    """Markdown: the latest checkpoint of each run of `records`, one row each, methods in the
    paper's order, then seeds."""
    runs = [r for rs in group(records).values() for r in rs]
    lines = [
        "Held-out Ĩ(Z; S_n) in nats, mean ± stderr over the evaluation's repeats"
        f" ({COLLAPSED}: collapsed). Records: `{source}`. Machine: {machines(runs)}.",
        "",
        "| environment | method | seed | updates | training (s) | held-out Ĩ |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for r in runs:
        wall = "–" if r.train_wall_s is None else f"{r.train_wall_s:.0f}"
        stderr = "" if r.mi_stderr is None else f" ± {r.mi_stderr:.2f}"
        lines.append(
            f"| {r.domain} | {NAMES.get(r.method, r.method)} | {r.seed} | {r.updates} | {wall}"
            f" | {value(r)}{stderr} |"
        )
    return "\n".join(lines) + "\n"


def _read(name: str) -> list[Record]:
    return read(RECORDS / f"{name}.jsonl")


BLOCKS: dict[str, Callable[[], str]] = {
    "curves": lambda: render_curves(_read("curves"), f"{SHOWN}/curves.jsonl"),
    "equal-compute": lambda: render_equal_compute(_read("curves"), _read("equal_compute")),
    "budgets": lambda: render_budgets(_read("quick"), _read("converged"), _read("curves")),
    "pipelines": lambda: render_pipelines(_read("quick"), _read("curves")),
    "update-cost": lambda: render_update_cost(
        bench_records.read(RECORDS / "bench" / "throughput.jsonl"),
        f"{SHOWN}/bench/throughput.jsonl",
    ),
    **{
        f"versus:{m}": (lambda m=m: render_versus({b: _read(b) for b in ("quick", "converged")}, m))
        for m in ("vic", "gcrl", "rig", EQ7)
    },
    "runs:drift_arena": lambda: render_runs(_read("drift_arena"), f"{SHOWN}/drift_arena.jsonl"),
}
"""The blocks docs may embed besides Table 1's: `curves`, `equal-compute`, `budgets`,
`pipelines`, `update-cost`, `versus:M` for M in vic, gcrl, rig and the eq. 7 ablation, and
`runs:drift_arena` (the methods compared on examples/drift_arena.yaml)."""
