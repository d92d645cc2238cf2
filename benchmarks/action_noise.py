"""How much of a run's skillset its policy's action noise σ0 costs (a diagnostic).

    python benchmarks/action_noise.py RUN_DIR [--sigma0 0.1 0.05 0] [--out FILE.jsonl]

For the run's latest skillset, at each σ0: the plug-in H(S_n | Z) of the underlying state, from
`--repeats` rollouts of each of `--skills` fixed skills (different environment keys and action
noise each time; discrete states only), and the shipped held-out Ĩ (`secli eval`'s protocol, one
repeat of eval.samples) of the same skillset rolled out with that σ0.  The run is trained and
scored at its pipeline's σ0; the others show what the noise takes.  Used in docs/decisions.md
("Image domains").
"""

from __future__ import annotations

import argparse
import json
from collections import Counter

import jax
import numpy as np

from secli.core.evaluate import evaluate, sample_skillset
from secli.run.evaluate import eval_settings
from secli.run.run_dir import load_skillset


def conditional_entropy(states: np.ndarray) -> float:
    """Mean plug-in entropy (nats) of each row's discrete states, states [skills, repeats, s]."""
    out = []
    for row in np.rint(states).astype(int):
        p = np.array(list(Counter(map(tuple, row)).values())) / len(row)
        out.append(-(p * np.log(p)).sum())
    return float(np.mean(out))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("run_dir")
    ap.add_argument("--sigma0", type=float, nargs="+", default=[0.1, 0.05, 0.0])
    ap.add_argument("--skills", type=int, default=1024)
    ap.add_argument("--repeats", type=int, default=16)
    ap.add_argument("--out", help="append one JSON line per σ0 here")
    args = ap.parse_args()
    sk = load_skillset(args.run_dir)
    hp, env, params = sk.cfg.method, sk.compiled.env, sk.compiled.env_params
    u = jax.random.uniform(jax.random.PRNGKey(0), (args.skills, hp.skill_dim), minval=-1, maxval=1)
    settings = eval_settings(sk.cfg, env, sk.cfg.eval.samples, 1)
    for sigma0 in args.sigma0:
        states = [
            sample_skillset(
                jax.random.PRNGKey(100 + r),
                env,
                params,
                sk.policy_mean,
                sk.phi,
                args.skills,
                sigma0,
                hp.skill_dim,
                u=u,
            ).state_n
            for r in range(args.repeats)
        ]
        h = conditional_entropy(np.stack([np.asarray(s) for s in states], 1))
        r = evaluate(
            jax.random.PRNGKey(12345),
            env,
            params,
            sk.policy_mean,
            sk.phi,
            sigma0,
            hp.skill_dim,
            settings,
        )
        line = {
            "run_dir": str(args.run_dir),
            "update": sk.update,
            "trained_sigma0": hp.sigma0,
            "sigma0": sigma0,
            "h_sn_given_z_nats": round(h, 4),
            "mi_nats": round(r.mi_nats, 4),
            "mi_underlying_nats": round(r.mi_underlying_nats, 4),
            "samples": sk.cfg.eval.samples,
        }
        print(json.dumps(line), flush=True)
        if args.out:
            with open(args.out, "a", encoding="utf-8") as f:
                f.write(json.dumps(line) + "\n")


if __name__ == "__main__":
    main()
