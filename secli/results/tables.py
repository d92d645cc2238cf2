"""Table 1 rendered from benchmark records, and the docs blocks that embed it.

`render_table1` turns the records of one budget into markdown: per (domain, method) the
interquartile mean over seeds with its stratified-bootstrap interval, every seed's value, the
updates, the paper's figure, and (for `secli reproduce`) the shipped reference beside the
user's; then the probability of improvement for the paper's comparisons.  A collapsed run is
marked and left out of the estimate, never averaged in.

Docs embed rendered blocks between `<!-- secli:table NAME -->` and `<!-- /secli:table -->`
(NAME in `BLOCKS`); `python -m secli.results.tables --write` rewrites every block of README.md and
docs/**/*.md (and benchmarks/results/table1.md), `--check` exits 1 if one differs.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

from secli.results import curve_tables, downstream_tables, sim_tables, stats
from secli.results.budgets import BUDGETS
from secli.results.cells import (
    COLLAPSED,
    ceiling,
    estimate,
    group,
    machines,
    paper,
    per_seed,
    updates,
)
from secli.results.paper import OURS
from secli.results.records import EQ7, Record, read

ROOT = Path(__file__).parents[2]
SHIPPED = ROOT / "benchmarks" / "results" / "records"
TABLE1_MD = ROOT / "benchmarks" / "results" / "table1.md"
COMPARISONS = ((OURS, "vic", "Skillset Empowerment > VIC"), (OURS, EQ7, "eq. 16 > eq. 7"))
START = re.compile(r"<!-- secli:table (?P<name>[\w:.-]+) -->")
END = "<!-- /secli:table -->"


def render_table1(
    records: list[Record],
    budget: str,
    reference: list[Record] | None = None,
    source: str = "",
    improvement: bool = True,
) -> str:
    """Markdown for `budget`'s records (see the module docstring); `reference` adds a column of
    the shipped figures; `source` names where the records are; `improvement` appends the
    probability-of-improvement table (`render_improvement`)."""
    records = [r for r in records if r.budget == budget]
    b = BUDGETS[budget]
    cells = group(records)
    refs = group(r for r in reference or [] if r.budget == budget)
    seeds = sorted({r.seed for r in records})
    lines = [
        f"**Budget `{budget}`**: {b.title}. Held-out Ĩ(Z; S_n) in nats (`secli eval`, latest"
        " checkpoint of each run): interquartile mean over seeds [95 % stratified-bootstrap"
        " interval], every seed's value, and the paper's Table 1 figure (mean ± std over 5"
        f" seeds). {COLLAPSED} marks a run that collapsed to the no-information value; it is"
        " shown, not averaged. Ceiling: the most any skillset of the domain's n steps can reach"
        " (= exact, ≤ an upper bound; docs/ceilings.md) and the IQM's share of it. Seeds:"
        f" {', '.join(map(str, seeds)) or 'none'}. Machine:"
        f" {machines(records)}.{f' Records: `{source}`.' if source else ''}",
        "",
    ]
    ref_head = " shipped |" if reference is not None else ""
    lines += [
        f"| domain | method | Ĩ, IQM [95 % CI] | per seed | updates | ceiling |{ref_head} paper |",
        "|" + " --- |" * (7 + (reference is not None)),
    ]
    for (domain, method), runs in cells.items():
        ref = ""
        if reference is not None:
            shipped = refs.get((domain, method))
            ref = f" {estimate(shipped)} ({len(shipped)}) |" if shipped else " – |"
        lines.append(
            f"| {domain} | {method} | {estimate(runs)} | {per_seed(runs)} |"
            f" {updates(runs)} | {ceiling(domain, runs)} |{ref} {paper(domain, method)} |"
        )
    lines += ["", *(improvement_lines(cells) if improvement else []), *_notes(cells)]
    return "\n".join(lines) + "\n"


def render_improvement(records: list[Record], budget: str) -> str:
    """Markdown of the probability-of-improvement table alone, for `budget`'s records."""
    lines = improvement_lines(group(r for r in records if r.budget == budget))
    return "\n".join([f"Budget `{budget}` ({BUDGETS[budget].title}).", "", *lines])


def improvement_lines(cells: dict[tuple[str, str], list[Record]]) -> list[str]:
    """The probability-of-improvement table of the paper's comparisons, per domain and over the
    domains where both methods ran (empty if no domain has both)."""
    rows = []
    domains = list(dict.fromkeys(d for d, _ in cells))
    for a, b, label in COMPARISONS:
        pairs = [
            (d, [r.mi_nats for r in cells[d, a]], [r.mi_nats for r in cells[d, b]])
            for d in domains
            if (d, a) in cells and (d, b) in cells
        ]
        for d, x, y in pairs:
            rows.append(f"| {label} | {d} | {_interval(stats.improvement([(x, y)]))} |")
        if len(pairs) > 1:
            both = stats.improvement([(x, y) for _, x, y in pairs])
            rows.append(f"| {label} | all {len(pairs)} | {_interval(both)} |")
    if not rows:
        return []
    head = [
        "Probability of improvement P(X > Y) that a run of the first method reads higher than"
        " a run of the second, with its 95 % stratified-bootstrap interval (0.5: no difference;"
        " collapsed runs included):",
        "",
        "| comparison | domain | P(X > Y) [95 % CI] |",
        "| --- | --- | --- |",
    ]
    return [*head, *rows, ""]


def _interval(ci: stats.Interval) -> str:
    return f"{ci.point:.2f} [{ci.lo:.2f}, {ci.hi:.2f}]"


def _notes(cells: dict[tuple[str, str], list[Record]]) -> list[str]:
    lines = []
    for domain in dict.fromkeys(d for d, _ in cells):
        here = [r for (d, _), runs in cells.items() if d == domain for r in runs]
        no_info = {r.no_information_nats for r in here}
        lines.append(
            f"- {domain}: no information {' / '.join(f'{v:.2f}' for v in sorted(no_info))} nats"
        )
    return lines


def shipped(budget: str) -> list[Record]:
    """The shipped records of `budget` (benchmarks/results/records/<budget>.jsonl)."""
    return read(SHIPPED / f"{budget}.jsonl")


def _block(budget: str, improvement: bool = True) -> str:
    source = f"benchmarks/results/records/{budget}.jsonl"  # as a reader of the repo sees it
    return render_table1(shipped(budget), budget, source=source, improvement=improvement)


SHIPPED_BUDGETS = ("quick", "converged", "ant_cpu")
BLOCKS = {
    **{f"table1:{b}": (lambda b=b: _block(b)) for b in SHIPPED_BUDGETS},
    **{f"table1-only:{b}": (lambda b=b: _block(b, improvement=False)) for b in SHIPPED_BUDGETS},
    **{
        f"improvement:{b}": (lambda b=b: render_improvement(shipped(b), b)) for b in SHIPPED_BUDGETS
    },
    **curve_tables.BLOCKS,
    **downstream_tables.BLOCKS,
    **sim_tables.BLOCKS,
}
"""The blocks docs may embed, per shipped budget B (`quick`: Table 1 at 5000 updates / equal
wall clock on QR; `converged`): `table1:B` (the table, the probability of improvement, the
no-information values), `table1-only:B` (without the probability of improvement) and
`improvement:B` (the probability of improvement alone); and `curve_tables.BLOCKS`."""


def rewrite(text: str, where: str = "text") -> str:
    """`text` with every marked block replaced by its rendering; a `ValueError` naming `where`
    for an unknown NAME or a block without its end marker."""
    out, pos = [], 0
    for m in START.finditer(text):
        if m.start() < pos:
            continue
        if m["name"] not in BLOCKS:
            raise ValueError(f"{where}: unknown table {m['name']!r}; known: {', '.join(BLOCKS)}")
        end = text.find(END, m.end())
        if end < 0:
            raise ValueError(f"{where}: table {m['name']!r} has no {END!r} after it")
        out += [text[pos : m.end()], "\n", BLOCKS[m["name"]](), END]
        pos = end + len(END)
    return "".join(out) + text[pos:]


def doc_files(root: Path = ROOT) -> list[Path]:
    """README.md and docs/**/*.md."""
    return [p for p in [root / "README.md", *sorted((root / "docs").rglob("*.md"))] if p.is_file()]


def table1_md() -> str:
    """benchmarks/results/table1.md: every shipped budget's table."""
    parts = [f"## Table 1, budget `{b}`\n\n{_block(b)}" for b in SHIPPED_BUDGETS]
    head = "<!-- rendered by `python -m secli.results.tables --write`; do not edit -->\n\n"
    return head + "\n".join(parts)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m secli.results.tables",
        description="Render the results tables from benchmarks/results/records/ into the docs.",
    )
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument("--write", action="store_true", help="rewrite every marked block")
    mode.add_argument("--check", action="store_true", help="exit 1 if a block is out of date")
    args = ap.parse_args(argv)
    stale = []
    targets = {p: rewrite(p.read_text(encoding="utf-8"), str(p)) for p in doc_files()}
    targets[TABLE1_MD] = table1_md()
    for path, new in targets.items():
        old = path.read_text(encoding="utf-8") if path.is_file() else None
        if old != new:
            stale.append(path)
            if args.write:
                path.write_text(new, encoding="utf-8")
    verb = "rewrote" if args.write else "out of date"
    for path in stale:
        print(f"{verb}: {path.relative_to(ROOT)}")
    return 1 if stale and args.check else 0


if __name__ == "__main__":
    sys.exit(main())
