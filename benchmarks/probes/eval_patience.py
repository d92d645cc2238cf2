"""How the evaluation posterior's early stopping moves the held-out Ĩ of kept checkpoints.

    python benchmarks/probes/eval_patience.py RUN_DIR [--steps 50000 100000] [--patience 8 24] \
        [--out FILE.jsonl]

For each checkpoint (default: every kept one) and each patience (validation checks of 250 steps
without improvement before the fresh posterior stops; the shipped protocol uses 8), the run's
evaluation protocol with `secli eval`'s key, so every setting sees the same samples and splits
and only the stopping rule differs (patience 8 reproduces `secli eval RUN --step N`).  Prints,
and with `--out` appends, one benchmark record (`secli.results.records.Record`, budget
`eval_patience`, the patience and the evaluation's seconds in its `eval`) per (checkpoint,
patience).  Used in docs/decisions.md ("Evaluation").
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import jax

from secli.core.evaluate import NO_INFORMATION_PER_DIM, evaluate
from secli.results import records
from secli.run.checkpoint import Checkpoints
from secli.run.evaluate import eval_settings
from secli.run.reproduce import record_of
from secli.run.run_dir import CHECKPOINTS, CONFIG, load_skillset


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("run_dir")
    ap.add_argument("--steps", type=int, nargs="+", help="checkpoints (default: every kept one)")
    ap.add_argument("--patience", type=int, nargs="+", default=[8, 24])
    ap.add_argument("--repeats", type=int, help="default: the run's eval.repeats")
    ap.add_argument("--out", type=Path, help="append one record per (checkpoint, patience) here")
    args = ap.parse_args()
    with Checkpoints(Path(args.run_dir) / CHECKPOINTS) as ckpt:
        kept = ckpt.steps()
    key = jax.random.split(jax.random.PRNGKey(0))[0]  # secli eval --seed 0
    for step in args.steps or kept:
        sk = load_skillset(args.run_dir, step)
        hp, env = sk.cfg.method, sk.compiled.env
        base = eval_settings(sk.cfg, env, sk.cfg.eval.samples, args.repeats or sk.cfg.eval.repeats)
        for patience in args.patience:
            t0 = time.perf_counter()
            r = evaluate(key, sk.skillset, base._replace(patience=patience))
            result = {
                "update": sk.update,
                "samples": base.samples,
                "repeats": len(r.per_repeat),
                "seed": 0,
                "mi_nats": r.mi_nats,
                "mi_stderr": r.mi_stderr,
                "per_repeat": list(r.per_repeat),
                "no_information_nats": NO_INFORMATION_PER_DIM * hp.skill_dim,
            }
            sets = [f"eval.patience={patience}"]
            record = record_of(Path(args.run_dir), "eval_patience", CONFIG, sets, result)
            protocol = {**record.eval, "patience": patience, "eval_s": time.perf_counter() - t0}
            record = dataclasses.replace(record, eval=protocol)
            print(record.to_json(), flush=True)
            if args.out:
                records.append(args.out, record)


if __name__ == "__main__":
    main()
