"""Where φ went and which way its critic pointed, by quarter of a `secli train` run.

    python benchmarks/probes/phi_slope.py RUN_DIR [RUN_DIR ...] [--parts 4]

For each part of each run's metrics.jsonl (log lines split into `--parts` equal parts): the
first and last logged φ, the mean of the φ critic's slope dĨ/dφ (nats per unit φ, the
`phi_slope` metric: what f_μ ascends; one update's value per log line, not an average) and the
share of log lines where it was positive.  A φ held at its bound by a slope that keeps pointing
outward is a bound that binds; one held by a slope that changes sign is at rest.  Used in
docs/decisions.md ("A bound that φ reaches binds").
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from secli.results.jsonl import read_records
from secli.run.run_dir import METRICS


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("run_dirs", type=Path, nargs="+")
    ap.add_argument("--parts", type=int, default=4)
    args = ap.parse_args()
    for run in args.run_dirs:
        rows = [r for r in read_records(run / METRICS) if "phi_slope" in r]
        print(f"{run.name}: {len(rows)} log lines")
        for part in np.array_split(np.arange(len(rows)), args.parts):
            if part.size == 0:
                continue
            first, last = rows[part[0]], rows[part[-1]]
            slope = np.array([rows[i]["phi_slope"] for i in part])
            print(
                f"  updates {first['update']:>7}-{last['update']:<7}"
                f" phi {first['phi']:+.3f} -> {last['phi']:+.3f}"
                f"  slope mean {slope.mean():+.3f}, positive {np.mean(slope > 0):.0%}"
            )


if __name__ == "__main__":
    main()
