"""Update throughput of Skillset Empowerment at several policy sizes |π|, against matmul speed.

(`secli bench` times any pipeline at size factors and device counts; this script keeps the
README's table: explicit widths and both posterior modes, with the same FLOP count.)

    python benchmarks/throughput.py --out benchmarks/results/throughput.json

For each policy hidden width (four_rooms_nav, B = 64 by default) it reports the compile time of
the jitted update, the median of `--repeats` timed updates after a warm-up, rollouts per second
((2|π| + 3)·B skills per update: the antithetic pairs, the greedy and the φ pair), the update's
matrix-multiply FLOP count from the network shapes (`update_flops`; XLA's `cost_analysis`
counts a loop body once, not once per iteration, so it undercounts the n-step rollout), and the
achieved FLOP/s as a fraction of this machine's dense float32 `jnp.dot` throughput measured in
the same run.  Run it alone: timings of
identical code on this 2-core machine vary 1.5-3x between runs, so compare ratios within a run.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import jax

from secli.algos.skillset_empowerment import SkillsetEmpowerment
from secli.config import load_pipeline
from secli.run.bench import matmul_flops_per_s, update_flops
from secli.run.machine import describe_machine


def time_update(pipeline: str, overrides: list[str], repeats: int) -> dict:
    cfg = load_pipeline(pipeline, overrides)
    env = cfg.env.make()
    algo = SkillsetEmpowerment(env, env.default_params, cfg.method)
    state = jax.jit(algo.init)(jax.random.PRNGKey(0))
    update = jax.jit(algo.update)
    t = time.perf_counter()
    compiled = update.lower(state, jax.random.PRNGKey(1)).compile()
    compile_s = time.perf_counter() - t
    flops = update_flops(algo)
    state, _ = compiled(state, jax.random.PRNGKey(1))
    jax.block_until_ready(state)
    times = []
    for i in range(repeats):
        t = time.perf_counter()
        state, _ = compiled(state, jax.random.PRNGKey(2 + i))
        jax.block_until_ready(state)
        times.append(time.perf_counter() - t)
    sec = statistics.median(times)
    skills = (2 * algo.num_params + 3) * cfg.method.batch
    return {
        "num_params": algo.num_params,
        "overrides": overrides,
        "compile_s": compile_s,
        "ms_per_update": 1000 * sec,
        "rollouts_per_s": skills / sec,
        "flops_per_update": flops,
        "flops_per_s": flops / sec,
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--pipeline", default="pipelines/four_rooms_nav_quick.yaml")
    ap.add_argument("--hidden", type=int, nargs="+", default=[28, 114, 428])
    ap.add_argument("--posterior", nargs="+", default=["candidate", "current"])
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    peak = matmul_flops_per_s()
    rows = []
    for mode in args.posterior:
        for h in args.hidden:
            sets = [f"method.policy_hidden=[{h}]", f"method.batch={args.batch}"]
            row = time_update(args.pipeline, [*sets, f"method.posterior={mode}"], args.repeats)
            row.update(posterior=mode, fraction_of_matmul=row["flops_per_s"] / peak)
            rows.append(row)
            print(json.dumps(row), flush=True)
    result = {
        "machine": describe_machine(),
        "devices": [str(d) for d in jax.devices()],
        "jax": jax.__version__,
        "matmul_flops_per_s": peak,
        "rows": rows,
    }
    with open(args.out, "w") as f:
        json.dump(result, f, indent=2)
    print(f"matmul {peak / 1e9:.1f} GFLOP/s")
    print("| posterior | |π| | ms/update | rollouts/s | GFLOP/update | GFLOP/s | of matmul |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        print(
            f"| {r['posterior']} | {r['num_params']} | {r['ms_per_update']:.1f} | "
            f"{r['rollouts_per_s']:.3g} | {r['flops_per_update'] / 1e9:.3f} | "
            f"{r['flops_per_s'] / 1e9:.1f} | {100 * r['fraction_of_matmul']:.0f} % |"
        )


if __name__ == "__main__":
    main()
