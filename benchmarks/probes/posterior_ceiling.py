"""How far a run's skillset is from what a diagonal-Gaussian posterior could read, on a grid env.

    python benchmarks/probes/posterior_ceiling.py RUN_DIR [--samples 65536]

Rolls out the run's latest skillset and prints: how many underlying states the env can reach in
n steps from its start (breadth-first over every discretised action; its log bounds any
skillset's H(S_n)); the number of distinct underlying states s_n and the plug-in H(S_n); the
held-out Ĩ of the best diagonal Gaussian posterior per state (a lookup table of each state's
skill mean and variance, fitted on half the rollouts, scored on the other half), which no
Gaussian posterior on s_n can beat in expectation when s_n is discrete; and the protocol's
fitted posterior on s_n at the run's eval.samples and at --samples. For discrete underlying
states only (QR); used in docs/decisions.md ("Image domains").
"""

from __future__ import annotations

import argparse
import itertools
import operator
from collections import defaultdict
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from secli.core.evaluate import held_out_mi
from secli.core.skillset import sample_skillset
from secli.run.evaluate import eval_settings
from secli.run.run_dir import load_skillset


def table_posterior_mi(u: np.ndarray, states: np.ndarray) -> tuple[float, int, float]:
    """(held-out Ĩ of the per-state Gaussian table, distinct states, plug-in H(S_n)), nats."""
    half = len(u) // 2
    keys = [tuple(row) for row in np.rint(states).astype(int)]
    rows = defaultdict(list)
    for i in range(half):
        rows[keys[i]].append(i)
    mean = {k: u[v].mean(0) for k, v in rows.items()}
    var = {k: np.maximum(u[v].var(0), 1e-4) for k, v in rows.items()}
    log_lik = [
        np.sum(-0.5 * np.log(2 * np.pi * var[k]) - 0.5 * (u[i] - mean[k]) ** 2 / var[k])
        if (k := keys[i]) in mean
        else -50.0  # a state never seen in the fitting half
        for i in range(half, len(u))
    ]
    counts = np.array([len(v) for v in rows.values()]) / half
    log_p_u = -u.shape[1] * np.log(2.0)  # unit skills, uniform on [-1, 1]^d
    return float(np.mean(log_lik) - log_p_u), len(rows), float(-(counts * np.log(counts)).sum())


def reachable_states(env: Any, env_params: Any) -> int:
    """How many distinct underlying states `env` (discretised actions, deterministic transition)
    reaches in exactly `horizon` steps from its start, trying every action in {-1, 0, 1}^a."""
    _, start = env.reset(jax.random.PRNGKey(0), env_params)
    actions = jnp.asarray(list(itertools.product((-1.0, 0.0, 1.0), repeat=env.action_size)))
    key = jax.random.PRNGKey(0)  # a QR transition ignores it: only the background is random

    @jax.jit
    def successors(states):
        def one(state):
            return jax.vmap(lambda a: env.transition(key, state, a, env_params))(actions)

        return jax.tree.map(lambda x: x.reshape(-1, *x.shape[2:]), jax.vmap(one)(states))

    states = jax.tree.map(lambda x: x[None], start)
    for _ in range(int(env_params.horizon)):
        nxt = successors(states)
        _, first = np.unique(np.asarray(jax.vmap(env.underlying)(nxt)), axis=0, return_index=True)
        states = jax.tree.map(operator.itemgetter(first), nxt)
    return len(first)


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("run_dir")
    ap.add_argument("--samples", type=int, default=65536)
    args = ap.parse_args()
    sk = load_skillset(args.run_dir)
    env = sk.compiled.env
    smp = sample_skillset(jax.random.PRNGKey(5), sk.skillset, args.samples)
    reachable = reachable_states(env, sk.compiled.env_params)
    print(f"reachable in n steps: {reachable} states, log = {np.log(reachable):.3f} nats")
    mi, states, h_sn = table_posterior_mi(np.asarray(smp.u), np.asarray(smp.state_n))
    print(f"{args.samples} rollouts: {states} distinct s_n, plug-in H(S_n) = {h_sn:.3f} nats")
    print(f"best Gaussian posterior per s_n (table), held out: {mi:.3f} nats")
    settings = eval_settings(sk.cfg, env, args.samples, 1)._replace(image=None)
    for n in sorted({sk.cfg.eval.samples, args.samples}):
        fitted = float(held_out_mi(jax.random.PRNGKey(1), smp.state_n[:n], smp.u[:n], settings))
        print(f"protocol's fitted posterior on s_n, {n} samples: {fitted:.3f} nats")


if __name__ == "__main__":
    main()
