"""`run_pipeline`: a pipeline's stages in order, in one run directory.

The top of the I/O layer: of the modules in `secli.run` it alone imports the stages it runs
(`train`, `evaluate`, `visualize`, `hier_policy`); no stage imports another.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

from rich.console import Console

from secli.config import PipelineConfig
from secli.run.evaluate import evaluate_run
from secli.run.failures import interrupts_named
from secli.run.hier_policy import hier_policy_run
from secli.run.train import train
from secli.run.visualize import visualize_run


def run_pipeline(
    cfg: PipelineConfig,
    run_dir: str | Path,
    *,
    resume: bool = False,
    force: bool = False,
    console: Console | None = None,
    report: Callable[[str, Any], None] = lambda stage, result: None,
) -> None:
    """Run the stages `cfg.stages` lists, in order; `report(stage, result)` after each.

    Results: train -> `TrainResult`, eval -> the eval record, visualize -> the figure paths,
    hier_policy -> the summary record (`secli.run.hier_policy`).  Training stops on a signal at
    a safe point (`secli.run.train`); a later stage raises KeyboardInterrupt at once, also for
    a stop requested before it (`interrupts_named`), so no stage starts after one.
    """
    run_dir = Path(run_dir)
    for stage in cfg.stages:
        if stage == "train":
            report(stage, train(cfg, run_dir, resume=resume, force=force, console=console))
            continue
        with interrupts_named():
            if stage == "eval":  # reported before eval.jsonl is written: a failed write loses none
                samples, repeats = cfg.eval.samples, cfg.eval.repeats
                evaluate_run(run_dir, samples=samples, repeats=repeats, show=partial(report, stage))
            elif stage == "visualize":
                report(stage, visualize_run(run_dir))
            else:
                # the pipeline owns its run's results: a rerun (--resume) replaces them
                report(stage, hier_policy_run(run_dir, force=True))
