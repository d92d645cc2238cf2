"""Turn a `train_eval.py` JSON-lines file into a markdown table beside it (same name, .md).

python benchmarks/summarize.py benchmarks/results/four_rooms_nav.jsonl
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


def main() -> None:
    path = Path(sys.argv[1])
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    machines = sorted({r["machine"] for r in rows})
    lines = [
        f"Machine: {', '.join(machines)}; jax {rows[0]['jax']}. Training minutes exclude the",
        "evaluations at the marks; MI is the held-out Ĩ (nats, mean ± s.e. over repeats).",
        "",
        "| run | env | method | posterior | seed | train min | updates | MI (nats) | φ"
        " | ms/update |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        ms = "" if r["ms_per_update"] is None else f"{r['ms_per_update']:.1f}"
        lines.append(
            f"| {r['label']} | {r['env']} | {r.get('method', 'skillset_empowerment')} |"
            f" {r['posterior'] or ''} | {r['seed']} | "
            f"{r['train_minutes']:.1f} | {r['update']} | {r['mi_nats']:.2f} ± "
            f"{r['mi_stderr']:.2f} | {r['phi']:.2f} | {ms} |"
        )
    out = path.with_suffix(".md")
    out.write_text("\n".join(lines) + "\n")
    print(out.read_text())


if __name__ == "__main__":
    main()
