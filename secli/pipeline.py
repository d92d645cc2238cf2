"""`run_pipeline`: a pipeline's stages in order, in one run directory.

The top of the I/O layer: it alone imports every stage (`secli.stages` for train and eval,
`secli.visualize`, `secli.hier_stage`), so no stage imports another's caller.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

from rich.console import Console

from secli.config import PipelineConfig
from secli.hier_stage import hier_policy_run
from secli.stages import evaluate_run, train
from secli.visualize import visualize_run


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
    hier_policy -> the summary record (`secli.hier_stage`).
    """
    run_dir = Path(run_dir)
    for stage in cfg.stages:
        if stage == "train":
            report(stage, train(cfg, run_dir, resume=resume, force=force, console=console))
        elif stage == "eval":  # reported before eval.jsonl is written: a failed write loses nothing
            samples, repeats = cfg.eval.samples, cfg.eval.repeats
            evaluate_run(run_dir, samples=samples, repeats=repeats, show=partial(report, stage))
        elif stage == "visualize":
            report(stage, visualize_run(run_dir))
        else:
            report(stage, hier_policy_run(run_dir))
