"""Docs tables of the downstream and zero-shot reaching results, rendered from result records.

The records are `benchmarks/results/records/results/downstream.jsonl`
(`secli.results.result_records`).
Blocks (`secli.results.tables` embeds them between `<!-- secli:table NAME -->` markers):

    reach           per scored skillset: Ĩ, then the success rate within the goal's tolerance
                    (± binomial stderr) of each chooser, and the default chooser's distance
    reach:commands  the commands and machines behind the reach table
    downstream      per task: each agent's success rate (mean over PPO seeds, and per seed)
                    and return, at the record's primitive steps per agent
    downstream:commands  the commands and machines behind the downstream table
"""

from __future__ import annotations

from pathlib import Path

from secli.results.result_records import ResultRecord, read

ROOT = Path(__file__).parents[2]
RECORDS = ROOT / "benchmarks" / "results" / "records" / "results" / "downstream.jsonl"
AGENT_LABELS = {
    "trained": "hierarchical, trained skillset",
    "untrained": "hierarchical, untrained skillset (update 0)",
    "vic": "hierarchical, VIC skillset",
    "flat": "flat PPO (primitive actions)",
}
CHOOSERS = (
    ("training posterior", "success_rate_training_posterior", "success_stderr_training_posterior"),
    ("fresh posterior", "success_rate_fresh_posterior", "success_stderr_fresh_posterior"),
    ("random skills", "random_success_rate", "random_success_stderr"),
    ("oracle", "oracle_success_rate", "oracle_success_stderr"),
)


def _of(kind: str, records: list[ResultRecord] | None) -> list[ResultRecord]:
    records = read(RECORDS) if records is None else records
    return [r for r in records if r.kind == kind]


def _rate(result: dict, key: str, stderr: str) -> str:
    if result.get(key) is None:
        return "–"
    spread = "" if result.get(stderr) is None else f" ± {result[stderr]:.3f}"
    return f"{result[key]:.3f}{spread}"


def _mi(r: ResultRecord, known: dict | None = None) -> str:
    """Ĩ of the record's checkpoint: its own, else one another record of it has (`known`)."""
    mi = r.mi_nats if r.mi_nats is not None else (known or {}).get((r.run_dir, r.update))
    return "–" if mi is None else f"{mi:.2f}"


def render_reach(records: list[ResultRecord] | None = None) -> str:
    """The reach table: one row per record, by domain, method and update."""
    rows = sorted(_of("reach", records), key=lambda r: (r.domain, r.method, r.update, r.run_dir))
    head = ["domain", "method", "update", "Ĩ (nats)", *(c[0] for c in CHOOSERS), "mean distance"]
    lines = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    for r in rows:
        res = r.result
        cells = [r.domain, r.method, str(r.update), _mi(r)]
        cells += [_rate(res, key, err) for _, key, err in CHOOSERS]
        cells.append(f"{res['mean_distance']:.3f} ({res['default']})")
        lines.append("| " + " | ".join(cells) + " |")
    goals = sorted({r.result["goals"] for r in rows})
    lines.append("")
    lines.append(
        f"{', '.join(map(str, goals))} goals per row; success within the goal space's tolerance;"
        " mean distance of the default chooser (named), in the goal space's units."
    )
    return "\n".join(lines) + "\n"


def _commands(records: list[ResultRecord]) -> str:
    lines = ["```bash", *dict.fromkeys(r.command for r in records), "```", ""]
    machines = dict.fromkeys(
        f"{r.provenance['machine']}; {r.provenance['device']}; jax {r.provenance['jax']}"
        for r in records
    )
    lines += [f"Machine: {m}." for m in machines]
    return "\n".join(lines) + "\n"


def render_reach_commands(records: list[ResultRecord] | None = None) -> str:
    return _commands(_of("reach", records))


def render_downstream(records: list[ResultRecord] | None = None) -> str:
    """One table per record (by task, then primitive steps): rows per agent, in
    `AGENT_LABELS` order."""
    records = read(RECORDS) if records is None else records
    known_mi = {(r.run_dir, r.update): r.mi_nats for r in records if r.mi_nats is not None}
    parts = []
    hier = sorted(
        _of("hier_policy", records), key=lambda r: (r.result["task"], r.result["primitive_steps"])
    )
    for r in hier:
        res = r.result
        seeds = ", ".join(map(str, res["seeds"]))
        vic = ""
        if res.get("vic_run_dir"):
            mi = known_mi.get((res["vic_run_dir"], res["vic_update"]))
            vic = f", VIC skillset update {res['vic_update']}" + (
                f" (Ĩ {mi:.2f} nats)" if mi is not None else ""
            )
        parts.append(
            f"**`{res['task']}`** — {res['primitive_steps']:,} primitive steps per agent and seed,"
            f" {res['skills_per_episode']} skills of n = {res['skill_steps']} steps per episode;"
            f" skillset update {r.update} ({r.method}, Ĩ {_mi(r, known_mi)} nats){vic};"
            f" PPO seeds {seeds}:"
        )
        parts.append("")
        parts.append("| agent | success rate (mean) | per seed | mean return |")
        parts.append("| --- | --- | --- | --- |")
        for name in sorted(res["agents"], key=list(AGENT_LABELS).index):
            a = res["agents"][name]
            per = ", ".join(f"{s['success']:.3f}" for s in a["per_seed"])
            row = [AGENT_LABELS[name], f"{a['success']:.3f}", per, f"{a['return']:.3f}"]
            parts.append("| " + " | ".join(row) + " |")
        parts.append("")
    return "\n".join(parts)


def render_downstream_commands(records: list[ResultRecord] | None = None) -> str:
    return _commands(_of("hier_policy", records))


BLOCKS = {
    "reach": render_reach,
    "reach:commands": render_reach_commands,
    "downstream": render_downstream,
    "downstream:commands": render_downstream_commands,
}
"""The blocks docs/reach.md and docs/downstream.md embed (name -> renderer of the shipped
records)."""
