"""Learning-curve figures of the methods' pages (docs/methods/), drawn from committed records.

Trains nothing: every point is a line of a `benchmarks/results/archive/*.jsonl` record (held-out
Ĩ(Z; S_n) in nats by `secli eval`, 8192 samples on four rooms and mountain car, 16384 on QR),
selected by its `label`.  Writes PNG files into `benchmarks/results/figures/`:

    curves_skillset_empowerment.png   the shipped CPU pipelines, every seed recorded
    curves_eq7_ablation.png           eq. 16 (candidate posteriors) against eq. 7 (current)
    curves_vic.png                    VIC against Skillset Empowerment by training minutes
    curves_gcrl.png                   GCRL against Skillset Empowerment by training minutes
    table1_qr.png                     per-seed Table 1 results on QR (RIG has no curve)

Usage: python benchmarks/plot_curves.py [--results DIR] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

ROOT = Path(__file__).resolve().parent
PAPER = {  # Table 1 and §4.3 of the paper: Skillset Empowerment, mean ± std over 5 seeds
    "four_rooms_nav": (5.1, 0.3),
    "four_rooms_pnp": (8.7, 0.3),
    "qr_nav": (3.5, 0.1),
    "qr_pnp": (6.0, 0.2),
    "mountain_car": (5.3, 0.3),
}
SEED_COLOURS = ("tab:blue", "tab:orange", "tab:green")


def curve(
    results: Path, file: str, label: str, env: str | None = None, x: str = "update"
) -> tuple[list[float], list[float]]:
    """(x, Ĩ) of one recorded run: its first 8192- or 16384-sample reading at each update.

    x is `update` or `train_minutes`; rows re-scored with more samples or another eval seed
    are left out, so one curve is one protocol."""
    points: dict[int, tuple[float, float]] = {}
    for line in (results / file).read_text().splitlines():
        row = json.loads(line)
        if row.get("label") != label or row.get("mi_nats") is None:
            continue
        if env is not None and row.get("env", env) != env:
            continue
        if row.get("samples") not in (None, 8192, 16384) or row.get("eval_seed") is not None:
            continue
        points.setdefault(row["update"], (row[x], row["mi_nats"]))
    if not points:
        raise SystemExit(f"plot_curves: no rows labelled {label!r} in {results / file}")
    xs, ys = zip(*(points[u] for u in sorted(points)), strict=True)
    return list(xs), list(ys)


def paper_band(ax: plt.Axes, domain: str) -> None:
    """The paper's Skillset Empowerment figure as a grey band."""
    mean, std = PAPER[domain]
    ax.axhspan(mean - std, mean + std, color="0.85", zorder=0)
    ax.axhline(mean, color="0.5", lw=0.8, ls="--", zorder=0, label=f"paper {mean} ± {std}")


def finish(fig: plt.Figure, out: Path, name: str, sources: str) -> None:
    fig.text(0.01, 0.005, f"records: {sources}   (python benchmarks/plot_curves.py)", fontsize=6)
    fig.tight_layout(rect=(0, 0.03, 1, 1))
    fig.savefig(out / name, dpi=110)
    plt.close(fig)
    print(out / name)


def skillset_empowerment(results: Path, out: Path) -> None:
    panels = [
        ("four_rooms_nav.yaml", "four_rooms_nav", "four_rooms_nav_20min.jsonl", "phib1-s{}", None),
        (
            "four_rooms_pnp.yaml",
            "four_rooms_pnp",
            "cpu_pipelines.jsonl",
            "shipped-s{}",
            "four_rooms_pnp",
        ),
        (
            "mountain_car.yaml",
            "mountain_car",
            "mountain_car_probes.jsonl",
            "coords48-100k-s{}",
            None,
        ),
        ("qr_nav.yaml (10 or 20 min)", "qr_nav", "qr_keypoint.jsonl", "kp-nav-s{}", None),
        ("qr_pnp.yaml (30 min)", "qr_pnp", "qr_keypoint.jsonl", "kp-pnp-s{}", None),
    ]
    fig, axes = plt.subplots(1, 5, figsize=(17, 3.4))
    for ax, (title, domain, file, label, env) in zip(axes, panels, strict=True):
        paper_band(ax, domain)
        for seed in range(3):
            name = label.format(seed)
            if domain == "qr_pnp" and seed == 0:
                name = "kp-pnp-s0-train"
            xs, ys = curve(results, file, name, env)
            ax.plot(xs, ys, "o-", ms=3, color=SEED_COLOURS[seed], label=f"seed {seed}")
        ax.set(title=title, xlabel="update", ylabel="held-out Ĩ (nats)")
        ax.legend(fontsize=7, loc="lower right")
    finish(
        fig,
        out,
        "curves_skillset_empowerment.png",
        "four_rooms_nav_20min.jsonl phib1-s*, cpu_pipelines.jsonl shipped-s*,"
        " mountain_car_probes.jsonl coords48-100k-s*, qr_keypoint.jsonl kp-*",
    )


def eq7_ablation(results: Path, out: Path) -> None:
    fig, (pnp, car) = plt.subplots(1, 2, figsize=(11, 3.8))
    paper_band(pnp, "four_rooms_pnp")
    for seed in range(3):
        c = SEED_COLOURS[seed]
        xs, ys = curve(results, "cpu_pipelines.jsonl", f"shipped-s{seed}", "four_rooms_pnp")
        pnp.plot(xs, ys, "o-", ms=3, color=c, label=f"eq. 16, seed {seed}")
        xs, ys = curve(results, "cpu_pipelines.jsonl", f"current-60k-s{seed}")
        pnp.plot(xs, ys, "s--", ms=3, color=c, label=f"eq. 7, seed {seed}")
    pnp.set(
        title="four_rooms_pnp.yaml: eq. 7 trains 60 000 updates\n"
        "(about the compute of eq. 16's 27 000)",
        xlabel="update",
        ylabel="held-out Ĩ (nats)",
    )
    pnp.legend(fontsize=6, ncol=2, loc="lower right")
    paper_band(car, "mountain_car")
    for seed in range(2):
        c = SEED_COLOURS[seed]
        xs, ys = curve(results, "mountain_car_probes.jsonl", f"coords48-100k-s{seed}")
        car.plot(xs, ys, "o-", ms=3, color=c, label=f"eq. 16, seed {seed}")
        xs, ys = curve(results, "mountain_car_probes.jsonl", f"converged-current-s{seed}-k48")
        car.plot(xs, ys, "s--", ms=3, color=c, label=f"eq. 7, seed {seed}")
    car.axhline(-0.353, color="k", lw=0.6, ls=":", label="no information (−0.35)")
    car.set(
        title="mountain_car.yaml, 100 000 updates each\n"
        "(eq. 7 costs 0.83–0.93 of an eq. 16 update)",
        xlabel="update",
        ylabel="held-out Ĩ (nats)",
    )
    car.legend(fontsize=6, loc="center right")
    finish(
        fig,
        out,
        "curves_eq7_ablation.png",
        "cpu_pipelines.jsonl shipped-s*, current-60k-s*;"
        " mountain_car_probes.jsonl coords48-100k-s*, converged-current-s*-k48",
    )


def _scaled(results: Path, file: str, label: str, scale: float, env: str | None = None):
    """A wall-clock run's curve in minutes at the reference speed (its minutes / F)."""
    xs, ys = curve(results, file, label, env, x="train_minutes")
    return [x / scale for x in xs], ys


def _final(results: Path, run_dir: str) -> float:
    """Ĩ of one run of `converged_runs.jsonl` (a final reading, no curve)."""
    for line in (results / "converged_runs.jsonl").read_text().splitlines():
        row = json.loads(line)
        if row["run_dir"] == run_dir:
            return row["mi_nats"]
    raise SystemExit(f"plot_curves: no run {run_dir} in {results / 'converged_runs.jsonl'}")


def vic(results: Path, out: Path) -> None:
    fig, axes = plt.subplots(1, 3, figsize=(14, 3.6))
    nav, pnp, car = axes
    paper_band(nav, "four_rooms_nav")
    xs, ys = curve(results, "baselines.jsonl", "vic-s0", "four_rooms_nav", x="train_minutes")
    nav.plot(xs, ys, "o-", ms=3, color="tab:red", label="VIC, seed 0")
    xs, ys = curve(results, "four_rooms_nav_20min.jsonl", "decay80000-s0-idle", x="train_minutes")
    nav.plot(xs, ys, "o-", ms=3, color="tab:blue", label="SE, 80 000 updates, phi_bound 2, seed 0")
    final = _final(results, "checkpoints/converged/vic_four_rooms_nav_quick-s0")
    nav.plot([20], [final], "D", color="tab:red", label="VIC, seed 0, its 20-minute run")
    nav.set(title="four_rooms_nav, seed 0, alone", xlim=(-0.5, 21))
    paper_band(pnp, "four_rooms_pnp")
    xs, ys = _scaled(results, "cpu_pipelines.jsonl", "vic-s0-minutes-scale-1.896", 1.896)
    pnp.plot(xs, ys, "o-", ms=3, color="tab:red", label="VIC, seed 0 (minutes / 1.896)")
    xs, ys = curve(
        results, "cpu_pipelines.jsonl", "shipped-s0", "four_rooms_pnp", x="train_minutes"
    )
    pnp.plot(xs, ys, "o-", ms=3, color="tab:blue", label="Skillset Empowerment, seed 0")
    pnp.set(title="four_rooms_pnp: VIC quick pipeline, SE shipped")
    paper_band(car, "mountain_car")
    xs, ys = _scaled(results, "cpu_pipelines.jsonl", "vic-s0-minutes-scale-1.698", 1.698)
    car.plot(xs, ys, "o-", ms=3, color="tab:red", label="VIC, seed 0 (minutes / 1.698)")
    xs, ys = curve(results, "cpu_pipelines.jsonl", "shipped-s0", "mountain_car", x="train_minutes")
    car.plot(xs, ys, "o-", ms=3, color="tab:cyan", label="SE, every coordinate, 25 000 updates")
    shipped = curve(results, "mountain_car_probes.jsonl", "coords48-100k-s0")[1][-1]
    car.axhline(
        shipped, color="tab:blue", lw=1, ls="-.", label="SE shipped (k = 48), 100 000 updates"
    )
    car.set(title="mountain_car, seed 0")
    for ax in axes:
        ax.set(xlabel="training minutes at the reference speed", ylabel="held-out Ĩ (nats)")
        ax.legend(fontsize=6, loc="lower right")
    finish(
        fig,
        out,
        "curves_vic.png",
        "baselines.jsonl vic-s0, four_rooms_nav_20min.jsonl decay80000-s0-idle,"
        " cpu_pipelines.jsonl vic-s0-minutes-scale-*, shipped-s0; converged_runs.jsonl",
    )


def gcrl(results: Path, out: Path) -> None:
    fig, (nav, pnp) = plt.subplots(1, 2, figsize=(10, 3.6))
    paper_band(nav, "four_rooms_nav")
    xs, ys = curve(results, "baselines.jsonl", "gcrl-s0", "four_rooms_nav", x="train_minutes")
    nav.plot(xs, ys, "o-", ms=3, color="tab:purple", label="GCRL, seed 0, 5 min")
    xs, ys = _scaled(results, "cpu_pipelines.jsonl", "gcrl-s0-minutes-scale-1.698", 1.698)
    nav.plot(
        xs, ys, "s--", ms=3, color="tab:purple", label="GCRL, seed 0, 20 min (minutes / 1.698)"
    )
    xs, ys = curve(results, "four_rooms_nav_20min.jsonl", "decay80000-s0-idle", x="train_minutes")
    nav.plot(xs, ys, "o-", ms=3, color="tab:blue", label="SE, 80 000 updates, phi_bound 2, seed 0")
    nav.set(title="four_rooms_nav")
    paper_band(pnp, "four_rooms_pnp")
    xs, ys = curve(results, "baselines.jsonl", "gcrl-s0", "four_rooms_pnp", x="train_minutes")
    pnp.plot(xs, ys, "o-", ms=3, color="tab:purple", label="GCRL, seed 0, 5 min")
    xs, ys = _scaled(results, "cpu_pipelines.jsonl", "gcrl-s0-minutes-scale-1.141", 1.141)
    pnp.plot(
        xs, ys, "s--", ms=3, color="tab:purple", label="GCRL, seed 0, 30 min (minutes / 1.141)"
    )
    xs, ys = curve(
        results, "cpu_pipelines.jsonl", "shipped-s0", "four_rooms_pnp", x="train_minutes"
    )
    pnp.plot(xs, ys, "o-", ms=3, color="tab:blue", label="Skillset Empowerment, seed 0")
    pnp.set(title="four_rooms_pnp")
    for ax in (nav, pnp):
        paper = 3.9 if ax is pnp else 0.3
        ax.axhline(paper, color="tab:purple", lw=0.8, ls=":", label="paper GCRL")
        ax.set(xlabel="training minutes at the reference speed", ylabel="held-out Ĩ (nats)")
        ax.legend(fontsize=6, loc="center right")
    finish(
        fig,
        out,
        "curves_gcrl.png",
        "baselines.jsonl gcrl-s0, cpu_pipelines.jsonl gcrl-s0-minutes-scale-*, shipped-s0,"
        " four_rooms_nav_20min.jsonl decay80000-s0-idle",
    )


def table1_qr(results: Path, out: Path) -> None:
    """Per-seed Table 1 results on QR from `table1_runs.jsonl` (one point per run)."""
    methods = ["skillset_empowerment", "skillset_empowerment (current)", "vic", "rig"]
    names = ["Skillset\nEmpowerment", "eq. 7\nablation", "VIC", "RIG"]
    paper = {"qr_nav": [3.5, None, -0.4, -0.4], "qr_pnp": [6.0, None, -0.6, -2.6]}
    rows = [json.loads(line) for line in (results / "table1_runs.jsonl").read_text().splitlines()]
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    for ax, domain, budget in zip(axes, ("qr_nav", "qr_pnp"), ("10", "30"), strict=True):
        for i, method in enumerate(methods):
            ys = [r["mi_nats"] for r in rows if r["domain"] == domain and r["method"] == method]
            ours = "ours, one per seed" if i == 0 else None
            ax.plot([i] * len(ys), ys, "o", color="tab:blue", label=ours)
            if paper[domain][i] is not None:
                ax.plot([i], [paper[domain][i]], "x", color="k", label="paper" if i == 0 else None)
        ax.axhline(-0.706, color="k", lw=0.6, ls=":", label="no information (−0.71)")
        ax.set_xticks(range(len(methods)), names)
        ax.set(title=f"{domain}: {budget} minutes of training per run", ylabel="held-out Ĩ (nats)")
        ax.legend(fontsize=6, loc="lower left")
    finish(fig, out, "table1_qr.png", "table1_runs.jsonl (the Table 1 budget on QR)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--results", type=Path, default=ROOT / "results" / "archive")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "figures")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    for draw in (skillset_empowerment, eq7_ablation, vic, gcrl, table1_qr):
        draw(args.results, args.out)


if __name__ == "__main__":
    main()
