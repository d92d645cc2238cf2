"""How large I(Z; S_n) can be for any skillset on each built-in domain, at the shipped settings.

    python benchmarks/probes/ceilings.py [--domain NAME ...] [--grid 25 50 100 200 400]
                                         [--check-env] [--protocol] [--out FILE.json]

For each domain (default: all six) it reads the shipped pipelines (`pipelines/<domain>.yaml` and
`<domain>_quick.yaml`: horizon n, σ0 and the env's parameters, checked to agree), computes the
bounds of `secli.core.ceilings` (docs/ceilings.md derives them) and prints, per domain: the upper
bound on I(Z; S_n), its kind, the value some explicit skillset reaches, and every Table 1 cell of
`benchmarks/results/records/{quick,converged}.jsonl` as a share of both.

`--check-env` compares the bounds' models with the environments themselves: the four-rooms lane
skillset rolled out through `FourRoomsNav.step` against the grid model's predictions, QR's
reachable states through its `transition` and the images' injectivity, mountain car's saturated
(bang-bang) end states through `MountainCar.step`.  `--protocol` also reads the four-rooms lane
skillset with the evaluation protocol (`secli.core.evaluate`, 8192 samples x 2 repeats, about
a minute on 2 cores).  Nothing is written unless `--out` names a file (JSON).
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
RECORDS = ROOT / "benchmarks" / "results" / "records"
DOMAINS = ("four_rooms_nav", "four_rooms_pnp", "qr_nav", "qr_pnp", "mountain_car", "ant")
LANE_WINDOW = 0.04  # units: the lane skillset's acceptance half-width (0.4·σ0; best of a scan)


def shipped_settings(domain: str) -> tuple[Any, Any, float]:
    """(env, env params, σ0) of the shipped pipelines for `domain`; the quick and converged
    pipelines must agree on them (they do on every built-in domain; Ant's differ only in the
    physics backend, which the bound does not read: its env is not built and its params are
    the pipeline's dict)."""
    from secli.config import load_pipeline

    found = []
    for name in (f"{domain}.yaml", f"{domain}_quick.yaml"):
        cfg = load_pipeline(ROOT / "pipelines" / name)
        params = {k: v for k, v in cfg.env.params.items() if k != "backend"}
        found.append((cfg.env, tuple(params.items()), float(cfg.run_method.sigma0)))
    if len({(e.id, params, s) for e, params, s in found}) != 1:
        raise SystemExit(f"{domain}: the shipped pipelines disagree: {found}")
    env_cfg, _, sigma0 = found[0]
    if domain == "ant":
        return None, env_cfg.params, sigma0
    env = env_cfg.make()
    return env, env.default_params, sigma0


def table1_cells() -> dict[str, list[tuple[str, str, int, float]]]:
    """domain -> [(budget, method, seed, Ĩ nats)] from the Table 1 records."""
    cells: dict[str, list] = {}
    for budget in ("quick", "converged"):
        for line in (RECORDS / f"{budget}.jsonl").read_text(encoding="utf-8").splitlines():
            r = json.loads(line)
            cells.setdefault(r["domain"], []).append(
                (budget, r["method"], int(r["seed"]), float(r["mi_nats"]))
            )
    return cells


def richardson(values: list[tuple[int, float]]) -> tuple[float, float]:
    """The m → ∞ limit of a grid sequence converging like 1/m, from its two finest grids m and
    2m (2·v(2m) − v(m)), and its error: the change from the previous pair's extrapolation."""
    (m1, v1), (m2, v2) = values[-2], values[-1]
    if m2 != 2 * m1:
        return v2, float("nan")
    limit = 2 * v2 - v1
    if len(values) >= 3 and values[-3][0] * 2 == m1:
        return limit, abs(limit - (2 * v1 - values[-3][1]))
    return limit, abs(v2 - v1)


# ---------------------------------------------------------------------------------------------
# four rooms


def lane_mean_fn(room_centre: float, horizon: int, window: float):
    """The lane skillset (`secli.core.ceilings.lane_policy` and `lane_start`) as a secli policy
    mean f(s, z): z [N, 2] is the goal offset, obs the global position."""
    import jax.numpy as jnp

    def mean(obs, z):
        off = obs[0] - jnp.where(obs[0] >= 0, 1.0, -1.0) * room_centre
        d = z - off
        k = jnp.round(d)
        delta = k - d
        sat = (jnp.abs(delta) <= window) | ((k != 0) & (jnp.sign(delta) == -jnp.sign(k)))
        toward = jnp.where(k >= 0, 1e3, -1e3)  # saturates exactly: μ + σ0·ε ≫ 1
        rule = jnp.where(sat, toward, jnp.sign(delta) - delta)
        lane0 = 2.0 * jnp.round((z - (horizon - 1)) / 2.0) + (horizon - 1)
        return jnp.where(off == 0.0, z - lane0, rule)[None]

    return mean


def four_rooms(grids: list[int], check_env: bool, protocol: bool) -> dict[str, Any]:
    from secli.core import ceilings as c

    env, p, sigma = shipped_settings("four_rooms_nav")
    n = int(p.horizon)
    assert float(p.step_size) == 1.0 and n <= float(p.room_half), "walls would bind"
    out: dict[str, Any] = {"horizon": n, "sigma0": sigma, "room_half": float(p.room_half)}
    t0 = time.time()
    seq = [(m, c.shtarkov_walk(c.ClippedStep(sigma, m), n).nats) for m in grids]
    limit, err = richardson(seq)
    out["shtarkov_per_dim"] = {str(m): v for m, v in seq}
    out["upper_per_dim"], out["upper_error_per_dim"] = limit, err
    out["upper"] = 2 * limit
    print(f"four_rooms_nav  n = {n}, σ0 = {sigma}: the in-room offset, two independent axes")
    for m, v in seq:
        print(f"  Shtarkov bound per axis, m = {m:4d} cells/unit: {v:.4f} nats")
    print(f"  -> m → ∞ (Richardson): {limit:.4f} ± {err:.4f} per axis; 2 axes: {2 * limit:.3f}")
    heur = c.gaussian_heuristic(2 * float(p.room_half), sigma)
    print(f"  additive-Gaussian estimate log(10/(σ√2πe)): {heur:.4f} per axis ({2 * heur:.3f})")
    lane, window = {}, {}
    for m, stride in ((50, 2), (100, 4)):
        step = c.ClippedStep(sigma, m)
        d = c.lane_design(step, n, LANE_WINDOW * m, goal_stride=stride, tol=1e-3)
        lane[m] = d
        window[m] = c.window_design(step, n, LANE_WINDOW * m, goal_stride=stride, tol=1e-3)
        print(
            f"  lane skillset (stationary f(s, z)), m = {m}: {d.capacity.lower:.4f} per axis"
            f" (BA bracket ±{d.capacity.upper - d.capacity.lower:.4f}); knowing t:"
            f" {window[m].capacity.lower:.4f}"
        )
    out["lower_per_dim"] = lane[100].capacity.lower
    out["lower"] = 2 * lane[100].capacity.lower
    out["lower_time_aware"] = 2 * window[100].capacity.lower
    out["lower_grid_change"] = abs(lane[100].capacity.lower - lane[50].capacity.lower)
    c1 = c.single_step_capacity(sigma, 100, tol=1e-4)
    out["action_sequence_bound"] = c.action_sequence_bound(n, 2, c1.upper)
    out["pnp"] = four_rooms_pnp(grids, sigma, n)
    print(f"  ({time.time() - t0:.0f} s)")
    if check_env:
        out["env_check"] = four_rooms_env_check(env, p, sigma, lane[100], protocol)
    return out


def four_rooms_pnp(grids: list[int], sigma: float, n: int) -> dict[str, Any]:
    """The object coordinates as walks that may also keep still exactly (out of reach); the
    agent's as navigation's; all four independent (the reach rule relaxed away)."""
    from secli.core import ceilings as c

    env, p, sigma_pnp = shipped_settings("four_rooms_pnp")
    assert sigma_pnp == sigma and int(p.horizon) == n
    half = float(p.room_half)
    ox, oy = (float(v) for v in p.object_start)
    rows = []
    for m in grids:
        step = c.ClippedStep(sigma, m)
        agent = c.shtarkov_walk(step, n).nats
        obj = [
            c.shtarkov_walk(step, n, exact_stay=True, span=(-half - o, half - o)).nats
            for o in (ox, oy)
        ]
        rows.append((m, 2 * agent + sum(obj)))
    limit, err = richardson(rows)
    print(f"four_rooms_pnp  n = {n}, σ0 = {sigma}, object from ({ox:g}, {oy:g}), reach {p.reach}")
    for m, v in rows:
        print(f"  relaxed Shtarkov bound, 4 coordinates, m = {m:4d}: {v:.3f} nats")
    print(f"  -> m → ∞: {limit:.3f} ± {err:.3f}")
    return {"upper": limit, "upper_error": err, "by_grid": {str(m): v for m, v in rows}}


def four_rooms_env_check(env, p, sigma: float, lane, protocol: bool) -> dict[str, Any]:
    """Roll the lane skillset out through the real environment, goal points drawn per axis
    from the grid model's Blahut-Arimoto input distribution: its end statistics beside the
    model's, and the variational lower bound H(G) + E log q(G | X_n) of the env's own
    I(G; S_n) with the model's posterior as q (valid whatever the model's errors)."""
    import jax
    import jax.numpy as jnp

    from secli.core.evaluate import EvalSettings, evaluate
    from secli.core.skillset import Skillset, sample_skillset

    n, count = int(p.horizon), 65536
    m = int(round(1.0 / np.min(np.diff(np.unique(lane.outcome[~lane.exact])))))
    window = LANE_WINDOW + 0.5 / m  # the model accepts cells whose centres are within the window
    mean = lane_mean_fn(float(p.room_centre), n, window)
    half = float(p.room_half)
    skillset = Skillset(env, p, mean, jnp.float32(np.log(half)), sigma, 2)
    prior = lane.capacity.p
    rng = np.random.default_rng(0)
    idx = rng.choice(len(prior), size=(count, 2), p=prior)
    u = jnp.asarray(lane.goals[idx] / half, jnp.float32)
    smp = sample_skillset(jax.random.PRNGKey(0), skillset, count, u=u)
    goal = lane.goals[idx]
    pos = np.asarray(smp.obs_n, np.float64)
    off = pos - np.where(pos >= 0, 1.0, -1.0) * float(p.room_centre)
    exact = off == np.rint(off)
    err = np.abs(off - goal)
    env_stats = {
        "exact": float(exact.mean()),
        "within_0.05": float((err <= 0.05).mean()),
        "within_0.2": float((err <= 0.2).mean()),
        "mean_abs_error": float(err.mean()),
    }
    model = {
        "exact": lane.exact_mass(prior),
        "within_0.05": lane.error_within(0.05, prior),
        "within_0.2": lane.error_within(0.2, prior),
        "mean_abs_error": lane.mean_abs_error(prior),
    }
    print(
        f"  lane skillset through FourRoomsNav.step ({count} rollouts) vs the grid model (m = {m}):"
    )
    for key in env_stats:
        print(f"    {key:15s} env {env_stats[key]:.4f}   model {model[key]:.4f}")
    columns = {
        (bool(e), round(float(x) * m)): i
        for i, (x, e) in enumerate(zip(lane.outcome, lane.exact, strict=True))
    }
    h_g = float(-np.sum(prior[prior > 0] * np.log(prior[prior > 0])))
    per_axis = []
    for axis in range(2):
        col = np.array(
            [
                columns.get((bool(e), round(x * m)), -1)
                for x, e in zip(off[:, axis], exact[:, axis], strict=True)
            ]
        )
        logq = lane.posterior_log(idx[:, axis], col, prior)
        per_axis.append((h_g + logq.mean(), logq.std() / np.sqrt(count)))
    bound = sum(v for v, _ in per_axis)
    stderr = float(np.sqrt(sum(e**2 for _, e in per_axis)))
    print(
        f"  env lower bound H(G) + E log q(G | S_n), model posterior: {bound:.3f} ± {stderr:.3f}"
        f" nats (the model's I for these goals: {2 * lane.capacity.lower:.3f})"
    )
    out = {"env": env_stats, "model": model, "env_lower_bound": bound, "env_lower_stderr": stderr}
    if protocol:
        r = evaluate(jax.random.PRNGKey(1), skillset, EvalSettings(samples=8192, repeats=2))
        print(
            f"  the evaluation protocol reads the lane skillset (uniform skills): {r.mi_nats:.3f}"
            f" ± {r.mi_stderr:.3f}"
        )
        out["protocol_mi_nats"], out["protocol_stderr"] = r.mi_nats, r.mi_stderr
    return out


# ---------------------------------------------------------------------------------------------


def qr(domain: str, check_env: bool) -> dict[str, Any]:
    from secli.core import ceilings as c

    env, p, sigma = shipped_settings(domain)
    n, size, thr = int(p.horizon), int(p.size), float(p.threshold)
    if domain == "qr_nav":
        b = c.qr_nav_bounds(sigma, thr, n, size, tuple(p.agent_start))
    else:
        b = c.qr_pnp_bounds(
            sigma, thr, n, size, tuple(p.agent_start), tuple(p.object_start), float(p.reach)
        )
    print(f"{domain}  n = {n}, σ0 = {sigma}, move threshold {thr:.4f}")
    print(
        f"  reachable underlying states {b.reachable}:"
        f" I(Z; S_n) ≤ log {b.reachable} = {b.upper:.4f}"
    )
    print(
        f"  a stationary skillset reaches ≥ {b.lower:.4f}"
        f" (zero-move misfire p0 = {b.detail['misfire']:.2e})"
    )
    for key, value in b.detail.items():
        if key != "misfire":
            print(f"    {key}: {value}")
    out = {"upper": b.upper, "lower": b.lower, "reachable": b.reachable, **b.detail}
    if check_env:
        out["env_check"] = qr_env_check(env, p, b.reachable)
    return out


def qr_env_check(env, p, reachable: int) -> dict[str, Any]:
    """Breadth-first through the env's own `transition` over every action in {−1, 0, 1}^a, and
    whether the images (on a white background) of the reachable states are all different."""
    import jax
    import jax.numpy as jnp

    from secli.envs.base import paint

    _, start = env.reset(jax.random.PRNGKey(0), p)
    actions = jnp.asarray(list(itertools.product((-1.0, 0.0, 1.0), repeat=env.action_size)))
    key = jax.random.PRNGKey(0)
    spread = jax.jit(
        jax.vmap(jax.vmap(lambda s, a: env.transition(key, s, a, p), (None, 0)), (0, None))
    )
    states = jax.tree_util.tree_map(lambda x: x[None], start)
    for _ in range(int(p.horizon)):
        nxt = spread(states, actions)
        flat = jnp.concatenate([jnp.reshape(x, (-1, 2)) for x in nxt], axis=1)
        uniq = np.unique(np.asarray(flat), axis=0)
        states = type(start)(*(jnp.asarray(uniq[:, 2 * i : 2 * i + 2]) for i in range(len(start))))
    count = int(uniq.shape[0])

    def render(s):
        return paint(env.background(None, p), env.sprites(s, p), env.sprite_shape)

    images = np.asarray(jax.jit(jax.vmap(render))(states))
    distinct = len({img.tobytes() for img in images})
    print(f"  env transition: {count} reachable (model {reachable}); distinct images {distinct}")
    return {"reachable_env": count, "distinct_images": distinct}


def mountain_car() -> dict[str, Any]:
    """Bang-bang end states through the env, the last step's curve from each 9-step bang-bang
    state, and the action-sequence bound."""
    import jax
    import jax.numpy as jnp

    from secli.core import ceilings as c

    env, p, sigma = shipped_settings("mountain_car")
    n = int(p.horizon)
    _, s0 = env.reset(jax.random.PRNGKey(0), p)
    key = jax.random.PRNGKey(0)
    step = jax.jit(jax.vmap(lambda s, a: env.step(key, s, a[None], p)[1]))
    seqs = np.asarray(list(itertools.product((-1.0, 1.0), repeat=n)), np.float32)
    states = jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (len(seqs),)), s0)
    path = [np.stack([np.asarray(x) for x in states], axis=1)]
    for t in range(n):
        states = step(states, jnp.asarray(seqs[:, t]))
        path.append(np.stack([np.asarray(x) for x in states], axis=1))
    path = np.stack(path, axis=1)  # [2^n, n + 1, 2]
    end = len(np.unique(path[:, -1], axis=0))
    revisits = sum(len(np.unique(row[:-1], axis=0)) < n for row in path)
    pre = np.unique(path[::2, n - 1], axis=0)  # the 9-step bang-bang states
    forces = np.linspace(-1.0, 1.0, 2001, dtype=np.float32)
    grid = jax.tree_util.tree_map(
        lambda x: jnp.repeat(jnp.asarray(x, jnp.float32), len(forces)),
        type(s0)(pre[:, 0], pre[:, 1]),
    )
    last = step(grid, jnp.tile(jnp.asarray(forces), len(pre)))
    curves = np.stack([np.asarray(x) for x in last], axis=1).reshape(len(pre), len(forces), 2)
    injective = np.array([len(np.unique(cv, axis=0)) == len(forces) for cv in curves])
    # a state two curves share (exactly, on the force grid): both curves are dropped
    flat = curves.reshape(-1, 2)
    _, inverse, counts = np.unique(flat, axis=0, return_inverse=True, return_counts=True)
    owners = np.repeat(np.arange(len(pre)), len(forces))
    shared_state = counts[inverse.ravel()] > 1
    sharing = np.zeros(len(pre), bool)
    for i in np.unique(owners[shared_state]):
        mates = np.unique(
            owners[shared_state & np.isin(inverse.ravel(), inverse.ravel()[owners == i])]
        )
        sharing[i] = len(mates) > 1
    kept = injective & ~sharing
    c1 = c.single_step_capacity(sigma, 100, tol=1e-5)
    lower_atoms = math.log(end)
    lower = math.log(int(kept.sum())) + c1.lower
    upper = c.action_sequence_bound(n, 1, c1.upper)
    closed = c.action_sequence_bound(n, 1, c.single_step_shtarkov(sigma))
    print(f"mountain_car  n = {n} x {p.action_repeat} physics steps, σ0 = {sigma}")
    print(
        f"  C1(σ0) = {c1.lower:.4f} .. {c1.upper:.4f} nats"
        f" (closed-form bound {c.single_step_shtarkov(sigma):.4f})"
    )
    print(f"  upper: n·C1 = {upper:.3f} (closed form {closed:.3f})")
    print(
        f"  {end} distinct bang-bang end states of {len(seqs)}"
        f" (paths revisiting a state: {revisits})"
    )
    print(f"  lower: noise-free bang-bang skills log {end} = {lower_atoms:.3f}")
    print(
        f"  lower: {kept.sum()} of {len(pre)} distinct 9-step bang-bang states whose last step"
        f" is injective ({injective.sum()}) and shares no state with another's"
        f" ({(~sharing).sum()}), + C1: {lower:.3f}"
    )
    return {
        "upper": upper,
        "upper_closed_form": closed,
        "c1": [c1.lower, c1.upper],
        "bang_bang_end_states": end,
        "revisiting_paths": int(revisits),
        "pre_states": len(pre),
        "injective_pre_states": int(injective.sum()),
        "unshared_pre_states": int((~sharing).sum()),
        "kept_pre_states": int(kept.sum()),
        "lower_atoms": lower_atoms,
        "lower": lower,
    }


def ant() -> dict[str, Any]:
    from secli.core import ceilings as c

    _, p, sigma = shipped_settings("ant")
    n, k = int(p["horizon"]), 8
    c1 = c.single_step_capacity(sigma, 100, tol=1e-5)
    upper = c.action_sequence_bound(n, k, c1.upper)
    closed = c.action_sequence_bound(n, k, c.single_step_shtarkov(sigma))
    print(f"ant  n = {n}, {k} clipped torques, σ0 = {sigma}: deterministic physics")
    print(f"  upper: n·k·C1 = {upper:.1f} nats (closed form {closed:.1f})")
    return {"upper": upper, "upper_closed_form": closed}


def shares(results: dict[str, Any]) -> list[dict[str, Any]]:
    """Every Table 1 cell (per seed) as a share of its domain's upper bound and lower value."""
    rows = []
    cells = table1_cells()
    print("\nTable 1 cells (benchmarks/results/records/{quick,converged}.jsonl) as shares:")
    print(
        f"  {'domain':15s} {'budget':9s} {'method':26s} {'Ĩ per seed':24s}"
        f" {'of upper':14s} of lower"
    )
    for domain, res in results.items():
        upper, lower = res.get("upper"), res.get("lower")
        groups: dict[tuple[str, str], list[float]] = {}
        for budget, method, _seed, mi in sorted(cells.get(domain, [])):
            groups.setdefault((budget, method), []).append(mi)
        for (budget, method), values in groups.items():
            up = [v / upper for v in values] if upper else []
            lo = [v / lower for v in values] if lower else []
            print(
                f"  {domain:15s} {budget:9s} {method:26s}"
                f" {', '.join(f'{v:.2f}' for v in values):24s}"
                f" {', '.join(f'{100 * s:.0f}%' for s in up):14s}"
                f" {', '.join(f'{100 * s:.0f}%' for s in lo)}"
            )
            rows.append({"domain": domain, "budget": budget, "method": method, "mi": values})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--domain", nargs="+", choices=DOMAINS, default=list(DOMAINS))
    ap.add_argument(
        "--grid",
        nargs="+",
        type=int,
        default=[25, 50, 100, 200, 400],
        help="cells per unit of the four-rooms grids, each twice the last (default 25 .. 400)",
    )
    ap.add_argument("--check-env", action="store_true", help="compare with the environments")
    ap.add_argument("--protocol", action="store_true", help="with --check-env: secli's Ĩ too")
    ap.add_argument("--out", type=Path, help="write every number to this JSON file")
    args = ap.parse_args()
    results: dict[str, Any] = {}
    if {"four_rooms_nav", "four_rooms_pnp"} & set(args.domain):
        nav = four_rooms(sorted(args.grid), args.check_env, args.protocol)
        pnp = nav.pop("pnp")
        pnp["lower_agent_only"] = nav["lower"]  # the agent alone moves as in navigation
        if "four_rooms_nav" in args.domain:
            results["four_rooms_nav"] = nav
        if "four_rooms_pnp" in args.domain:
            results["four_rooms_pnp"] = pnp
    for domain in ("qr_nav", "qr_pnp"):
        if domain in args.domain:
            results[domain] = qr(domain, args.check_env)
    if "mountain_car" in args.domain:
        results["mountain_car"] = mountain_car()
    if "ant" in args.domain:
        results["ant"] = ant()
    table = shares(results)
    if args.out:
        args.out.write_text(json.dumps({"domains": results, "table1": table}, indent=1) + "\n")
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
