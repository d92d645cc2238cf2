"""What a failure becomes: the JAX environment checked before JAX starts, the exit code of a
file-system error, and the one `interrupted ...` line of a stopped command."""

from __future__ import annotations

import contextlib
import errno
import os
import re
import shlex
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import typer

from secli.errors import ExitCode, UserError, signal_exit_code
from secli.run import failures

_JAX_PLATFORMS = {"cpu", "cuda", "gpu", "rocm", "tpu", "metal", "METAL"}


def check_jax_environment() -> None:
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
    problem = _xla_flags_problem() if flags.strip() else None
    if problem is not None:
        raise UserError(f"XLA_FLAGS={flags!r}: XLA refuses it ({problem}); fix or unset XLA_FLAGS")


# Parses XLA_FLAGS as XLA does (a CompileOptions reads them), without starting a backend.
_XLA_PARSE = "import jaxlib._jax as x; x.CompileOptions()"
# An error or fatal line of XLA's log, e.g. "F1225 08:11:17.116356   17727 file.cc:234] what".
_XLA_LOG = re.compile(r"^[EF]\d{4} \S+\s+\d+ \S+\] (.+)$", re.MULTILINE)


def _xla_flags_problem() -> str | None:
    """What XLA says of XLA_FLAGS if it refuses them (an unknown flag, a value it cannot read):
    the first error line of a child process that parses them, since XLA ends the process that
    does with its own fatal line (about 0.3 s, only when XLA_FLAGS is set).  None if the flags
    parse, or if the child fails otherwise (another jaxlib: JAX then says what is wrong)."""
    try:
        child = subprocess.run(
            [sys.executable, "-c", _XLA_PARSE],
            capture_output=True,
            text=True,
            timeout=120,
            env={**os.environ, "TF_CPP_MIN_LOG_LEVEL": "0"},
        )
    except (OSError, subprocess.SubprocessError):
        return None
    said = _XLA_LOG.search(child.stderr) if child.returncode != 0 else None
    return said.group(1).strip() if said else None


def from_jax_backend_start(error: BaseException) -> bool:
    """Whether `error` came from JAX starting its backends (e.g. JAX_PLATFORMS=cuda without a
    GPU): a frame of jax's xla_bridge in its traceback."""
    tb = error.__traceback__
    while tb is not None:
        if tb.tb_frame.f_code.co_filename.endswith(os.path.join("jax", "_src", "xla_bridge.py")):
            return True
        tb = tb.tb_next
    return False


def jax_env() -> str:
    """Advice on the variables that choose JAX's backend, with their values."""
    set_ = [f"{k}={os.environ[k]!r}" for k in ("JAX_PLATFORMS", "XLA_FLAGS") if k in os.environ]
    if not set_:
        return "check the JAX installation (docs: installing JAX for your accelerator)"
    return f"check {' and '.join(set_)} (unset to use the CPU)"


def os_error_code(error: OSError) -> ExitCode:
    """A write the disk refused (full, read-only, no permission, I/O error): `ExitCode.DISK`;
    any other file-system error is a bad path: `ExitCode.USAGE`."""
    cannot_write = (errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM, errno.EIO)
    return ExitCode.DISK if error.errno in cannot_write else ExitCode.USAGE


def interrupt_signal(interrupt: KeyboardInterrupt) -> str | None:
    """The signal a KeyboardInterrupt stands for ("SIGINT", "SIGTERM"; None: a plain Ctrl-C)."""
    name = interrupt.args[0] if interrupt.args else None
    return name if isinstance(name, str) else None


def say_interrupted(line: str, signal_name: str | None) -> typer.Exit:
    """Print `line` (the one `interrupted ...` line) to stderr; the Exit of `signal_name`'s code."""
    code = signal_exit_code(signal_name)
    failures.say(line, code)
    return typer.Exit(code)


@contextlib.contextmanager
def on_interrupt(
    name: str, pipeline: Path, overrides: list[str] | None, where: dict[str, Any]
) -> Iterator[None]:
    """Turn Ctrl-C or SIGTERM into one line on stderr (with the command that continues) and exit
    code 130 or 143; a second signal that stops the command at once says it too.  `where`: the
    run directory ("run_dir", once known) and the results of the stages that finished, by name
    (`secli run`)."""

    def again() -> str:
        words = ["secli", name, str(pipeline), *(f"--set={o}" for o in overrides or [])]
        if where.get("run_dir") is not None:
            words += ["--run-dir", str(where["run_dir"])]
        return shlex.join([*words, "--resume"])

    def at_once() -> str:
        if "train" in where:
            return f"continue with: {again()}"
        if where.get("run_dir") is not None and _holds_a_checkpoint(Path(where["run_dir"])):
            return f"resume with: {again()}"
        return "nothing saved; the same command starts the run afresh"

    try:
        with failures.advising(at_once):
            yield
    except KeyboardInterrupt as e:
        if "train" in where:
            line = (
                f"interrupted after training to update {where['train'].update} (saved), before"
                f" the remaining stages finished; continue with: {again()}"
            )
        elif where.get("resume"):
            line = "interrupted before training resumed; the run is as it was"
        else:
            line = "interrupted before training started; nothing saved"
        raise say_interrupted(line, interrupt_signal(e)) from None
    except Exception as e:
        from secli.run.train import Interrupted

        if not isinstance(e, Interrupted):
            raise
        saved = "checkpoint saved" if e.saved else e.why_not
        line = f"interrupted at update {e.update}; {saved}; resume with: {again()}"
        raise say_interrupted(line, e.signal) from None


def _holds_a_checkpoint(run_dir: Path) -> bool:
    """Whether `run_dir/checkpoints/` holds a finished step folder (`secli.run.run_dir`, which
    imports JAX: this runs on the thread of a stop at once, which must import nothing)."""
    with contextlib.suppress(OSError):
        return any(name.isdigit() for name in os.listdir(run_dir / "checkpoints"))
    return False
