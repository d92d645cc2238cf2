"""The `secli` command line.

Heavy libraries (JAX, orbax, matplotlib, and the env modules that import them) are imported inside
commands only, so `secli --help` stays fast.  To add a command, write a function decorated with
`@command`: its docstring is the help (end it with an example), a `UserError` it raises becomes
one `secli: error: ...` line on stderr with exit code 2, and so does an `OSError` (a full or
read-only disk): work finished before it (checkpoints, printed results) is kept.
"""

from __future__ import annotations

import contextlib
import errno
import functools
import importlib.util
import logging
import math
import os
import shlex
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Annotated, Any

import typer
import typer.core

from secli.errors import ExitCode, UserError, signal_exit_code

app = typer.Typer(
    name="secli",
    help="Skillset Empowerment research toolkit: validate, train and evaluate pipelines.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
)

# Typer 0.29's rich help prints `<bool>` beside a flag, which takes no value: show none.
_display_type_rich = typer.core.TyperOption.display_type_rich
typer.core.TyperOption.display_type_rich = lambda self, ctx: (  # type: ignore[method-assign]
    None if self.is_flag and self.metavar is None else _display_type_rich(self, ctx)
)


def _version(show: bool) -> None:
    """Print secli's version and JAX's (from the installed metadata: no import) and exit."""
    if not show:
        return
    from importlib.metadata import PackageNotFoundError, version

    def installed(dist: str) -> str:
        try:
            return version(dist)
        except PackageNotFoundError:
            return "not installed"

    typer.echo(f"secli {installed('secli')} (jax {installed('jax')})")
    raise typer.Exit()


@app.callback()
def _main(
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_version, is_eager=True, help="Print the version and exit."
        ),
    ] = False,
) -> None:
    """Skillset Empowerment research toolkit: validate, train and evaluate pipelines."""


PipelineArg = Annotated[Path, typer.Argument(help="Pipeline YAML file.", show_default=False)]
SetOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        "-s",
        metavar="KEY=VALUE",
        help="Override a config key (dotted path; VALUE is YAML). Repeatable.",
        show_default=False,
    ),
]
RunDirOpt = Annotated[
    Path | None,
    typer.Option(
        help=r"Run directory (what --resume continues) \[default: checkpoints/<name>/seed-<S>/].",
        show_default=False,
    ),
]
SeedOpt = Annotated[
    int | None,
    typer.Option(
        min=0,
        help=r"Master random seed, the same as --set seed=S (not both) \[default: the file's].",
        show_default=False,
    ),
]
JsonOpt = Annotated[
    bool, typer.Option("--json", help="Print the result as JSON on stdout instead of a table.")
]
OutFilesOpt = Annotated[
    list[Path] | None,
    typer.Option(
        "--out",
        metavar="FILE",
        help="Also write the result to FILE: JSON if it ends in .json, else markdown. Repeatable.",
        show_default=False,
    ),
]
ResumeOpt = Annotated[
    bool,
    typer.Option(
        "--resume",
        help="Continue the run in the run directory from its latest checkpoint (same seed, env"
        " and method; train, eval, visualize, hier_policy and stages may change).",
    ),
]
RecordOpt = Annotated[
    Path | None,
    typer.Option(
        metavar="FILE",
        help="Also append the result as one JSON line to this records file"
        " (secli.run.result_records; checked before anything runs).",
        show_default=False,
    ),
]
ForceOpt = Annotated[
    bool,
    typer.Option(
        "--force",
        help="Start over: delete what a secli run wrote there first (its config.yaml,"
        " metrics.jsonl, eval.jsonl, checkpoints, figures and hier results); refuses, naming"
        " the file, if anything else is there.",
    ),
]


def command(fn: Callable[..., Any] | None = None, *, name: str | None = None) -> Any:
    """Register `fn` as a command (named `name`, default the function's name); a `UserError` from
    it becomes one line on stderr and its exit code (`secli.errors.ExitCode`), and so do an
    `OSError` and a JAX backend that cannot start.  Use as `@command` or `@command(name="eval")`."""
    if fn is None:
        return functools.partial(command, name=name)

    @functools.wraps(fn)
    def run(*args: Any, **kwargs: Any) -> Any:
        # Library log lines (orbax's, via absl) would precede secli's own one-line messages.
        logging.getLogger("absl").setLevel(logging.CRITICAL)
        try:
            _check_jax_environment()
            return fn(*args, **kwargs)
        except UserError as e:
            typer.echo(f"secli: error: {e}", err=True)
            raise typer.Exit(e.code) from None
        except KeyboardInterrupt as e:  # train and run say more (`_on_interrupt`)
            name = e.args[0] if e.args and isinstance(e.args[0], str) else None
            raise _say_interrupted("interrupted", name) from None
        except OSError as e:  # a full or read-only disk, a file where a folder should be
            where = f"{e.filename}: " if e.filename else ""
            typer.echo(f"secli: error: {where}{e.strerror or e}", err=True)
            raise typer.Exit(_os_error_code(e)) from None
        except Exception as e:
            if not _from_jax_backend_start(e):
                raise
            problem = (str(e).strip().splitlines() or [type(e).__name__])[0][:200]
            message = f"JAX cannot start a backend ({problem}); {_jax_env()}"
            typer.echo(f"secli: error: {message}", err=True)
            raise typer.Exit(ExitCode.USAGE) from None

    return app.command(name=name)(run)


_JAX_PLATFORMS = {"cpu", "cuda", "gpu", "rocm", "tpu", "metal", "METAL"}


def _check_jax_environment() -> None:
    """`UserError` naming the variable if JAX_PLATFORMS or XLA_FLAGS cannot work; checked before
    JAX is imported, since XLA aborts the process on a malformed XLA_FLAGS."""
    platforms = os.environ.get("JAX_PLATFORMS", "")
    unknown = [p for p in platforms.split(",") if p.strip() and p.strip() not in _JAX_PLATFORMS]
    if unknown:
        raise UserError(
            f"JAX_PLATFORMS={platforms!r}: unknown platform {unknown[0]!r}; use one or more of"
            f" {', '.join(sorted(_JAX_PLATFORMS - {'METAL'}))}, comma-separated, or unset it"
        )
    flags = os.environ.get("XLA_FLAGS", "")
    for token in flags.split():
        if not token.startswith("--") and not Path(token).is_file():
            raise UserError(
                f"XLA_FLAGS={flags!r}: {token!r} is neither a flag (--xla_...=VALUE) nor a flag"
                " file; fix or unset XLA_FLAGS"
            )
        flag, _, value = token.partition("=")
        if flag == "--xla_force_host_platform_device_count" and not (
            value.isdigit() and int(value) >= 1
        ):
            raise UserError(
                f"XLA_FLAGS={flags!r}: --xla_force_host_platform_device_count needs a whole number"
                f" of devices >= 1, not {value!r}"
            )


def _from_jax_backend_start(error: BaseException) -> bool:
    """Whether `error` came from JAX starting its backends (e.g. JAX_PLATFORMS=cuda without a
    GPU): a frame of jax's xla_bridge in its traceback."""
    tb = error.__traceback__
    while tb is not None:
        if tb.tb_frame.f_code.co_filename.endswith(os.path.join("jax", "_src", "xla_bridge.py")):
            return True
        tb = tb.tb_next
    return False


def _jax_env() -> str:
    """Advice on the variables that choose JAX's backend, with their values."""
    set_ = [f"{k}={os.environ[k]!r}" for k in ("JAX_PLATFORMS", "XLA_FLAGS") if k in os.environ]
    if not set_:
        return "check the JAX installation (docs: installing JAX for your accelerator)"
    return f"check {' and '.join(set_)} (unset to use the CPU)"


def _os_error_code(error: OSError) -> ExitCode:
    """A write the disk refused (full, read-only, no permission, I/O error): `ExitCode.DISK`;
    any other file-system error is a bad path: `ExitCode.USAGE`."""
    cannot_write = (errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM, errno.EIO)
    return ExitCode.DISK if error.errno in cannot_write else ExitCode.USAGE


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
    with _on_interrupt("train", pipeline, overrides, where), stop_on_signal() as stop:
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
        _print_train(result)


@command(name="eval")
def eval_(
    checkpoint: Annotated[
        Path,
        typer.Argument(
            help="Run directory (its latest checkpoint) or a checkpoint folder RUN/checkpoints/N.",
            show_default=False,
        ),
    ],
    step: Annotated[
        int | None, typer.Option(help="Evaluate the checkpoint of this update.", show_default=False)
    ] = None,
    samples: Annotated[
        int | None,
        typer.Option(
            min=16,
            help=r"Skills per repeat \[default: the run's eval.samples].",
            show_default=False,
        ),
    ] = None,
    repeats: Annotated[
        int | None,
        typer.Option(
            min=1,
            help=r"Independent repeats \[default: the run's eval.repeats].",
            show_default=False,
        ),
    ] = None,
    seed: Annotated[int, typer.Option(min=0, help="Evaluation random seed.")] = 0,
    json_output: Annotated[
        bool, typer.Option("--json", help="Print one JSON object instead of the summary.")
    ] = False,
    export: Annotated[
        Path | None,
        typer.Option(
            "--export-samples",
            metavar="FILE.npz",
            help="Also write rollouts of the skillset to this .npz (keys below).",
            show_default=False,
        ),
    ] = None,
    rep_skills: Annotated[int, typer.Option(min=1, help="Skills M in rep_z / rep_state_n.")] = 64,
    rep_rollouts: Annotated[
        int, typer.Option(min=1, help="Rollouts K of each of them in rep_state_n.")
    ] = 32,
) -> None:
    """Measure a checkpoint's skillset size in nats (held-out; docs/evaluation.md).

    Reports Ĩ(Z; S_n) as mean ± stderr over repeats, e^Ĩ, φ, H(Z), the
    training-time bound and the estimator's no-information reading, and
    appends the result to RUN/eval.jsonl.

    --export-samples writes an .npz with keys:
    z [N, d], obs_n [N, obs], state_n [N, underlying]: N = --samples i.i.d.
    skills; rep_z [M, d], rep_state_n [M, K, underlying]: M = --rep-skills
    skills rolled out K = --rep-rollouts times each; phi, mi_nats: scalars.

    Example: secli eval checkpoints/four_rooms_nav/seed-0 --step 500 --json
    """
    import json

    from secli.run.evaluate import evaluate_run

    evaluate_run(
        checkpoint,
        step=step,
        samples=samples,
        repeats=repeats,
        seed=seed,
        export=export,
        rep_skills=rep_skills,
        rep_rollouts=rep_rollouts,
        show=lambda record: typer.echo(json.dumps(record)) if json_output else _print_eval(record),
    )


@command
def visualize(
    run_dir: Annotated[
        Path,
        typer.Argument(
            help="Run directory (its latest checkpoint) or a checkpoint folder RUN/checkpoints/N.",
            show_default=False,
        ),
    ],
    out: Annotated[
        Path | None,
        typer.Option(help=r"Output folder \[default: RUN_DIR/figures/].", show_default=False),
    ] = None,
    untrained: Annotated[
        bool,
        typer.Option(
            "--untrained", help="Draw the skillset of update 0 (files named *_untrained.png)."
        ),
    ] = False,
    skills: Annotated[
        int | None,
        typer.Option(
            min=1,
            help=r"Skills in h_sn.png \[default: the run's visualize.skills].",
            show_default=False,
        ),
    ] = None,
    seed: Annotated[int, typer.Option(min=0, help="Random seed of the rollouts.")] = 0,
) -> None:
    """Draw the paper's entropy figures of a run's skillset as PNG files.

    h_sn.png (H(S_n): skill-terminating states of many skills), h_sn_given_z.png
    (H(S_n|Z): 4 skills x 12 rollouts), h_z.png (H(Z), H(Z|S_n): the skill cube
    and posterior samples), curve.png (training curves), rollout.png (QR
    domains: observations along one skill) and before_after.png (update 0 vs
    now).  Prints the paths written.

    Example: secli visualize checkpoints/four_rooms_nav_quick/seed-0 --untrained
    """
    from secli.run.visualize import visualize_run

    _print_figures(visualize_run(run_dir, out=out, untrained=untrained, skills=skills, seed=seed))


@command(name="hier-policy")
def hier_policy(
    run_dir: Annotated[
        Path, typer.Argument(help="Run directory with a trained skillset.", show_default=False)
    ],
    task: Annotated[
        str | None,
        typer.Option(
            help=r"Downstream task, TASK or ENV:TASK \[default: the run's hier_policy.task];"
            " a name that is not one of the run's domain's tasks is refused with their list"
            " (secli.core.tasks).",
            show_default=False,
        ),
    ] = None,
    iterations: Annotated[
        int | None,
        typer.Option(
            min=1,
            help=r"PPO iterations per agent \[default: the run's hier_policy.iterations].",
            show_default=False,
        ),
    ] = None,
    seed: Annotated[
        list[int] | None,
        typer.Option(
            min=0,
            metavar="SEED",
            help=r"PPO seed of the agents; repeat it (--seed 0 --seed 1 --seed 2) to train each"
            r" agent once per seed and report the mean \[default: 0].",
            show_default=False,
        ),
    ] = None,
    vic: Annotated[
        Path | None,
        typer.Option(
            help="A VIC run directory of the same domain: adds an agent over its skillset.",
            show_default=False,
        ),
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option(help=r"Output folder \[default: RUN_DIR/hier/<task>/].", show_default=False),
    ] = None,
    record: RecordOpt = None,
    force: Annotated[
        bool,
        typer.Option(
            "--force",
            help="Replace an earlier result in the output folder (refused without it, before"
            " anything trains).",
        ),
    ] = False,
) -> None:
    """Train a hierarchical agent whose actions are the run's skills (appendix E).

    Trains PPO agents on the task for the same number of primitive environment
    steps: over the latest skillset, over the untrained (update 0) skillset,
    over a VIC run's skillset (with --vic), and a flat agent on primitive
    actions.  Writes summary.json (final success rates and returns, training
    curves; means over the seeds and per seed), curves.png and the agents'
    parameters (orbax) into the output folder.

    Example: secli hier-policy checkpoints/four_rooms_nav_quick/seed-0 --seed 0 --seed 1 --seed 2
    """
    from secli.run import result_records
    from secli.run.hier_policy import hier_policy_run

    seeds = seed or [0]
    _check_records_file(record)
    summary = hier_policy_run(
        run_dir, task=task, iterations=iterations, seed=seeds, vic=vic, out=out, force=force
    )
    _print_hier(summary)
    if record is not None:
        task_name = summary["task"].split(":")[1]
        options = [f"--task {task_name}", f"--iterations {summary['iterations']}"]
        options += [f"--seed {s}" for s in seeds] + ([f"--vic {vic}"] if vic else [])
        command = f"secli hier-policy {run_dir} {' '.join(options)}"
        result_records.append(record, result_records.hier_record(summary, command))
        typer.echo(f"  recorded: {record}")


def _check_records_file(record: Path | None) -> None:
    """A records file the result can be appended to: a `UserError` naming it before any work."""
    from secli.run import result_records

    if record is None:
        return
    if record.exists() and not record.is_file():
        raise UserError(f"--record {record}: not a file; give a .jsonl file path")
    result_records.read(record)  # a file that is not records is named, with its line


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
        printers = {"train": _print_train, "eval": _print_eval, "visualize": _print_figures}
        printers.get(stage, _print_hier)(result)

    with _on_interrupt("run", pipeline, overrides, where):
        with stop_on_signal() as stop:  # a signal while JAX imports stops after it, cleanly
            from secli.run.pipeline import run_pipeline

            cfg = _load(pipeline, overrides)
            where["run_dir"] = run_dir = _run_dir(cfg, run_dir, resume)
            stop.check()
        run_pipeline(cfg, run_dir, resume=resume, force=force, report=report)


@command
def report(
    run_dirs: Annotated[
        list[Path],
        typer.Argument(
            help="Evaluated run directories, or folders of them (e.g. checkpoints/ or"
            " checkpoints/<name>/).",
            show_default=False,
        ),
    ],
    out: OutFilesOpt = None,
    json_output: JsonOpt = False,
) -> None:
    """Tabulate evaluated runs like the paper's Table 1: Ĩ in nats per domain and method.

    Each run counts with its latest evaluation in eval.jsonl (run `secli
    eval` first).  A path without config.yaml stands for the runs in it or
    one level further down (checkpoints/ or checkpoints/<name>/ of the
    default checkpoints/<name>/seed-<S>/).  Runs are grouped by domain
    (env.id) and method (method.id; `skillset_empowerment (current)` for
    posterior: current): the interquartile mean over runs with its 95 %
    stratified-bootstrap interval, every run's value (a run that collapsed
    to the no-information value is marked and left out of the estimate),
    the paper's figure in brackets; then per domain the no-information
    reading, mean updates, and the probability of improvement of Skillset
    Empowerment over VIC and over its eq. 7 ablation.
    --json prints the groups as JSON instead; --out writes the table (FILE.md)
    or the JSON (FILE.json).

    Example: secli report checkpoints/ --out table1.md --out table1.json
    """
    import json

    from rich.console import Console

    from secli.run import report as rp

    groups = rp.aggregate(rp.collect(run_dirs))
    as_json = json.dumps(rp.to_records(groups), indent=2) + "\n"
    if json_output:
        typer.echo(as_json, nl=False)
    else:
        console = Console()
        console.print(rp.to_table(groups))
        for line in rp.notes(groups):
            console.print(line, markup=False, highlight=False)
    for path in out or []:
        path.write_text(as_json if _is_json(path) else rp.to_markdown(groups), encoding="utf-8")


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


@contextlib.contextmanager
def _on_interrupt(
    name: str, pipeline: Path, overrides: list[str] | None, where: dict[str, Any]
) -> Iterator[None]:
    """Turn Ctrl-C or SIGTERM into one line on stderr (with the command that continues) and exit
    code 130 or 143.  `where`: the run directory ("run_dir", once known) and the results of the
    stages that finished, by name (`secli run`)."""

    def again() -> str:
        words = ["secli", name, str(pipeline), *(f"--set={o}" for o in overrides or [])]
        if where.get("run_dir") is not None:
            words += ["--run-dir", str(where["run_dir"])]
        return shlex.join([*words, "--resume"])

    try:
        yield
    except KeyboardInterrupt as e:
        signal_name = e.args[0] if e.args and isinstance(e.args[0], str) else None
        if "train" in where:
            line = (
                f"interrupted after training to update {where['train'].update} (saved), before"
                f" the remaining stages finished; continue with: {again()}"
            )
        elif where.get("resume"):
            line = "interrupted before training resumed; the run is as it was"
        else:
            line = "interrupted before training started; nothing saved"
        raise _say_interrupted(line, signal_name) from None
    except Exception as e:
        from secli.run.train import Interrupted

        if not isinstance(e, Interrupted):
            raise
        saved = "checkpoint saved" if e.saved else e.why_not
        line = f"interrupted at update {e.update}; {saved}; resume with: {again()}"
        raise _say_interrupted(line, e.signal) from None


def _print_train(result: Any) -> None:
    if result.trained:
        limit = "train.minutes reached, " if result.update < result.updates else ""
        typer.echo(
            f"trained to update {result.update}/{result.updates} ({limit}{result.wall_s:.1f} s of"
            f" training in all); evaluate with: secli eval {shlex.quote(str(result.run_dir))}"
        )


def _print_eval(r: dict[str, Any]) -> None:
    d = r["skill_dim"]
    bound = (
        f"{r['train_bound_nats']:.3f} nats (mi_train logged at update {r['train_bound_update']})"
        if r["train_bound_nats"] is not None
        else "none logged at or before this update"
    )
    lines = [
        f"{r['name']} at update {r['update']} ({r['checkpoint']})",
        f"  skillset size   {r['mi_nats']:.3f} ± {r['mi_stderr']:.3f} nats  (held-out; mean ±"
        f" stderr over {r['repeats']} repeats × {r['samples']} samples)",
        f"                  ≈ {r['skills_approx']:.1f} distinguishable skills (e^MI);"
        f" posterior: {r['posterior_net']}",
        f"  underlying      {r['mi_underlying_nats']:.3f} ± {r['mi_underlying_stderr']:.3f} nats"
        "  (the same protocol, posterior on the underlying state s_n)",
        f"  phi             {r['phi']:.4f}  (skills z in [-{math.exp(r['phi']):.3g},"
        f" {math.exp(r['phi']):.3g}]^{d})",
        f"  H(Z)            {r['h_z_nats']:.3f} nats",
        f"  training bound  {bound}",
        f"  no information  {r['no_information_nats']:.3f} nats: what this estimator reads for a"
        f" skillset whose s_n tells nothing about z (a Gaussian posterior fitted to uniform"
        f" skills loses {-r['no_information_nats'] / d:.3f} nats per dimension, d = {d})",
    ]
    if r["export"]:
        lines.append(f"  samples         written to {r['export']}")
    typer.echo("\n".join(lines))


@command
def bench(
    pipeline: PipelineArg,
    overrides: SetOpt = None,
    sizes: Annotated[
        list[int] | None,
        typer.Option(
            "--sizes",
            min=1,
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
        path.write_text(as_json if _is_json(path) else to_markdown(result), encoding="utf-8")


def _is_json(path: Path) -> bool:
    """Whether an --out FILE is written as JSON (FILE.json) rather than markdown."""
    return path.suffix.lower() == ".json"


def _listed(values: list[str] | None) -> list[str] | None:
    """A repeatable option whose values may also be comma lists: "a,b" "c" -> [a, b, c]."""
    items = [v.strip() for value in values or [] for v in value.split(",") if v.strip()]
    return items or None


@command
def reproduce(
    out: Annotated[
        Path,
        typer.Option(
            "--out",
            metavar="DIR",
            help="Folder for the runs, records and table1.md.",
            show_default=False,
        ),
    ],
    budget: Annotated[
        str,
        typer.Option(
            metavar="NAME", help="Named budget: quick (Table 1), converged, or smoke (minutes)."
        ),
    ] = "quick",
    domains: Annotated[
        list[str] | None,
        typer.Option(
            "--domains",
            metavar="D",
            help="Domains (env ids), repeatable or a comma list."
            r" \[default: all of the budget's]",
            show_default=False,
        ),
    ] = None,
    methods: Annotated[
        list[str] | None,
        typer.Option(
            "--methods",
            metavar="M",
            help="Methods: skillset_empowerment, skillset_empowerment_eq7 (the eq. 7 ablation),"
            r" vic, gcrl, rig; repeatable or a comma list. \[default: all of the budget's]",
            show_default=False,
        ),
    ] = None,
    seeds: Annotated[
        list[str] | None,
        typer.Option(
            "--seeds",
            metavar="S",
            help=r"Seeds, repeatable or a comma list. \[default: 0,1,2]",
            show_default=False,
        ),
    ] = None,
) -> None:
    """Reproduce Table 1 (or part of it) into a folder of your own.

    Trains every (domain, method, seed) run of the budget that DIR does not
    yet hold, scores its latest checkpoint with the evaluation protocol,
    appends one record per run to DIR/records/<budget>.jsonl (with the
    resolved config, the secli version and commit, jax and jaxlib, device
    and machine) and renders DIR/table1.md with the shipped figures and the
    paper's beside yours.  Run the same command again to continue after an
    interruption.  Budgets (wall clock on a 2-core laptop-class CPU): quick,
    about 3 h per seed; converged, about 4.5 h per seed; smoke, a few
    minutes (12 runs of 20 updates).

    Example: secli reproduce --domains four_rooms_nav --methods gcrl --seeds 0 --out repro/
    """
    from rich.console import Console

    from secli.run.reproduce import reproduce as run_reproduce
    from secli.run.train import Interrupted

    try:
        seed_list = [int(s) for s in _listed(seeds) or []] or None
    except ValueError:
        raise UserError(
            f"--seeds {','.join(seeds or [])}: not integers, e.g. --seeds 0,1,2"
        ) from None
    chosen = [("--domains", domains), ("--methods", methods), ("--seeds", seeds)]
    again = ["secli", "reproduce", "--budget", budget, "--out", str(out)]
    again = shlex.join([*again, *(a for o, v in chosen if v for a in (o, ",".join(v)))])
    try:
        table = run_reproduce(
            out,
            budget,
            _listed(domains),
            _listed(methods),
            seed_list,
            log=typer.echo,
            console=Console(),
        )
    except Interrupted as e:
        saved = "checkpoint saved" if e.saved else e.why_not
        typer.echo(f"interrupted at update {e.update}; {saved}; continue with: {again}", err=True)
        raise typer.Exit(130) from None
    typer.echo(table.read_text(encoding="utf-8"))
    typer.echo(f"written: {table}")


def _print_figures(paths: list[Path]) -> None:
    typer.echo("\n".join(str(p) for p in paths))


def _print_hier(s: dict[str, Any]) -> None:
    lines = [
        f"{s['task']} over {s['run_dir']} (skillset update {s['update']}),"
        f" {s['primitive_steps']} primitive steps per agent"
        + (f", mean of seeds {', '.join(map(str, s['seeds']))}:" if len(s["seeds"]) > 1 else ":")
    ]
    lines += [
        f"  {name:<10} success {a['success']:.3f}  return {a['return']:.3f}"
        for name, a in s["agents"].items()
    ]
    lines.append(f"  written: {s['summary']}, {s['figure']}")
    typer.echo("\n".join(lines))


@command
def reach(
    run_dir: Annotated[
        Path,
        typer.Argument(
            help="Run directory (its latest checkpoint) or a checkpoint folder RUN/checkpoints/N.",
            show_default=False,
        ),
    ],
    goals: Annotated[int, typer.Option(min=1, help="Goals drawn from the goal space.")] = 1000,
    seed: Annotated[int, typer.Option(min=0, help="Random seed of goals and rollouts.")] = 0,
    step: Annotated[
        int | None, typer.Option(help="Use the checkpoint of this update.", show_default=False)
    ] = None,
    oracle_skills: Annotated[
        int, typer.Option(min=1, help="Skills M the oracle picks from, per goal.")
    ] = 1024,
    oracle_rollouts: Annotated[
        int, typer.Option(min=1, help="Rollouts R of each of the oracle's skills.")
    ] = 8,
    json_output: Annotated[
        bool, typer.Option("--json", help="Print one JSON object instead of the summary.")
    ] = False,
    record: RecordOpt = None,
) -> None:
    """Zero-shot goal reaching: goals mapped to skills, executed once each.

    Draws --goals goals from the domain's goal space, maps each to a skill
    and runs it for n steps from the start (action and environment noise
    included); reports the success rate (within the goal space's tolerance)
    and mean distance of: the method's own map (training posterior; GCRL:
    its goal-conditioned policy), a fresh posterior q(z | goal) fitted to
    the skillset's rollouts, random skills, and an oracle (per goal the best
    of M skills, each rolled out R times).  success_rate is the method's own
    map where it has one, else the fresh posterior's.  An environment
    without a goal space (Env.goal_space) is refused.

    Example: secli reach checkpoints/four_rooms_nav_quick/seed-0 --goals 1000 --json
    """
    import json

    from secli.run import result_records
    from secli.run.reach import reach_run

    _check_records_file(record)
    r = reach_run(
        run_dir,
        step=step,
        goals=goals,
        seed=seed,
        oracle_skills=oracle_skills,
        oracle_rollouts=oracle_rollouts,
    )
    if json_output:
        typer.echo(json.dumps(r))
    else:
        _print_reach(r)
    if record is not None:
        options = f"--goals {goals} --seed {seed}" + (f" --step {step}" if step is not None else "")
        command = f"secli reach {run_dir} {options} --json"
        where = Path(r["checkpoint"]).parents[1]  # the run directory
        result_records.append(record, result_records.reach_record(r, where, command))
        if not json_output:
            typer.echo(f"  recorded: {record}")


def _print_reach(r: dict[str, Any]) -> None:
    def row(label: str, rate: float | None, stderr: float | None, distance: float | None) -> str:
        if rate is None:
            return f"  {label:<18} none (the method keeps no map from states to skills)"
        return f"  {label:<18} success {rate:.3f} ± {stderr:.3f}   mean distance {distance:.3f}"

    lines = [
        f"{r['name']} at update {r['update']} ({r['checkpoint']}): {r['goals']} goals,"
        f" reached within {r['tolerance']:g} {r['distance_units']}",
        row(
            "training posterior",
            r["success_rate_training_posterior"],
            r["success_stderr_training_posterior"],
            r["mean_distance_training_posterior"],
        ),
        row(
            "fresh posterior",
            r["success_rate_fresh_posterior"],
            r["success_stderr_fresh_posterior"],
            r["mean_distance_fresh_posterior"],
        ),
        row(
            "random skills",
            r["random_success_rate"],
            r["random_success_stderr"],
            r["random_mean_distance"],
        ),
        row(
            f"oracle ({r['oracle_skills']}x{r['oracle_rollouts']})",
            r["oracle_success_rate"],
            r["oracle_success_stderr"],
            r["oracle_mean_distance"],
        ),
    ]
    if r["training_chooser"]:
        lines.append(f"  training posterior: {r['training_chooser']}")
    typer.echo("\n".join(lines))


def main(argv: list[str] | None = None) -> None:
    """Console-script entry point: runs `argv` (default: the process's arguments).

    A command-line error (an unknown command or option, a value out of range, a missing
    argument, an empty path) is one `secli: error: ...` line on stderr with exit code 2, like a
    `UserError`.  SIGTERM stops a command as Ctrl-C does (exit 143 instead of 130); after either,
    the process exits at once, without the interpreter's teardown, which can crash while XLA's
    threads still run (everything secli writes is closed by then).
    """
    from secli.run.failures import interrupts_named

    with interrupts_named() as received:
        code = _run_app(argv)
    if code in (ExitCode.SIGINT, ExitCode.SIGTERM):
        if not _interrupt_said:  # stopped while Typer parsed: it exits 130 and says nothing
            typer.echo("interrupted while starting; nothing done", err=True)
            code = signal_exit_code(received[-1] if received else None)
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    raise SystemExit(code)


_interrupt_said: list[str] = []  # the `interrupted ...` line printed, if one was


def _say_interrupted(line: str, signal_name: str | None) -> typer.Exit:
    """Print `line` (one `interrupted ...` line) to stderr; the Exit of `signal_name`'s code."""
    typer.echo(line, err=True)
    _interrupt_said.append(line)
    return typer.Exit(signal_exit_code(signal_name))


def _run_app(argv: list[str] | None) -> int:
    """Run the Typer app on `argv`; its exit code."""
    args = sys.argv[1:] if argv is None else argv
    try:
        empty = _empty_argument(args)
        if empty is not None:
            typer.echo(f"secli: error: {empty}: empty value; give a path or value", err=True)
            return ExitCode.USAGE
        code = app(args=args, prog_name="secli", standalone_mode=False)
    except typer.TyperException as e:  # the usage errors of Typer's parser
        if type(e).__name__ != "NoArgsIsHelpError":  # bare `secli` has printed the help
            message = " ".join(e.format_message().split())
            where = getattr(getattr(e, "ctx", None), "command_path", "secli")
            typer.echo(f"secli: error: {message} (see: {where} --help)", err=True)
        code = ExitCode.USAGE
    return int(code or 0)


def _empty_argument(args: list[str]) -> str | None:
    """The option (or "argument") given an empty value, e.g. `--run-dir ""`, which would mean
    the working directory; None if there is none."""
    for i, arg in enumerate(args):
        if arg == "":
            before = args[i - 1] if i and args[i - 1].startswith("--") else "an argument"
            return before
        if arg.startswith("--") and arg.endswith("=") and "=" not in arg[:-1]:
            return arg[:-1]
    return None
