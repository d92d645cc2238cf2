"""How much of a run's skillset its policy's action noise σ0 costs (a diagnostic).

    python benchmarks/probes/action_noise.py RUN_DIR [--sigma0 0.1 0.05 0] [--out FILE.jsonl]

For the run's latest skillset, at each σ0, from `--repeats` rollouts of each of `--skills` fixed
skills (different environment keys and action noise each time): the plug-in H(S_n | Z) of the
underlying state where it is discrete (integer cells; null elsewhere), the within-skill spread of
each underlying-state dimension as a fraction of its spread over all skills, and the shipped
held-out Ĩ (`secli eval`'s protocol, `--eval-repeats` repeats of eval.samples, default one) of
the same skillset rolled out with that σ0.  The run is trained and scored at its pipeline's σ0;
the others show what the noise takes.  Prints, and with `--out` appends, one probe record
(`secli.results.probe_records.ProbeRecord`, probe `action_noise`) per σ0.  Used in
docs/decisions.md ("Action noise σ0 = 0.1 everywhere"), experiments/qr_domains.md and
experiments/mountain_car.md.
"""

from __future__ import annotations

import argparse
import dataclasses
from collections import Counter
from pathlib import Path

import jax
import numpy as np

from secli.core.evaluate import evaluate
from secli.core.skillset import sample_skillset
from secli.results import probe_records
from secli.run.evaluate import eval_settings
from secli.run.run_dir import CONFIG, load_skillset


def conditional_entropy(states: np.ndarray) -> float:
    """Mean plug-in entropy (nats) of each row's discrete states, states [skills, repeats, s]."""
    out = []
    for row in np.rint(states).astype(int):
        p = np.array(list(Counter(map(tuple, row)).values())) / len(row)
        out.append(-(p * np.log(p)).sum())
    return float(np.mean(out))


def relative_spread(states: np.ndarray) -> list[float]:
    """Per state dimension: the mean over skills of the std over repeats, divided by the std over
    all skills and repeats (0: the noise moves no skill; 1: a skill ends anywhere), states
    [skills, repeats, s]."""
    within = states.std(axis=1).mean(axis=0)
    overall = np.maximum(states.reshape(-1, states.shape[-1]).std(axis=0), 1e-12)
    return [round(float(r), 4) for r in within / overall]


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("run_dir")
    ap.add_argument("--sigma0", type=float, nargs="+", default=[0.1, 0.05, 0.0])
    ap.add_argument("--skills", type=int, default=1024, help="fixed skills rolled out")
    ap.add_argument("--repeats", type=int, default=16, help="rollouts of each skill")
    ap.add_argument("--eval-repeats", type=int, default=1, help="repeats of the held-out Ĩ")
    ap.add_argument("--out", type=Path, help="append one probe record per σ0 here")
    args = ap.parse_args()
    sk = load_skillset(args.run_dir)
    hp, env = sk.cfg.method, sk.compiled.env
    u = jax.random.uniform(jax.random.PRNGKey(0), (args.skills, hp.skill_dim), minval=-1, maxval=1)
    settings = eval_settings(sk.cfg, env, sk.cfg.eval.samples, args.eval_repeats)
    for sigma0 in args.sigma0:
        skillset = dataclasses.replace(sk.skillset, sigma0=sigma0)
        states = [
            sample_skillset(jax.random.PRNGKey(100 + r), skillset, args.skills, u=u).state_n
            for r in range(args.repeats)
        ]
        states = np.stack([np.asarray(s) for s in states], 1)
        discrete = bool(np.all(states == np.rint(states)))
        h = round(conditional_entropy(states), 4) if discrete else None
        r = evaluate(jax.random.PRNGKey(12345), skillset, settings)
        asked = {
            "sigma0": sigma0,
            "trained_sigma0": hp.sigma0,
            "skills": args.skills,
            "repeats": args.repeats,
            "eval_repeats": args.eval_repeats,
            "samples": sk.cfg.eval.samples,
        }
        measures = {
            "h_sn_given_z_nats": h,
            "relative_spread": relative_spread(states),
            "mi_nats": round(r.mi_nats, 4),
            "per_repeat": [round(v, 4) for v in r.per_repeat],
            "mi_underlying_nats": round(r.mi_underlying_nats, 4),
        }
        record = probe_records.probe_record(
            sk.run_dir, CONFIG, "action_noise", sk.update, asked, measures
        )
        print(record.to_json(), flush=True)
        if args.out:
            probe_records.append(args.out, record)


if __name__ == "__main__":
    main()
