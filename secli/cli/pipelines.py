"""The commands that take a pipeline: envs, validate, train, run, bench."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from typing import Annotated, Any

import typer

import secli.cli.policy as policy
import secli.cli.printers as printers
from secli.cli.options import (
    ForceOpt,
    JsonOpt,
    OutFilesOpt,
    PipelineArg,
    ResumeOpt,
    RunDirOpt,
    SeedOpt,
    SetOpt,
    is_json,
)
from secli.cli.registry import command
from secli.errors import UserError


@command
def envs() -> None:
    """List the environments: sizes, actions, skill horizon n, what is random, where from.

    One row per environment: observation and underlying sizes, action type,
    the default skill horizon n, what is random, and where it comes from
    (built-in, registered, an installed entry point).

    Example: secli envs
    """
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    from secli.envs import env_class, list_envs, source_of

    table = Table(title="secli environments")
    for column in ("id", "obs size", "actions", "underlying", "n", "stochastic", "from"):
        table.add_column(column, no_wrap=column == "id")
    for env_id in list_envs():
        try:  # class attributes only: an env whose extra is missing still lists
            cls = env_class(env_id)
        except UserError as e:  # an advertised env that does not import: say so, list the rest
            table.add_row(env_id, "", "", "", "", escape(f"cannot load: {e}"), source_of(env_id))
            continue
        kind = "discrete" if cls.discrete_actions else "continuous"
        missing = [e for e in cls.extras if importlib.util.find_spec(e) is None]
        note = f" [needs: pip install -e '.[{','.join(missing)}]']" if missing else ""
        table.add_row(
            env_id,
            str(cls.observation_size),
            f"{cls.action_size} {kind}",
            str(cls.underlying_size),
            str(cls.Params().horizon),
            escape(cls.stochastic + note),
            escape(source_of(env_id)),
        )
    Console().print(table)


@command
def validate(
    pipeline: PipelineArg,
    overrides: SetOpt = None,
    seed: SeedOpt = None,
    print_config: Annotated[
        bool, typer.Option("--print", help="Print the fully resolved config as YAML to stdout.")
    ] = False,
) -> None:
    """Load and validate a pipeline (with any --set overrides); report OK or the first error.

    With --print, stdout is only the resolved YAML (a valid pipeline itself) and OK goes to stderr.

    Example: secli validate pipelines/four_rooms_nav.yaml --set train.updates=10 --print
    """
    from secli.config import dump_yaml

    cfg = _load(pipeline, _with_seed(overrides, seed))
    ok = f"OK {pipeline}: name={cfg.name} env={cfg.env.id} method={cfg.method.id}"
    if print_config:
        typer.echo(dump_yaml(cfg), nl=False)
    typer.echo(ok, err=print_config)


@command
def train(
    pipeline: PipelineArg,
    overrides: SetOpt = None,
    seed: SeedOpt = None,
    run_dir: RunDirOpt = None,
    resume: ResumeOpt = False,
    force: ForceOpt = False,
    coordinator: Annotated[
        str | None,
        typer.Option(
            metavar="HOST:PORT",
            help="Multi-host run: the address process 0 serves (jax.distributed); give it, with"
            " --num-processes and --process-id, to one secli train per host.",
            show_default=False,
        ),
    ] = None,
    num_processes: Annotated[
        int, typer.Option(help="Multi-host run: the number of processes (hosts).")
    ] = 1,
    process_id: Annotated[
        int, typer.Option(help="Multi-host run: this process's index, 0 to --num-processes - 1.")
    ] = 0,
) -> None:
    """Train a pipeline's skillset into a run directory.

    The run directory (by default checkpoints/<name>/seed-<S>/, one per
    seed) gets config.yaml, metrics.jsonl and checkpoints/.
    Checkpoints: update 0, every train.checkpoint_every updates and the last
    (the latest train.keep are kept, and update 0).  Ctrl-C or SIGTERM saves
    one and exits 130 or 143; --resume then continues exactly where the run
    stopped.  A NaN or inf metric stops training (exit 3) without saving the
    bad state.  Exit codes: docs/exit-codes.md.
    A multi-host run (--coordinator) needs train.devices=auto and a run
    directory every host sees; process 0 writes the files.

    Example: secli train pipelines/four_rooms_nav.yaml --seed 1 --set train.updates=100
    """
    from secli.run.failures import stop_on_signal

    overrides = _with_seed(overrides, seed)
    where: dict[str, Any] = {"run_dir": run_dir, "resume": resume}
    # From the start a signal only requests a stop (honoured after the imports, the compilation,
    # between updates): one raised inside JAX's import or XLA's compilation can crash the process.
    with policy.on_interrupt("train", pipeline, overrides, where), stop_on_signal() as stop:
        if coordinator is not None:
            from secli.run import distributed

            distributed.initialize(coordinator, num_processes, process_id)
        elif num_processes != 1 or process_id != 0:
            raise UserError("--num-processes and --process-id need --coordinator HOST:PORT")
        from secli.run.train import train

        cfg = _load(pipeline, overrides)
        where["run_dir"] = run_dir = _run_dir(cfg, run_dir, resume)
        stop.check()
        result = train(cfg, run_dir, resume=resume, force=force)
    if process_id == 0:
        printers.print_train(result)


@command
def run(
    pipeline: PipelineArg,
    overrides: SetOpt = None,
    seed: SeedOpt = None,
    run_dir: RunDirOpt = None,
    resume: ResumeOpt = False,
    force: ForceOpt = False,
) -> None:
    """Run the stages the pipeline lists (`stages:`), in order, in one run directory.

    Example: secli run pipelines/four_rooms_nav_smoke.yaml --seed 1
    """
    from secli.run.failures import stop_on_signal

    overrides = _with_seed(overrides, seed)
    where: dict[str, Any] = {"run_dir": run_dir, "resume": resume}

    def report(stage: str, result: Any) -> None:
        where[stage] = result
        print_stage = {
            "train": printers.print_train,
            "eval": printers.print_eval,
            "visualize": printers.print_figures,
        }
        print_stage.get(stage, printers.print_hier)(result)

    # A signal only requests a stop while JAX imports, during training and between stages; a
    # later stage itself is stopped at once (`run_pipeline`).
    with policy.on_interrupt("run", pipeline, overrides, where), stop_on_signal() as stop:
        from secli.run.pipeline import run_pipeline

        cfg = _load(pipeline, overrides)
        where["run_dir"] = run_dir = _run_dir(cfg, run_dir, resume)
        stop.check()
        run_pipeline(cfg, run_dir, resume=resume, force=force, report=report)


@command
def bench(
    pipeline: PipelineArg,
    overrides: SetOpt = None,
    sizes: Annotated[
        list[int] | None,
        typer.Option(
            "--sizes",
            min=1,
            max=1 << 22,  # secli.config.fields.MAX_WIDTH: k times a width of 1
            help="Policy size factors k (hidden widths x k); repeat the option. [default: 1 2 4]",
            show_default=False,
        ),
    ] = None,
    devices: Annotated[
        list[int] | None,
        typer.Option(
            "--devices",
            min=1,
            help="Device counts to time; repeat the option. [default: 1 .. all devices]",
            show_default=False,
        ),
    ] = None,
    repeats: Annotated[int, typer.Option(min=1, help="Timed updates per setting.")] = 5,
    out: OutFilesOpt = None,
    json_output: JsonOpt = False,
) -> None:
    """Time one training update at several policy sizes and device counts.

    Prints the compile time, the median ms per update of --repeats updates,
    the time and |π| ratios against the smallest size, and (Skillset
    Empowerment) the update's FLOP/s against this machine's measured
    float32 matmul throughput (a markdown table; --json: the result as
    JSON; --out: also write it, FILE.md or FILE.json).  Run it alone on the
    machine.

    Example: secli bench pipelines/four_rooms_nav_quick.yaml --sizes 1 --sizes 4
    """
    import json

    import jax

    from secli.run.bench import bench as run_bench
    from secli.run.bench import to_markdown

    counts = devices or list(range(1, len(jax.devices()) + 1))
    result = run_bench(
        str(pipeline), overrides or [], sizes or [1, 2, 4], counts, repeats, log=lambda r: None
    )
    as_json = json.dumps(result, indent=1) + "\n"
    if json_output:
        typer.echo(as_json, nl=False)
    else:
        typer.echo(to_markdown(result))
    for path in out or []:
        path.write_text(as_json if is_json(path) else to_markdown(result), encoding="utf-8")


def _with_seed(overrides: list[str] | None, seed: int | None) -> list[str]:
    """The --set overrides, with --seed S as one more `seed=S`; both at once is refused."""
    overrides = list(overrides or [])
    if seed is not None:
        given = [o for o in overrides if o.partition("=")[0].strip() == "seed"]
        if given:
            raise UserError(f"--seed {seed} and --set {given[-1]} both give the seed; give one")
        overrides.append(f"seed={seed}")
    return overrides


def _load(pipeline: Path, overrides: list[str]) -> Any:
    """The validated config; the notice of a method switched by --set goes to stderr."""
    from secli.config import load_pipeline

    return load_pipeline(
        pipeline, overrides, note=lambda line: typer.echo(f"secli: note: {line}", err=True)
    )


def _run_dir(cfg: Any, run_dir: Path | None, resume: bool) -> Path:
    """--run-dir, else the default checkpoints/<name>/seed-<S>/; a --resume of a run that is
    only in the earlier default, checkpoints/<name>/, is told to name it."""
    from secli.run.run_dir import CONFIG, default_run_dir

    if run_dir is not None:
        return run_dir
    run_dir = default_run_dir(cfg)
    old = run_dir.parent
    if resume and not run_dir.exists() and (old / CONFIG).is_file():
        raise UserError(
            f"{run_dir}: no run to resume; {old} holds a run of the earlier layout"
            f" (checkpoints/<name>/): pass --run-dir {old}"
        )
    return run_dir


@command(name="pipelines")
def pipelines_() -> None:
    """List the shipped pipelines: name, domain, method, training length, what each is for.

    A name runs as a path does, from any folder: `secli run NAME`, `secli train NAME`, and
    every command that takes a pipeline.

    Example: secli pipelines
    """
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    from secli.config import load_pipeline
    from secli.config.shipped import shipped

    table = Table(title="secli shipped pipelines")
    for column in ("name", "env", "method", "updates", "about"):
        table.add_column(column, no_wrap=column == "name")
    for name, path in shipped().items():
        first = _first_sentence(path.read_text(encoding="utf-8"))
        try:
            cfg = load_pipeline(path)
        except UserError as e:  # an env whose extra is missing still lists
            table.add_row(name, "", "", "", escape(f"{first} [cannot load: {e}]"))
            continue
        table.add_row(name, cfg.env.id, cfg.method.id, str(cfg.train.updates), escape(first))
    Console().print(table)


def _first_sentence(text: str) -> str:
    """The first sentence of a pipeline file's header comment."""
    words = []
    for line in text.splitlines():
        if not line.startswith("#") or not line.strip("# "):
            break
        words.append(line.strip("# "))
    header = " ".join(words)
    end = header.find(". ")
    return header if end < 0 else header[: end + 1]
