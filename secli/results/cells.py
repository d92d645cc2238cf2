"""One table cell from benchmark records: a run's latest checkpoint, a cell's estimate over
seeds, every seed's value with collapsed runs marked, the paper's figure.

Shared by the Table 1 renderer (`tables`) and the other results tables (`curve_tables`).  A
run that collapsed to the no-information value (`stats.collapsed`) is marked `COLLAPSED` and
left out of every estimate, never averaged in.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable

from secli.results import stats
from secli.results.budgets import METHODS
from secli.results.paper import CEILINGS, DOMAINS, PAPER
from secli.results.records import Record

COLLAPSED = "✗"


def latest(records: Iterable[Record]) -> list[Record]:
    """One record per run (budget, domain, method, seed, run_dir): the highest update's, the
    last written on a tie."""
    best: dict[tuple, Record] = {}
    for r in records:
        key = (r.budget, r.domain, r.method, r.seed, r.run_dir)
        if key not in best or r.updates >= best[key].updates:
            best[key] = r
    return list(best.values())


def order(name: str, known: tuple[str, ...]) -> tuple[int, str]:
    """Sort key: `known`'s order first, then unknown names alphabetically."""
    return (known.index(name), "") if name in known else (len(known), name)


def group(records: Iterable[Record]) -> dict[tuple[str, str], list[Record]]:
    """The latest record of each run, grouped by (domain, method) in the paper's order, each
    group's runs by seed."""
    cells: dict[tuple[str, str], list[Record]] = defaultdict(list)
    for r in sorted(latest(records), key=lambda r: r.seed):
        cells[r.domain, r.method].append(r)
    return dict(
        sorted(cells.items(), key=lambda kv: (order(kv[0][0], DOMAINS), order(kv[0][1], METHODS)))
    )


def is_collapsed(r: Record) -> bool:
    return stats.collapsed(r.mi_nats, r.no_information_nats)


def value(r: Record) -> str:
    """`r`'s Ĩ to two decimals, `COLLAPSED` appended if it collapsed."""
    return f"{r.mi_nats:.2f}{COLLAPSED if is_collapsed(r) else ''}"


def fine(runs: list[Record]) -> list[float]:
    """The Ĩ of the runs that did not collapse."""
    return [r.mi_nats for r in runs if not is_collapsed(r)]


def estimate(runs: list[Record]) -> str:
    """`IQM [lo, hi]` over the runs that did not collapse, `+ k collapsed` if any did."""
    kept = fine(runs)
    down = len(runs) - len(kept)
    text = "–"
    if len(kept) > 1:
        ci = stats.bootstrap_ci([kept], stats.iqm)
        text = f"{ci.point:.2f} [{ci.lo:.2f}, {ci.hi:.2f}]"
    elif kept:
        text = f"{kept[0]:.2f}"
    return text + (f" + {down} collapsed" if down else "")


def per_seed(runs: list[Record]) -> str:
    """Every run's value, in the given order, comma-separated."""
    return ", ".join(value(r) for r in runs)


def updates(runs: list[Record]) -> str:
    """The runs' update count, or its range."""
    values = sorted({r.updates for r in runs})
    return f"{values[0]}" if len(values) == 1 else f"{values[0]}–{values[-1]}"


def ceiling(domain: str, runs: list[Record]) -> str:
    """The domain's ceiling in nats (`paper.CEILINGS`; `=` where exact, `≤` a bound) and the
    cell's IQM over the runs that did not collapse as a share of it, or `–`."""
    if domain not in CEILINGS:
        return "–"
    nats, kind = CEILINGS[domain]
    kept = fine(runs)
    share = f": {100 * stats.iqm(kept) / nats:.0f} %" if kept else ""
    return f"{'=' if kind == 'exact' else '≤'} {nats:.2f}{share}"


def paper(domain: str, method: str) -> str:
    """The paper's Table 1 figure `mean ± std`, or `–`."""
    figure = PAPER.get((domain, method))
    return "–" if figure is None else f"{figure[0]:.1f} ± {figure[1]:.1f}"


def machines(records: Iterable[Record]) -> str:
    """The distinct machines of `records` (`not recorded` for a record without one)."""
    return "; ".join(sorted({r.provenance.get("machine") or "not recorded" for r in records}))
