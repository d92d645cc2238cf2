"""Learning-curve figures of the methods' pages (docs/methods/), drawn from committed records.

Trains nothing: every point is a `Record` of `benchmarks/results/records/` (held-out
Ĩ(Z; S_n) in nats by `secli eval`, 8192 samples on four rooms and mountain car, 16384 on QR):
a curve is the run of `curves.jsonl`, `equal_compute.jsonl` or `figures.jsonl` whose `run_dir`
ends in `#label`, one evaluation protocol per run (`curve_tables.runs_of`).  Writes PNG
files into `benchmarks/results/figures/`:

    curves_skillset_empowerment.png   the shipped CPU pipelines, every seed recorded
    curves_eq7_ablation.png           eq. 16 (candidate posteriors) against eq. 7 (current)
    curves_vic.png                    VIC against Skillset Empowerment by training minutes
    curves_gcrl.png                   GCRL against Skillset Empowerment by training minutes
    table1_qr.png                     per-seed Table 1 results on QR (RIG has no curve)

Usage: python benchmarks/plot_curves.py [--records DIR] [--out DIR]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

from secli.results.curve_tables import runs_of
from secli.results.records import EQ7, Record, read

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

ROOT = Path(__file__).resolve().parent
CURVE_FILES = ("curves.jsonl", "equal_compute.jsonl", "figures.jsonl")
PAPER = {  # Table 1 and §4.3 of the paper: Skillset Empowerment, mean ± std over 5 seeds
    "four_rooms_nav": (5.1, 0.3),
    "four_rooms_pnp": (8.7, 0.3),
    "qr_nav": (3.5, 0.1),
    "qr_pnp": (6.0, 0.2),
    "mountain_car": (5.3, 0.3),
}
SEED_COLOURS = ("tab:blue", "tab:orange", "tab:green")


def curve(
    records: list[Record], label: str, domain: str | None = None, x: str = "update"
) -> tuple[list[float], list[float]]:
    """(x, Ĩ) of the one recorded run labelled `label` (of `domain`), one point per checkpoint.

    x is `update` or `train_minutes` (the run's training wall clock in minutes)."""
    mine = [r for r in records if r.run_dir.endswith(f"#{label}")]
    found = runs_of([r for r in mine if domain is None or r.domain == domain])
    if len(found) != 1:
        raise SystemExit(f"plot_curves: {len(found)} runs labelled {label!r}, expected one")
    [points] = found.values()
    if x == "train_minutes":
        return [p.train_wall_s / 60 for p in points], [p.mi_nats for p in points]
    return [p.updates for p in points], [p.mi_nats for p in points]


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


def skillset_empowerment(records: list[Record], folder: Path, out: Path) -> None:
    panels = [
        ("four_rooms_nav.yaml", "four_rooms_nav", "phib1-s{}"),
        ("four_rooms_pnp.yaml", "four_rooms_pnp", "shipped-s{}"),
        ("mountain_car.yaml", "mountain_car", "coords48-100k-s{}"),
        ("qr_nav.yaml (10 or 20 min)", "qr_nav", "kp-nav-s{}"),
        ("qr_pnp.yaml (30 min)", "qr_pnp", "kp-pnp-s{}"),
    ]
    fig, axes = plt.subplots(1, 5, figsize=(17, 3.4))
    for ax, (title, domain, label) in zip(axes, panels, strict=True):
        paper_band(ax, domain)
        for seed in range(3):
            name = label.format(seed)
            if domain == "qr_pnp" and seed == 0:
                name = "kp-pnp-s0-train"
            xs, ys = curve(records, name, domain)
            ax.plot(xs, ys, "o-", ms=3, color=SEED_COLOURS[seed], label=f"seed {seed}")
        ax.set(title=title, xlabel="update", ylabel="held-out Ĩ (nats)")
        ax.legend(fontsize=7, loc="lower right")
    finish(
        fig,
        out,
        "curves_skillset_empowerment.png",
        "curves.jsonl #phib1-s*, #shipped-s*, #coords48-100k-s*, #kp-*",
    )


def eq7_ablation(records: list[Record], folder: Path, out: Path) -> None:
    fig, (pnp, car) = plt.subplots(1, 2, figsize=(11, 3.8))
    paper_band(pnp, "four_rooms_pnp")
    for seed in range(3):
        c = SEED_COLOURS[seed]
        xs, ys = curve(records, f"shipped-s{seed}", "four_rooms_pnp")
        pnp.plot(xs, ys, "o-", ms=3, color=c, label=f"eq. 16, seed {seed}")
        xs, ys = curve(records, f"current-60k-s{seed}")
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
        xs, ys = curve(records, f"coords48-100k-s{seed}")
        car.plot(xs, ys, "o-", ms=3, color=c, label=f"eq. 16, seed {seed}")
        xs, ys = curve(records, f"converged-current-s{seed}-k48")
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
        "curves.jsonl #shipped-s*, #coords48-100k-s*, #converged-current-s1-k48;"
        " equal_compute.jsonl #current-60k-s*; figures.jsonl #converged-current-s0-k48",
    )


def _scaled(records: list[Record], label: str, scale: float, domain: str | None = None):
    """A wall-clock run's curve in minutes at the reference speed (its minutes / F)."""
    xs, ys = curve(records, label, domain, x="train_minutes")
    return [x / scale for x in xs], ys


def _final(folder: Path, run_dir: str) -> float:
    """Ĩ of one run of `converged.jsonl` (a final reading, no curve)."""
    for r in read(folder / "converged.jsonl"):
        if r.run_dir == run_dir:
            return r.mi_nats
    raise SystemExit(f"plot_curves: no run {run_dir} in {folder / 'converged.jsonl'}")


def vic(records: list[Record], folder: Path, out: Path) -> None:
    fig, axes = plt.subplots(1, 3, figsize=(14, 3.6))
    nav, pnp, car = axes
    paper_band(nav, "four_rooms_nav")
    xs, ys = curve(records, "vic-s0", "four_rooms_nav", x="train_minutes")
    nav.plot(xs, ys, "o-", ms=3, color="tab:red", label="VIC, seed 0")
    xs, ys = curve(records, "decay80000-s0-idle", x="train_minutes")
    nav.plot(xs, ys, "o-", ms=3, color="tab:blue", label="SE, 80 000 updates, phi_bound 2, seed 0")
    final = _final(folder, "checkpoints/converged/vic_four_rooms_nav_quick-s0")
    nav.plot([20], [final], "D", color="tab:red", label="VIC, seed 0, its 20-minute run")
    nav.set(title="four_rooms_nav, seed 0, alone", xlim=(-0.5, 21))
    paper_band(pnp, "four_rooms_pnp")
    xs, ys = _scaled(records, "vic-s0-minutes-scale-1.896", 1.896)
    pnp.plot(xs, ys, "o-", ms=3, color="tab:red", label="VIC, seed 0 (minutes / 1.896)")
    xs, ys = curve(records, "shipped-s0", "four_rooms_pnp", x="train_minutes")
    pnp.plot(xs, ys, "o-", ms=3, color="tab:blue", label="Skillset Empowerment, seed 0")
    pnp.set(title="four_rooms_pnp: VIC quick pipeline, SE shipped")
    paper_band(car, "mountain_car")
    xs, ys = _scaled(records, "vic-s0-minutes-scale-1.698", 1.698)
    car.plot(xs, ys, "o-", ms=3, color="tab:red", label="VIC, seed 0 (minutes / 1.698)")
    xs, ys = curve(records, "shipped-s0", "mountain_car", x="train_minutes")
    car.plot(xs, ys, "o-", ms=3, color="tab:cyan", label="SE, every coordinate, 25 000 updates")
    shipped = curve(records, "coords48-100k-s0")[1][-1]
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
        "figures.jsonl #vic-s0, #decay80000-s0-idle, #shipped-s0 (mountain_car);"
        " curves.jsonl #vic-s0-minutes-scale-*, #shipped-s0, #coords48-100k-s0; converged.jsonl",
    )


def gcrl(records: list[Record], folder: Path, out: Path) -> None:
    fig, (nav, pnp) = plt.subplots(1, 2, figsize=(10, 3.6))
    paper_band(nav, "four_rooms_nav")
    xs, ys = curve(records, "gcrl-s0", "four_rooms_nav", x="train_minutes")
    nav.plot(xs, ys, "o-", ms=3, color="tab:purple", label="GCRL, seed 0, 5 min")
    xs, ys = _scaled(records, "gcrl-s0-minutes-scale-1.698", 1.698)
    nav.plot(
        xs, ys, "s--", ms=3, color="tab:purple", label="GCRL, seed 0, 20 min (minutes / 1.698)"
    )
    xs, ys = curve(records, "decay80000-s0-idle", x="train_minutes")
    nav.plot(xs, ys, "o-", ms=3, color="tab:blue", label="SE, 80 000 updates, phi_bound 2, seed 0")
    nav.set(title="four_rooms_nav")
    paper_band(pnp, "four_rooms_pnp")
    xs, ys = curve(records, "gcrl-s0", "four_rooms_pnp", x="train_minutes")
    pnp.plot(xs, ys, "o-", ms=3, color="tab:purple", label="GCRL, seed 0, 5 min")
    xs, ys = _scaled(records, "gcrl-s0-minutes-scale-1.141", 1.141)
    pnp.plot(
        xs, ys, "s--", ms=3, color="tab:purple", label="GCRL, seed 0, 30 min (minutes / 1.141)"
    )
    xs, ys = curve(records, "shipped-s0", "four_rooms_pnp", x="train_minutes")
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
        "figures.jsonl #gcrl-s0, #decay80000-s0-idle;"
        " curves.jsonl #gcrl-s0-minutes-scale-*, #shipped-s0",
    )


def table1_qr(records: list[Record], folder: Path, out: Path) -> None:
    """Per-seed Table 1 results on QR from `quick.jsonl` (one point per run)."""
    methods = ["skillset_empowerment", EQ7, "vic", "rig"]
    names = ["Skillset\nEmpowerment", "eq. 7\nablation", "VIC", "RIG"]
    paper = {"qr_nav": [3.5, None, -0.4, -0.4], "qr_pnp": [6.0, None, -0.6, -2.6]}
    rows = read(folder / "quick.jsonl")
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    for ax, domain, budget in zip(axes, ("qr_nav", "qr_pnp"), ("10", "30"), strict=True):
        for i, method in enumerate(methods):
            ys = [r.mi_nats for r in rows if r.domain == domain and r.method == method]
            ours = "ours, one per seed" if i == 0 else None
            ax.plot([i] * len(ys), ys, "o", color="tab:blue", label=ours)
            if paper[domain][i] is not None:
                ax.plot([i], [paper[domain][i]], "x", color="k", label="paper" if i == 0 else None)
        ax.axhline(-0.706, color="k", lw=0.6, ls=":", label="no information (−0.71)")
        ax.set_xticks(range(len(methods)), names)
        ax.set(title=f"{domain}: {budget} minutes of training per run", ylabel="held-out Ĩ (nats)")
        ax.legend(fontsize=6, loc="lower left")
    finish(fig, out, "table1_qr.png", "quick.jsonl (the Table 1 budget on QR)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--records",
        type=Path,
        default=ROOT / "results" / "records",
        help="the records folder to draw from (default: the shipped benchmarks/results/records)",
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=ROOT / "results" / "figures",
        help="where the PNG files go (default: benchmarks/results/figures)",
    )
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    curves = [r for name in CURVE_FILES for r in read(args.records / name)]
    for draw in (skillset_empowerment, eq7_ablation, vic, gcrl, table1_qr):
        draw(curves, args.records, args.out)


if __name__ == "__main__":
    main()
