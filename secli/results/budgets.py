"""The named benchmark budgets: declarative run specs that `secli reproduce` expands into runs.

A `RunSpec` is one (domain, method) cell: the pipeline, its --set overrides (training length in
updates, or `train.minutes` for a wall-clock budget) and which checkpoint is scored and how (the
latest, by the pipeline's own `eval` section unless `eval_samples` / `eval_repeats` say
otherwise).  A `Budget` is a list of them with a title and the wall clock to expect.
"""

from __future__ import annotations

import dataclasses

from secli.config.validate import NO_CAP as UPDATES_NO_CAP
from secli.results.paper import OURS
from secli.results.records import EQ7

BASELINES = ("vic", "gcrl", "rig")
METHODS = (OURS, EQ7, *BASELINES)
"""Method ids, as in pipelines; `EQ7` is Skillset Empowerment with `method.posterior=current`."""
NO_CAP = f"train.updates={UPDATES_NO_CAP}"  # a wall-clock run: the minutes stop it
KEEP_ALL = "train.keep=1000"  # every checkpoint stays, for a learning curve afterwards


@dataclasses.dataclass(frozen=True)
class RunSpec:
    """One (domain, method) cell of a budget, trained once per seed."""

    domain: str
    method: str
    pipeline: str  # a file of pipelines/
    overrides: tuple[str, ...] = ()
    score: str = "latest"  # which checkpoint is scored: the latest (the only protocol so far)
    eval_samples: int | None = None  # None: the pipeline's eval.samples
    eval_repeats: int | None = None

    @property
    def wall_clock(self) -> bool:
        return NO_CAP in self.overrides


@dataclasses.dataclass(frozen=True)
class Budget:
    name: str
    title: str  # one line: what each method trains
    expected: str  # the wall clock to expect on a laptop-class CPU
    specs: tuple[RunSpec, ...]


def _minutes(m: float) -> tuple[str, ...]:
    return (f"train.minutes={m:g}", NO_CAP)


def _cells(
    domain: str,
    ours: str,
    ours_set: tuple[str, ...],
    baselines: tuple[str, ...],
    baseline_set: tuple[str, ...],
) -> list[RunSpec]:
    """Skillset Empowerment, its eq. 7 ablation (same pipeline and length) and the baselines
    (each its `<method>_<domain>_quick.yaml`)."""
    return [
        RunSpec(domain, OURS, ours, ours_set),
        RunSpec(domain, EQ7, ours, (*ours_set, "method.posterior=current")),
        *(RunSpec(domain, b, f"{b}_{domain}_quick.yaml", baseline_set) for b in baselines),
    ]


def _converged_baselines(minutes: float, every: int) -> tuple[str, ...]:
    return (KEEP_ALL, f"train.checkpoint_every={every}", *_minutes(minutes))


BUDGETS = {
    b.name: b
    for b in [
        Budget(
            "quick",
            "Table 1 at 5000 updates on the four-rooms domains (quick pipelines; the baselines"
            " their quick pipelines' 60 000), equal wall clock on QR (10 minutes on qr_nav, 30"
            " on qr_pnp, for every method)",
            "about 3 h per seed on a 2-core laptop-class CPU (four-rooms 30 min, qr_nav 40 min,"
            " qr_pnp 2 h), plus evaluation",
            tuple(
                _cells("four_rooms_nav", "four_rooms_nav_quick.yaml", (), ("vic", "gcrl"), ())
                + _cells("four_rooms_pnp", "four_rooms_pnp_quick.yaml", (), ("vic", "gcrl"), ())
                + _cells("qr_nav", "qr_nav.yaml", _minutes(10), ("vic", "rig"), _minutes(10))
                + _cells("qr_pnp", "qr_pnp.yaml", _minutes(30), ("vic", "rig"), _minutes(30))
            ),
        ),
        Budget(
            "converged",
            "the shipped CPU pipelines to their own length (80 000, 27 000 and 100 000 updates),"
            " the eq. 7 ablation for the same updates, the baselines for 20 minutes (30 on"
            " four_rooms_pnp)",
            "about 4.5 h per seed on a 2-core laptop-class CPU (four_rooms_nav 80 min,"
            " four_rooms_pnp 110 min, mountain car 70 min), plus evaluation",
            tuple(
                _cells(
                    "four_rooms_nav",
                    "four_rooms_nav.yaml",
                    (KEEP_ALL,),
                    ("vic", "gcrl"),
                    _converged_baselines(20, 60000),
                )
                + _cells(
                    "four_rooms_pnp",
                    "four_rooms_pnp.yaml",
                    (KEEP_ALL,),
                    ("vic", "gcrl"),
                    _converged_baselines(30, 60000),
                )
                + _cells(
                    "mountain_car",
                    "mountain_car.yaml",
                    (KEEP_ALL,),
                    ("vic",),
                    _converged_baselines(20, 20000),
                )
            ),
        ),
        Budget(
            "ant_cpu",
            "Ant at a CPU budget: Skillset Empowerment's ant_quick pipeline (2000 updates of"
            " |π| = 344, 16 coordinates an update), VIC for 60 minutes; MuJoCo's C simulator",
            "about 2 h per seed on a 2-core laptop-class CPU (each method about 60 min), plus"
            " evaluation; needs the brax extra",
            (
                RunSpec("ant", OURS, "ant_quick.yaml"),
                RunSpec("ant", "vic", "vic_ant_quick.yaml", _minutes(60)),
            ),
        ),
        Budget(
            "smoke",
            "20 updates of a tiny four-rooms pipeline per method: checks the harness end to end;"
            " its numbers mean nothing",
            "under a minute per run",
            tuple(
                _cells(
                    "four_rooms_nav",
                    "four_rooms_nav_smoke.yaml",
                    (),
                    ("vic", "gcrl"),
                    ("train.updates=20", "train.checkpoint_every=10", "eval.samples=512"),
                )
            ),
        ),
    ]
}
"""`quick` is the Table 1 budget, `converged` the converged table, `ant_cpu` Ant's row at a CPU
budget, `smoke` a minutes-long check."""


def expand(
    budget: str,
    domains: list[str] | None = None,
    methods: list[str] | None = None,
    seeds: list[int] | None = None,
) -> list[tuple[RunSpec, int]]:
    """(spec, seed) of every run of `budget` restricted to `domains`, `methods` and `seeds`
    (None: all; seeds default to 0, 1, 2), in the budget's order, seed-major within a cell."""
    specs = BUDGETS[budget].specs
    return [
        (spec, seed)
        for spec in specs
        if (not domains or spec.domain in domains) and (not methods or spec.method in methods)
        for seed in (seeds if seeds else [0, 1, 2])
    ]
