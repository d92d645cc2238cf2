"""Where the time of one Skillset Empowerment update goes (docs/decisions.md, "Image domains").

Times nested pieces of the update, each jitted alone (median of `--repeats` warm calls), and
prints a markdown table of their differences:

    candidate rollouts   the 2|π| candidates' n-step rollouts and their s_n features (for the
                         layered path: env transitions, painted keypoints, policy heads)
    backgrounds          (layered path only) each step's background and its soft-argmax sums
                         for the 1 + 2·|conv| distinct convolutions
    head refits          the candidate posteriors' refits and scores (eqs. 16-17)
    rest                 greedy and φ rollouts, base posterior steps, critics, actors

    python benchmarks/probes/profile_update.py pipelines/qr_nav.yaml [--set KEY=VALUE ...]

Run it alone: other work on the machine skews the times.
"""

from __future__ import annotations

import argparse
import statistics
import time

import jax
import jax.numpy as jnp

from secli.config import load_pipeline
from secli.core import posterior as post
from secli.core.nets import image_stats
from secli.core.skillset import sample_noise
from secli.run.compiled import compile_method


def median_ms(fn, *args, repeats: int) -> float:
    """Median wall time of jitted `fn(*args)` over `repeats` warm calls, ms."""
    fn = jax.jit(fn)
    jax.block_until_ready(fn(*args))
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        jax.block_until_ready(fn(*args))
        times.append(time.perf_counter() - t)
    return 1000 * statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("pipeline")
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    ap.add_argument("--repeats", type=int, default=11)
    args = ap.parse_args()
    cfg = load_pipeline(args.pipeline, args.overrides)
    algo = compile_method(cfg).algo
    state = jax.jit(algo.init)(jax.random.PRNGKey(0))
    hp, env = algo.hp, algo.env
    phi, pi = algo.greedy(state)
    noise = sample_noise(
        jax.random.PRNGKey(1), hp.batch, hp.skill_dim, algo.horizon, env.action_size
    )
    z = jnp.exp(phi) * noise.u
    coords = jnp.arange(algo.num_params)
    norm, psi = state.norm, state.psi
    r = args.repeats

    rows = []
    if algo.layered:
        spec = algo.policy_spec

        def backgrounds():
            bg = jax.vmap(jax.vmap(lambda k: env.background(k, algo.env_params)))(noise.env_keys)
            convs = jnp.tile(pi[None, : spec.conv_params], (1 + 2 * spec.conv_params, 1))
            return jax.vmap(lambda w: image_stats(spec, w, bg))(convs)

        bg_ms = median_ms(backgrounds, repeats=r)
        features_ms = median_ms(
            lambda: algo._candidate_inputs(pi, norm, psi, coords, z, noise), repeats=r
        )
        rows += [("backgrounds", bg_ms), ("candidate rollouts", features_ms - bg_ms)]
    else:
        trunk, trunk_params, _ = post.split_head(algo.post_spec, psi)

        def features():
            x = norm(algo._candidate_rollouts(pi, norm, coords, z, noise))
            return post.features(trunk, trunk_params, x)

        features_ms = median_ms(features, repeats=r)
        rows += [("candidate rollouts", features_ms)]
    every = (coords, coords)  # rows and coordinates: all of them, on one device
    targets_ms = median_ms(
        lambda: algo._pi_pair_targets(*every, pi, norm, psi, z, noise), repeats=r
    )
    update_ms = median_ms(algo.update, state, jax.random.PRNGKey(3), repeats=r)
    rows += [("head refits", targets_ms - features_ms), ("rest", update_ms - targets_ms)]

    print(f"{args.pipeline} {' '.join(args.overrides)}: |π| = {algo.num_params}, B = {hp.batch}")
    print("\n| part | ms | share |\n| --- | --- | --- |")
    for name, ms in rows:
        print(f"| {name} | {ms:.1f} | {100 * ms / update_ms:.0f} % |")
    print(f"| **update** | **{update_ms:.1f}** | 100 % |")


if __name__ == "__main__":
    main()
