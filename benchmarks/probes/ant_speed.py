"""Ant environment steps per second on this machine, for each simulator setting secli offers.

    python benchmarks/probes/ant_speed.py [--batch 256 --batch 2048] [--repeats 3] [--out FILE]

Each setting steps `--batch` ants for n = 20 steps of 0.05 s with uniform random torques, as
secli's rollouts step them (`jax.jit` of a `lax.scan` over steps of a `vmap` over the batch),
one setting after the other in this one process, so their ratios are measured in one run:
Brax's backends (`brax:spring`, `brax:positional`, `brax:generalized`, `brax:mjx`), MuJoCo's C
simulator through the host callback (`mujoco:callback`, the `mujoco` backend) and MuJoCo's C
rollouts alone with no JAX (`mujoco:rollout`, the callback's ceiling).  Prints, and with
`--out` appends, one simulator record per setting and batch
(`secli.results.sim_records.SimRecord`).  Run it alone on the machine.
"""

from __future__ import annotations

import argparse
import datetime
import shlex
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from secli.envs.ant import Ant
from secli.results import records, sim_records

STEPS = 20
DYNAMICS = {
    "brax:spring": "Brax's spring approximation of the body (dt 0.005 s x 10)",
    "brax:positional": "Brax's position-based approximation (dt 0.005 s x 10, gear 200)",
    "brax:generalized": "Brax's generalized-coordinates physics (dt 0.01 s x 5)",
    "brax:mjx": "MJX with Brax's solver settings (Newton, 1 iteration, 4 line searches)",
    "mujoco:callback": "MuJoCo's C physics (dt 0.01 s x 5, warm start cleared per step)",
    "mujoco:rollout": "MuJoCo's C physics, its rollouts alone (no JAX)",
}


def time_jax(backend: str, batch: int, repeats: int) -> tuple[float, float]:
    """(compile s, best s of `repeats`) of one rollout of `batch` ants on `backend`."""
    env = Ant(Ant.Params(backend=backend))
    _, state = env.reset(jax.random.PRNGKey(0))
    states = jax.tree.map(lambda x: jnp.broadcast_to(x, (batch, *jnp.shape(x))), state)

    def rollout(states, key):
        torques = jax.random.uniform(key, (STEPS, batch, 8), minval=-1.0, maxval=1.0)

        def body(s, a):
            obs, s, *_ = jax.vmap(lambda s, a: env.step(None, s, a))(s, a)
            return s, obs[:, :2]

        return jax.lax.scan(body, states, torques)[1]

    fn = jax.jit(rollout)
    start = time.perf_counter()
    jax.block_until_ready(fn(states, jax.random.PRNGKey(1)))
    compile_s = time.perf_counter() - start
    best = float("inf")
    for i in range(repeats):
        start = time.perf_counter()
        jax.block_until_ready(fn(states, jax.random.PRNGKey(2 + i)))
        best = min(best, time.perf_counter() - start)
    return compile_s, best


def time_rollout(batch: int, repeats: int) -> tuple[float, float]:
    """(0, best s of `repeats`) of MuJoCo's C rollouts alone, stepped as the callback steps."""
    env = Ant(Ant.Params(backend="mujoco"))
    sim = env.host
    _, state = env.reset(jax.random.PRNGKey(0))
    hi = np.broadcast_to(np.asarray(state.hi), (batch, sim.nq + sim.nv)).copy()
    lo = np.broadcast_to(np.asarray(state.lo), hi.shape).copy()
    rng, best = np.random.default_rng(0), float("inf")
    for _ in range(repeats):
        torques = rng.uniform(-1.0, 1.0, (STEPS, batch, 8)).astype(np.float32)
        start = time.perf_counter()
        h, low = hi, lo
        for a in torques:
            h, low = sim.step_host(h, low, a)
        best = min(best, time.perf_counter() - start)
    return 0.0, best


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batch", type=int, action="append", help="ants per rollout (repeatable)")
    ap.add_argument("--repeats", type=int, default=3, help="timed rollouts per setting")
    ap.add_argument("--simulators", default=",".join(DYNAMICS), help="comma list of settings")
    ap.add_argument("--out", type=Path, help="also append the records to this .jsonl file")
    args = ap.parse_args(argv)
    run = datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")
    provenance = records.provenance()
    for batch in args.batch or [256, 2048]:
        for name in args.simulators.split(","):
            if name == "mujoco:rollout":
                compile_s, seconds = time_rollout(batch, args.repeats)
            else:  # brax:<backend>, or mujoco:callback (the `mujoco` backend)
                backend = name.split(":")[1] if name.startswith("brax:") else "mujoco"
                compile_s, seconds = time_jax(backend, batch, args.repeats)
            record = sim_records.SimRecord(
                version=sim_records.SIM_SCHEMA_VERSION,
                domain="ant",
                simulator=name,
                batch=batch,
                steps=STEPS,
                repeats=args.repeats,
                compile_s=round(compile_s, 3),
                seconds=seconds,
                steps_per_s=batch * STEPS / seconds,
                same_dynamics=DYNAMICS[name],
                probe_run=run,
                command=shlex.join(["python", "benchmarks/probes/ant_speed.py", *sys.argv[1:]]),
                provenance=provenance,
            )
            print(record.to_json(), flush=True)
            if args.out is not None:
                sim_records.append(args.out, record)


if __name__ == "__main__":
    main()
