"""What an Ant skillset says about where the torso goes: locomotion rather than joint poses.

    python benchmarks/probes/ant_torso.py RUN_DIR [--step N] [--skills 1000] [--out FILE]

Beside `secli eval`'s held-out Ĩ (from the 29-dim state), three readings of the skills' torso
end points (x, y), the coverage ones also for random torques from the start (N(0, 1) per
joint and step, clipped: the reach of one skill's n steps, for scale):

- `mi_torso_nats`: the evaluation protocol's held-out Ĩ(Z; torso x, y) (the run's eval samples
  and repeats, a fresh early-stopped posterior on the torso's (x, y) alone), mean ± stderr;
- `cells_1m` / `cells_10cm`: distinct 1 m x 1 m (METRA's coverage unit) and 0.1 m x 0.1 m cells
  the `--skills` skills' torso end points fall in (end points only, not whole trajectories);
- `xy_entropy_nats`: the plug-in entropy of those end points on the 0.1 m grid, and their
  spread (standard deviation per axis, metres).

Prints, and with `--out` appends, one probe record (`secli.results.probe_records.ProbeRecord`,
probe `ant_torso`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from secli.core.evaluate import held_out_mi
from secli.core.skillset import Skillset, sample_skillset
from secli.results import probe_records
from secli.run.evaluate import eval_settings
from secli.run.run_dir import CONFIG, load_skillset


def cell_readings(xy: np.ndarray) -> dict[str, float | int]:
    """Coverage and spread of torso end points xy [N, 2] (metres)."""
    fine = np.floor(xy / 0.1).astype(np.int64)
    _, counts = np.unique(fine, axis=0, return_counts=True)
    p = counts / counts.sum()
    return {
        "cells_1m": int(np.unique(np.floor(xy).astype(np.int64), axis=0).shape[0]),
        "cells_10cm": int(counts.size),
        "xy_entropy_nats": round(float(-(p * np.log(p)).sum()), 4),
        "xy_std_m": [round(float(s), 4) for s in xy.std(0)],
    }


def torso_mi(key: jax.Array, skillset: Skillset, settings, repeats: int) -> tuple[float, float]:
    """Held-out Ĩ(Z; torso x, y): mean and stderr over `repeats` independent sample sets."""

    @jax.jit
    def one(k):
        k_s, k_f = jax.random.split(k)
        smp = sample_skillset(k_s, skillset, settings.samples)
        return held_out_mi(k_f, smp.state_n[:, :2], smp.u, settings._replace(image=None))

    values = [float(one(k)) for k in jax.random.split(key, repeats)]
    return float(np.mean(values)), float(np.std(values, ddof=1) / np.sqrt(len(values)))


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("run_dir")
    ap.add_argument("--step", type=int, help="the checkpoint's update [default: the latest]")
    ap.add_argument("--skills", type=int, default=1000, help="skills whose end cells are counted")
    ap.add_argument("--out", type=Path, help="append the probe record here")
    args = ap.parse_args()
    sk = load_skillset(args.run_dir, args.step)
    env, params = sk.compiled.env, sk.compiled.env_params
    settings = eval_settings(sk.cfg, env, sk.cfg.eval.samples, sk.cfg.eval.repeats)

    def random_torques(obs: jax.Array, z: jax.Array) -> jax.Array:
        return jnp.zeros((*obs.shape[:-1], env.action_size))

    # Random torques: N(0, 1) per joint and step (the action noise alone), clipped to ±1.
    blind = Skillset(env, params, random_torques, jnp.float32(0.0), 1.0, sk.cfg.method.skill_dim)
    measures = {}
    for name, skillset in (("skills", sk.skillset), ("random_torques", blind)):
        xy = sample_skillset(jax.random.PRNGKey(1), skillset, args.skills).state_n[:, :2]
        readings = cell_readings(np.asarray(xy, np.float64))
        measures |= {f"{name}_{key}": value for key, value in readings.items()}
    mean, stderr = torso_mi(jax.random.PRNGKey(2), sk.skillset, settings, settings.repeats)
    measures |= {"mi_torso_nats": round(mean, 4), "mi_torso_stderr": round(stderr, 4)}
    asked = {"skills": args.skills, "samples": settings.samples, "repeats": settings.repeats}
    record = probe_records.probe_record(sk.run_dir, CONFIG, "ant_torso", sk.update, asked, measures)
    print(record.to_json(), flush=True)
    if args.out:
        probe_records.append(args.out, record)


if __name__ == "__main__":
    main()
