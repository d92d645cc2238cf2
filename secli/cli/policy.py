"""What a failure becomes: the JAX environment checked before JAX starts, the exit code of a
file-system error, and the one `interrupted ...` line of a stopped command."""

from __future__ import annotations

import contextlib
import errno
import os
import shlex
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import typer

from secli.errors import ExitCode, UserError, signal_exit_code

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


interrupt_said: list[str] = []  # the `interrupted ...` line printed, if one was


def say_interrupted(line: str, signal_name: str | None) -> typer.Exit:
    """Print `line` (one `interrupted ...` line) to stderr; the Exit of `signal_name`'s code."""
    typer.echo(line, err=True)
    interrupt_said.append(line)
    return typer.Exit(signal_exit_code(signal_name))


@contextlib.contextmanager
def on_interrupt(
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
        raise say_interrupted(line, signal_name) from None
    except Exception as e:
        from secli.run.train import Interrupted

        if not isinstance(e, Interrupted):
            raise
        saved = "checkpoint saved" if e.saved else e.why_not
        line = f"interrupted at update {e.update}; {saved}; resume with: {again()}"
        raise say_interrupted(line, e.signal) from None
