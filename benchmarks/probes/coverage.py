"""How much of the reachable state space a trained skillset's skills end in.

    python benchmarks/probes/coverage.py RUN_DIR [--samples 65536] [--bins 30] [--out FILE]

The reachable set is sampled with the env's own dynamics: rollouts from the start whose actions
ignore the state, N(0, σ²) per step and dimension (clipped by the env) at σ = 0.5 (spread) and
σ = 10 (bang-bang).  Both sets of skill-terminating states (underlying states) are binned on a
grid of `--bins` cells per dimension over the reachable set's bounding box; the script prints
the cells each occupies, the fraction of reachable cells the skillset reaches, and each set's
plug-in entropy on the grid (nats).  For low-dimensional continuous states (mountain car,
four rooms).  Prints, and with `--out` appends, one probe record
(`secli.results.probe_records.ProbeRecord`, probe `coverage`).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from secli.core.skillset import Skillset, sample_skillset
from secli.results import probe_records
from secli.run.run_dir import CONFIG, load_skillset

REACH_SIGMAS = (0.5, 10.0)


def grid_cells(states: np.ndarray, low: np.ndarray, high: np.ndarray, bins: int) -> np.ndarray:
    """Flat grid-cell index of each state [N, D] on `bins` cells per dimension over [low, high]."""
    scaled = (states - low) / np.maximum(high - low, 1e-12) * bins
    idx = np.clip(scaled.astype(np.int64), 0, bins - 1)
    return np.ravel_multi_index(idx.T, (bins,) * states.shape[1])


def plugin_entropy(cells: np.ndarray) -> float:
    """Plug-in entropy (nats) of the empirical distribution over cells."""
    _, counts = np.unique(cells, return_counts=True)
    p = counts / counts.sum()
    return float(-(p * np.log(p)).sum())


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("run_dir")
    ap.add_argument("--samples", type=int, default=65536, help="skills and reach rollouts each")
    ap.add_argument("--bins", type=int, default=30, help="grid cells per state dimension")
    ap.add_argument("--out", type=Path, help="append the probe record here")
    args = ap.parse_args()
    sk = load_skillset(args.run_dir)
    hp, env, params = sk.cfg.method, sk.compiled.env, sk.compiled.env_params
    skills = sample_skillset(jax.random.PRNGKey(0), sk.skillset, args.samples).state_n

    def state_blind(obs: jax.Array, z: jax.Array) -> jax.Array:
        return jnp.zeros((*obs.shape[:-1], env.action_size))

    reach = [
        sample_skillset(
            jax.random.PRNGKey(1 + i),
            Skillset(env, params, state_blind, jnp.float32(0.0), sigma, hp.skill_dim),
            args.samples,
        ).state_n
        for i, sigma in enumerate(REACH_SIGMAS)
    ]
    skills = np.asarray(skills, np.float64)
    reach = np.concatenate([np.asarray(r, np.float64) for r in reach])
    low, high = reach.min(0), reach.max(0)
    skill_cells = grid_cells(skills, low, high, args.bins)
    reach_cells = grid_cells(reach, low, high, args.bins)
    reachable = np.unique(reach_cells)
    asked = {"samples": args.samples, "bins": args.bins, "reach_sigmas": list(REACH_SIGMAS)}
    measures = {
        "box_low": low.round(4).tolist(),
        "box_high": high.round(4).tolist(),
        "reachable_cells": int(reachable.size),
        "skill_cells": int(np.unique(skill_cells).size),
        "fraction_of_reachable": round(float(np.isin(reachable, skill_cells).mean()), 4),
        "skill_entropy_nats": round(plugin_entropy(skill_cells), 4),
        "reachable_entropy_nats": round(plugin_entropy(reach_cells), 4),
        "log_reachable_cells": round(float(np.log(reachable.size)), 4),
    }
    record = probe_records.probe_record(sk.run_dir, CONFIG, "coverage", sk.update, asked, measures)
    print(record.to_json(), flush=True)
    if args.out:
        probe_records.append(args.out, record)


if __name__ == "__main__":
    main()
