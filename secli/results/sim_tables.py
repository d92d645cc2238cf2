"""Docs tables of simulator throughput, rendered from simulator records.

The records are `benchmarks/results/records/bench/simulators.jsonl`
(`secli.results.sim_records`).  Block (`secli.results.tables` embeds it between
`<!-- secli:table NAME -->` markers):

    simulators:ant  the latest probe run on Ant: per batch size and setting, environment steps
                    per second, the ratio to Brax's spring backend in the same run, the
                    compile time and what the setting simulates; then the run's machine and
                    command
"""

from __future__ import annotations

from pathlib import Path

from secli.results.sim_records import SimRecord, read

ROOT = Path(__file__).parents[2]
RECORDS = ROOT / "benchmarks" / "results" / "records" / "bench" / "simulators.jsonl"
BASELINE = "brax:spring"  # the shipped default backend, which the ratios compare against
COMMAND = "python benchmarks/probes/ant_speed.py --out FILE"  # what makes the records


def render(domain: str, records: list[SimRecord] | None = None) -> str:
    """The latest probe run's table for `domain` (see the module docstring)."""
    mine = [r for r in (read(RECORDS) if records is None else records) if r.domain == domain]
    if not mine:
        return f"No simulator records of {domain} yet (`{COMMAND}`).\n"
    latest = max(r.probe_run for r in mine)
    run = [r for r in mine if r.probe_run == latest]
    lines = [
        "| batch | simulator | steps/s | × " + BASELINE + " | compile (s) | dynamics |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for batch in sorted({r.batch for r in run}):
        rows = [r for r in run if r.batch == batch]
        base = next((r.steps_per_s for r in rows if r.simulator == BASELINE), None)
        for r in sorted(rows, key=lambda r: -r.steps_per_s):
            ratio = f"{r.steps_per_s / base:.2f}" if base else "–"
            lines.append(
                f"| {batch} | `{r.simulator}` | {r.steps_per_s:,.0f} | {ratio} |"
                f" {r.compile_s:.1f} | {r.same_dynamics} |"
            )
    p, batches = run[0].provenance, ", ".join(str(b) for b in sorted({r.batch for r in run}))
    lines += [
        "",
        f"Each row: {run[0].steps} steps of {batches} ants, best of {run[0].repeats};"
        f" one run ({latest}) on {p.get('machine')},"
        f" jax {p.get('jax')}, secli {p.get('git_commit')}: `{run[0].command}`.",
    ]
    return "\n".join(lines) + "\n"


BLOCKS = {"simulators:ant": lambda: render("ant")}
