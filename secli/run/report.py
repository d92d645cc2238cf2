"""`secli report`: the paper's Table 1 from evaluated run directories.

`collect` reads each run's config.yaml and the latest-update record of its eval.jsonl (written by
`secli eval`; a run whose record is unusable is left out with a warning), `aggregate` groups the
runs by (domain, method): every seed's value, the interquartile mean of the runs that did not
collapse with its stratified-bootstrap interval (`secli.results.stats`; a collapsed run is
listed, never averaged in), and `notes` adds the probability of improvement of Skillset
Empowerment over VIC and of eq. 16 over eq. 7.
`to_table` / `to_markdown` / `to_records` render the groups.  Nothing here imports JAX.
"""

from __future__ import annotations

import dataclasses
import math
import reprlib
import statistics
import sys
from collections import Counter, defaultdict
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import yaml
from rich.table import Table
from rich.text import Text

from secli.config import METHODS as CONFIG_METHODS
from secli.errors import UserError
from secli.results import stats
from secli.results.jsonl import numbered_records
from secli.results.paper import DOMAINS, OURS, PAPER
from secli.results.records import EQ7, method_of

METHODS = (OURS, EQ7, *(m for m in CONFIG_METHODS if m != OURS))
"""Row and column order (the method table's, the eq. 7 ablation after Skillset Empowerment);
other domains and methods follow, sorted."""

HEADER = (
    "Held-out skillset size Ĩ(Z; S_n) in nats (`secli eval`, latest update of each run):"
    " interquartile mean over runs [95 % stratified-bootstrap interval] (runs; every run's value,"
    " ✗ = collapsed to the no-information value, left out of the estimate), paper Table 1 figure"
    " in brackets."
)


@dataclasses.dataclass(frozen=True)
class RunResult:
    """One run directory's latest evaluation."""

    run_dir: Path
    domain: str
    method: str
    seed: int
    update: int
    mi_nats: float
    no_information_nats: float


@dataclasses.dataclass(frozen=True)
class Group:
    """The runs of one (domain, method): every run's Ĩ (by seed) and, over the runs that did
    not collapse, the interquartile mean with its 95 % bootstrap interval (None if all did)."""

    domain: str
    method: str
    iqm: float | None
    ci_low: float | None
    ci_high: float | None
    values: list[float]  # Ĩ of each run, in seed order
    value_seeds: list[int]  # the seed of each value
    collapsed_seeds: list[int]  # seeds of the runs that read at the no-information value
    seeds: int  # distinct seeds
    runs: int
    updates: float  # mean over runs
    paper_mean: float | None
    paper_std: float | None
    no_information_nats: float  # mean over runs (the same for runs of one skill_dim)
    run_dirs: list[str]
    shared_seeds: list[int]  # seeds used by more than one run


def _warn(line: str) -> None:
    """`collect`'s default warning: the line on stderr."""
    print(line, file=sys.stderr)


def run_dirs(paths: Iterable[Path]) -> list[Path]:
    """The run directories among `paths`: a path with a config.yaml, or else the subdirectories
    of it, or of its subdirectories, that have one (`checkpoints/` or `checkpoints/<name>/` of
    the default layout `checkpoints/<name>/seed-<S>/`); duplicates dropped."""
    found: dict[Path, Path] = {}
    for path in paths:
        dirs = [path] if (path / "config.yaml").is_file() else []
        if not dirs and path.is_dir():
            dirs = sorted(p.parent for p in path.glob("*/config.yaml"))
            nested = path.glob("*/*/config.yaml")
            dirs += sorted(p.parent for p in nested if p.parent.parent not in dirs)
        if not dirs:
            raise UserError(
                f"{path}: not a run directory (no config.yaml in it or its subdirectories);"
                " give run directories made by `secli train`, or a folder of them"
            )
        for d in dirs:
            found.setdefault(d.resolve(), d)
    return list(found.values())


def collect(paths: Iterable[Path], warn: Callable[[str], None] = _warn) -> list[RunResult]:
    """The latest evaluation (last-written record of the highest update) of each run directory.

    A run whose latest evaluation is unusable (its `EVAL_KEYS` not finite numbers, e.g. an
    eval.jsonl edited by hand) is left out with one `warn` line naming the file and line, so the
    other runs are still reported; a `UserError` if that leaves none.
    """
    dirs = run_dirs(paths)
    results = [r for r in (_read_run(d, warn) for d in dirs) if r is not None]
    if dirs and not results:
        raise UserError(
            "no run left to report: the latest evaluation of every run is unusable (see the"
            " warnings); evaluate them again with `secli eval RUN_DIR`"
        )
    return results


def _read_run(run_dir: Path, warn: Callable[[str], None]) -> RunResult | None:
    path = run_dir / "config.yaml"
    try:
        cfg = yaml.safe_load(path.read_text(encoding="utf-8"))
        seed, domain, method = cfg["seed"], cfg["env"]["id"], cfg["method"]["id"]
    except (yaml.YAMLError, TypeError, KeyError) as e:
        msg = f"{path}: not a secli run config (needs seed, env.id, method.id): {e!r}"
        raise UserError(msg) from None
    method = method_of(cfg["method"])
    evals = run_dir / "eval.jsonl"
    records = _eval_records(evals)
    if not records:
        raise UserError(f"{run_dir}: no evaluation in eval.jsonl; run `secli eval {run_dir}` first")
    line, latest = max(records, key=lambda r: (r[1]["update"], r[0]))
    for key in sorted(EVAL_KEYS):
        value = latest[key]
        if not _finite_number(value):
            warn(
                f"secli: warning: {evals}:{line}: {key} is {type(value).__name__}"
                f" {reprlib.repr(value)}, not a finite number; {run_dir} is left out of the report"
                f" (evaluate it again: secli eval {run_dir})"
            )
            return None
    return RunResult(
        run_dir=run_dir,
        domain=domain,
        method=method,
        seed=seed,
        update=latest["update"],
        mi_nats=float(latest["mi_nats"]),
        no_information_nats=float(latest["no_information_nats"]),
    )


EVAL_KEYS = {"mi_nats", "no_information_nats"}


def aggregate(results: Iterable[RunResult]) -> list[Group]:
    """One `Group` per (domain, method), in table order."""
    grouped: dict[tuple[str, str], list[RunResult]] = defaultdict(list)
    for r in results:
        grouped[r.domain, r.method].append(r)
    groups = []
    for (domain, method), runs in grouped.items():
        runs = sorted(runs, key=lambda r: r.seed)
        down = [r for r in runs if stats.collapsed(r.mi_nats, r.no_information_nats)]
        fine = [r.mi_nats for r in runs if r not in down]
        ci = stats.bootstrap_ci([fine], stats.iqm) if fine else None
        seeds = Counter(r.seed for r in runs)
        paper_mean, paper_std = PAPER.get((domain, method), (None, None))
        groups.append(
            Group(
                domain=domain,
                method=method,
                iqm=ci and ci.point,
                ci_low=ci and ci.lo,
                ci_high=ci and ci.hi,
                values=[r.mi_nats for r in runs],
                value_seeds=[r.seed for r in runs],
                collapsed_seeds=[r.seed for r in down],
                seeds=len(seeds),
                runs=len(runs),
                updates=statistics.fmean(r.update for r in runs),
                paper_mean=paper_mean,
                paper_std=paper_std,
                no_information_nats=statistics.fmean(r.no_information_nats for r in runs),
                run_dirs=[str(r.run_dir) for r in runs],
                shared_seeds=sorted(s for s, n in seeds.items() if n > 1),
            )
        )
    return sorted(groups, key=lambda g: (_order(g.domain, DOMAINS), _order(g.method, METHODS)))


def _order(name: str, known: tuple[str, ...]) -> tuple[int, str]:
    return (known.index(name), "") if name in known else (len(known), name)


def _grid(groups: list[Group], sep: str = " ") -> tuple[list[str], list[list[str]]]:
    """Header (domain, one column per method) and rows (one per domain) of cell texts; `sep`
    goes before the paper figure."""
    methods = sorted({g.method for g in groups}, key=lambda m: _order(m, METHODS))
    cells = {(g.domain, g.method): _cell(g, sep) for g in groups}
    domains = list(dict.fromkeys(g.domain for g in groups))
    rows = [[d, *(cells.get((d, m), "–") for m in methods)] for d in domains]
    return ["domain", *methods], rows


def _cell(g: Group, sep: str) -> str:
    estimate = "–" if g.iqm is None else f"{g.iqm:.2f}"
    if g.iqm is not None and g.runs - len(g.collapsed_seeds) > 1:  # one run has no interval
        estimate += f" [{g.ci_low:.2f}, {g.ci_high:.2f}]"
    if g.collapsed_seeds:
        estimate += f" + {len(g.collapsed_seeds)} collapsed"
    marks = [
        f"{v:.2f}{'✗' if s in g.collapsed_seeds else ''}"
        for v, s in zip(g.values, g.value_seeds, strict=True)
    ]
    text = f"{estimate} ({g.runs}; {', '.join(marks)})"
    return text if g.paper_mean is None else f"{text}{sep}[{g.paper_mean:.1f} ± {g.paper_std:.1f}]"


def notes(groups: list[Group]) -> list[str]:
    """Per domain: the no-information reading, the mean updates and the probability of
    improvement P(X > Y) for the paper's comparisons; then shared-seed warnings."""
    lines = []
    for domain in dict.fromkeys(g.domain for g in groups):
        here = {g.method: g for g in groups if g.domain == domain}
        no_info = " / ".join(dict.fromkeys(f"{g.no_information_nats:.2f}" for g in here.values()))
        updates = ", ".join(f"{g.method} {g.updates:g}" for g in here.values())
        lines.append(f"{domain}: no information {no_info} nats; updates: {updates}")
        for a, b in ((OURS, "vic"), (OURS, EQ7)):
            if a in here and b in here:
                ci = stats.improvement([(here[a].values, here[b].values)])
                lines.append(
                    f"{domain}: P({a} > {b}) = {ci.point:.2f} [{ci.lo:.2f}, {ci.hi:.2f}]"
                    f" ({here[a].runs} vs {here[b].runs} runs)"
                )
    lines += [
        f"warning: {g.domain} / {g.method}: runs share seed"
        f" {', '.join(map(str, g.shared_seeds))}: {', '.join(g.run_dirs)}"
        for g in groups
        if g.shared_seeds
    ]
    return lines


def to_table(groups: list[Group]) -> Table:
    """The terminal table (rich): the paper figure on a second line of each cell."""
    header, rows = _grid(groups, sep="\n")
    table = Table(title=HEADER, title_justify="left")
    for i, name in enumerate(header):
        table.add_column(name, no_wrap=i == 0, overflow="fold")
    for row in rows:
        table.add_row(*map(Text, row))  # Text: no markup, "[5.1 ± 0.3]" is literal
    return table


def to_markdown(groups: list[Group]) -> str:
    """A GitHub markdown table with the header line and the notes as a list."""
    header, rows = _grid(groups)
    lines = [HEADER, "", "| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join([*lines, "", *(f"- {n}" for n in notes(groups))]) + "\n"


def to_records(groups: list[Group]) -> list[dict[str, Any]]:
    """The groups as JSON-ready dicts (the fields of `Group`)."""
    return [dataclasses.asdict(g) for g in groups]


def _finite_number(value: Any) -> bool:
    """Whether `value` is an int or float (a bool is neither) other than nan and ±inf."""
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _eval_records(path: Path) -> list[tuple[int, dict[str, Any]]]:
    """(line number, record) of the evaluation records of an eval.jsonl that carry every key of
    `EVAL_KEYS`."""
    return [(i, r) for i, r in numbered_records(path) if r.keys() >= EVAL_KEYS]
