"""How the evaluation posterior's early stopping moves the held-out Ĩ of kept checkpoints.

    python benchmarks/probes/eval_patience.py RUN_DIR [--steps 50000 100000] [--patience 8 24] \
        [--out FILE.jsonl]

For each checkpoint (default: every kept one) and each patience (validation checks of 250 steps
without improvement before the fresh posterior stops; the shipped protocol uses 8), the run's
evaluation protocol with `secli eval`'s key, so every setting sees the same samples and splits
and only the stopping rule differs (patience 8 reproduces `secli eval RUN --step N`).  One JSON
line per (checkpoint, patience).  Used in docs/decisions.md ("Evaluation").
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import jax

from secli.core.evaluate import evaluate
from secli.run.checkpoint import Checkpoints
from secli.run.evaluate import eval_settings
from secli.run.run_dir import CHECKPOINTS, load_skillset


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("run_dir")
    ap.add_argument("--steps", type=int, nargs="+", help="checkpoints (default: every kept one)")
    ap.add_argument("--patience", type=int, nargs="+", default=[8, 24])
    ap.add_argument("--repeats", type=int, help="default: the run's eval.repeats")
    ap.add_argument("--out", help="append one JSON line per (checkpoint, patience) here")
    args = ap.parse_args()
    with Checkpoints(Path(args.run_dir) / CHECKPOINTS) as ckpt:
        kept = ckpt.steps()
    key = jax.random.split(jax.random.PRNGKey(0))[0]  # secli eval --seed 0
    for step in args.steps or kept:
        sk = load_skillset(args.run_dir, step)
        env = sk.compiled.env
        base = eval_settings(sk.cfg, env, sk.cfg.eval.samples, args.repeats or sk.cfg.eval.repeats)
        for patience in args.patience:
            t0 = time.perf_counter()
            r = evaluate(key, sk.skillset, base._replace(patience=patience))
            line = {
                "run": str(args.run_dir),
                "update": sk.update,
                "patience": patience,
                "mi_nats": round(r.mi_nats, 4),
                "mi_stderr": round(r.mi_stderr, 4),
                "per_repeat": [round(v, 4) for v in r.per_repeat],
                "samples": base.samples,
                "eval_s": round(time.perf_counter() - t0, 1),
            }
            print(json.dumps(line), flush=True)
            if args.out:
                with open(args.out, "a") as f:
                    f.write(json.dumps(line) + "\n")


if __name__ == "__main__":
    main()
