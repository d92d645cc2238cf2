"""`secli bench`: time one update of a pipeline at several policy sizes and device counts.

For each size factor k (every policy hidden width times k, so |π| grows about k-fold for one
hidden layer) and each device count D, it compiles the jitted update (compile time reported
apart), runs one warm-up and times the median of `repeats` updates.  For Skillset Empowerment
it also counts what the update evaluates: the candidates of the coordinates it draws
(`evaluated_coordinates`: all |π|, or `coordinates_per_update` of them), their rollouts
(`rollouts_per_update`) and matrix-multiply FLOPs from the network shapes (`update_flops`;
XLA's `cost_analysis` counts a loop body once, not once per iteration, so it undercounts the
n-step rollouts), and reports the achieved FLOP/s against this machine's dense float32
`jnp.dot` throughput measured in the same run.  Run it alone: other work on the machine skews
the times.
"""

from __future__ import annotations

import statistics
import time
from typing import Any

import jax
import jax.numpy as jnp

from secli.config import PipelineConfig, load_pipeline
from secli.config.fields import MAX_WIDTH, SIZE_CAP
from secli.errors import UserError
from secli.results.machine import describe_machine


def matmul_flops_per_s(n: int = 1024, repeats: int = 10) -> float:
    """Dense float32 [n, n] @ [n, n] throughput, FLOP/s (median of `repeats`)."""
    a = jax.random.normal(jax.random.PRNGKey(0), (n, n), jnp.float32)
    f = jax.jit(jnp.dot)
    f(a, a).block_until_ready()
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        f(a, a).block_until_ready()
        times.append(time.perf_counter() - t)
    return 2 * n**3 / statistics.median(times)


def evaluated_coordinates(algo: Any) -> int:
    """The π coordinates k whose antithetic pairs one update evaluates: `coordinates_per_update`
    when it is in (0, |π|), else all |π| (as `SkillsetEmpowerment._draw_coordinates`)."""
    k = algo.hp.coordinates_per_update
    return k if 0 < k < algo.num_params else algo.num_params


def rollouts_per_update(algo: Any) -> int:
    """Skills rolled out per update, (2k + 3)·B: the k antithetic pairs, the greedy skillset
    and the φ pair, B skills each."""
    return (2 * evaluated_coordinates(algo) + 3) * algo.hp.batch


def update_flops(algo: Any) -> float:
    """Matrix-multiply FLOPs (2 per multiply-add) of one Skillset Empowerment update.

    Counts the policy forward passes of every rollout step (`rollouts_per_update`: (2k + 3)·B
    skills for the k evaluated coordinates), the base posterior's scoring and training (a
    backward pass costs two forward passes), and the candidates' scoring and refits; the actors,
    critics and environment are left out (each under 1 % on four_rooms_nav).  For keypoint
    networks on a layered env the count is that of rendered images, an overstatement: the
    candidates' keypoints are then computed from shared backgrounds (`secli.core.nets`).
    """
    hp, num, n = algo.hp, evaluated_coordinates(algo), algo.horizon
    batch, post_macs = hp.batch, algo.post_spec.macs
    rollouts = n * rollouts_per_update(algo) * algo.policy_spec.macs
    base = (1 + 3 * hp.posterior_steps) * batch * post_macs
    candidates = (2 * num + 2) * batch * post_macs
    if hp.posterior.form == "candidate" and hp.posterior.fit == "head":
        spec = algo.post_spec  # the head: (hidden + 1)·2d weights and biases
        head_macs = spec.num_params - spec.split_head()[1] - spec.out_size
        candidates += (2 * num + 2) * batch * head_macs * (1 + 3 * hp.posterior.steps)
    elif hp.posterior.form == "candidate":
        candidates *= 1 + 3 * hp.posterior.steps
    return 2.0 * (rollouts + base + candidates)


def time_update(cfg: PipelineConfig, devices: int, repeats: int) -> dict[str, Any]:
    """Compile and time one update of `cfg` on `devices` devices (see the module docstring)."""
    from secli.run.compiled import compile_method, resolve_devices

    compiled = compile_method(cfg, len(resolve_devices(devices, cfg.method.id)))
    state = compiled.init(jax.random.PRNGKey(0))
    key = jax.random.PRNGKey(1)
    t = time.perf_counter()
    update = jax.jit(compiled.update_at).lower(state, key, 0).compile()
    compile_s = time.perf_counter() - t
    state, _ = update(state, key, 0)
    jax.block_until_ready(state)
    times = []
    for i in range(repeats):
        t = time.perf_counter()
        state, _ = update(state, key, i + 1)
        jax.block_until_ready(state)
        times.append(time.perf_counter() - t)
    sec = statistics.median(times)
    row = {
        "num_params": compiled.algo.num_params,
        "policy_hidden": list(cfg.method.policy_hidden),
        "devices": devices,
        "compile_s": compile_s,
        "ms_per_update": 1000 * sec,
    }
    if cfg.method.id == "skillset_empowerment":
        algo = compiled.algo
        flops = update_flops(algo)
        row.update(
            coordinates=evaluated_coordinates(algo),
            rollouts_per_s=rollouts_per_update(algo) / sec,
            flops_per_update=flops,
            flops_per_s=flops / sec,
        )
    return row


def bench(
    pipeline: str,
    overrides: list[str],
    sizes: list[int],
    devices: list[int],
    repeats: int = 5,
    log: Any = print,
) -> dict[str, Any]:
    """Time `pipeline` at every (size factor, device count); returns the JSON-able result."""
    base = load_pipeline(pipeline, overrides)
    for k in sizes:
        widths = [k * h for h in base.method.policy_hidden]
        if any(w > MAX_WIDTH for w in widths):
            raise UserError(
                f"--sizes {k}: the policy's hidden widths {list(base.method.policy_hidden)} times"
                f" {k} are {widths}, above the cap of a hidden width, {MAX_WIDTH} ({SIZE_CAP});"
                f" give --sizes at most {MAX_WIDTH // max(base.method.policy_hidden)}"
            )
    available = len(jax.devices())
    if max(devices) > available:
        raise UserError(
            f"--devices {max(devices)}: this machine has {available} device(s)"
            f" ({jax.devices()[0].platform}); give at most {available}"
        )
    peak = matmul_flops_per_s()
    rows = []
    for k in sizes:
        hidden = "[" + ", ".join(str(k * h) for h in base.method.policy_hidden) + "]"
        cfg = load_pipeline(pipeline, [*overrides, f"method.policy_hidden={hidden}"])
        for d in devices:
            row = {"size_factor": k, **time_update(cfg, d, repeats)}
            if "flops_per_s" in row:
                row["fraction_of_matmul"] = row["flops_per_s"] / peak
            rows.append(row)
            log(row)
    first = {r["devices"]: r for r in rows if r["size_factor"] == sizes[0]}
    for r in rows:
        same_devices = first[r["devices"]]
        r["time_ratio"] = r["ms_per_update"] / same_devices["ms_per_update"]
        r["params_ratio"] = r["num_params"] / same_devices["num_params"]
    return {
        "pipeline": pipeline,
        "overrides": overrides,
        "machine": describe_machine(),
        "device_kind": jax.devices()[0].device_kind,
        "jax": jax.__version__,
        "matmul_flops_per_s": peak,
        "rows": rows,
    }


def to_markdown(result: dict[str, Any]) -> str:
    """The result as a markdown table (ratios against the smallest size on the same devices)."""
    lines = [
        f"{result['pipeline']} on {result['machine']} ({result['device_kind']}), jax"
        f" {result['jax']}; matmul {result['matmul_flops_per_s'] / 1e9:.1f} GFLOP/s",
        "",
        "| \\|π\\| | k | devices | compile s | ms/update | × time | × \\|π\\| | rollouts/s"
        " | GFLOP/s | of matmul |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in result["rows"]:
        flops = f"{r['flops_per_s'] / 1e9:.1f}" if "flops_per_s" in r else "–"
        frac = f"{100 * r['fraction_of_matmul']:.0f} %" if "fraction_of_matmul" in r else "–"
        rollouts = f"{r['rollouts_per_s']:.3g}" if "rollouts_per_s" in r else "–"
        lines.append(
            f"| {r['num_params']} | {r.get('coordinates', '–')} | {r['devices']} |"
            f" {r['compile_s']:.1f} |"
            f" {r['ms_per_update']:.1f} | {r['time_ratio']:.2f} | {r['params_ratio']:.2f} |"
            f" {rollouts} | {flops} | {frac} |"
        )
    return "\n".join(lines) + "\n"
