"""What is the user's stays the user's; records paste back; failures say where and leave nothing.

Every test runs `python -m secli` as a user would, on a copy of the shared smoke run
(`reference`).  A read-only folder is a read-only bind mount (as root, who may write anywhere
else) or a folder without write permission; a full disk is a tiny tmpfs, filled up.  Both
mounts live in a private mount namespace (`unshare`); without one those tests are skipped.
"""

from __future__ import annotations

import functools
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from secli.errors import ExitCode

pytestmark = pytest.mark.slow  # each starts secli (and JAX) in a process of its own

EVAL = ("--samples", "64", "--repeats", "1")
PWN = "$(touch PWN)"  # a folder name that runs `touch PWN` where it is pasted unquoted
SMOKE = Path(__file__).parents[1] / "pipelines" / "four_rooms_nav_smoke.yaml"


def _copy(reference: Path, run_dir: Path) -> Path:
    shutil.copytree(reference, run_dir)
    return run_dir


def _env() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if k not in ("XLA_FLAGS", "JAX_PLATFORMS")}


def _secli(*args: object, prefix: tuple[str, ...] = (), cwd: Path | None = None):
    return subprocess.run(
        [*prefix, sys.executable, "-m", "secli", *map(str, args)],
        capture_output=True,
        text=True,
        env=_env(),
        cwd=cwd,
        timeout=600,
    )


def _one_line(result: subprocess.CompletedProcess, code: int) -> str:
    assert result.returncode == code, (result.returncode, result.stdout, result.stderr[-3000:])
    [line] = result.stderr.splitlines()
    assert line.startswith("secli: error: ")
    return line


def _snapshot(folder: Path) -> dict[str, bytes]:
    """Every file under `folder` (relative path -> bytes)."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


# -------------------------------------------------------------------------- mount namespaces
@functools.cache
def _namespace() -> tuple[str, ...]:
    """The command prefix that runs a command in a private mount namespace, or a skip."""
    prefix = ("unshare", "-m") if os.geteuid() == 0 else ("unshare", "-r", "-m")
    probe = "d=$(mktemp -d) && mount -t tmpfs -o size=64k tmpfs $d && umount $d && rmdir $d"
    if not shutil.which("unshare") or subprocess.run([*prefix, "sh", "-c", probe]).returncode:
        pytest.skip("no private mount namespace here (unshare -m)")
    return prefix


def _on_full_disk(disk: Path, copy: Path | None, *args: object):
    """`secli ARGS` with a full tmpfs at `disk` (holding a copy of the folder `copy`, if given,
    as `disk/<its name>`): (the result, {path under disk: size} afterwards)."""
    disk.mkdir()
    listing = disk.with_name(disk.name + ".listing")
    script = (
        'mount -t tmpfs -o size=2m tmpfs "$DISK" || exit 99\n'
        + ('cp -r "$COPY" "$DISK/" || exit 99\n' if copy else "")
        + 'head -c 8M /dev/zero > "$DISK/.filler" 2>/dev/null\n'
        + '"$@"; rc=$?\n'
        + 'find "$DISK" -mindepth 1 ! -name .filler -printf "%P\\t%s\\n" > "$LISTING"\n'
        + "exit $rc\n"
    )
    result = subprocess.run(
        [*_namespace(), "sh", "-c", script, "sh", sys.executable, "-m", "secli", *map(str, args)],
        capture_output=True,
        text=True,
        env={**_env(), "DISK": str(disk), "COPY": str(copy or ""), "LISTING": str(listing)},
        timeout=600,
    )
    assert result.returncode != 99, result.stderr
    rows = [line.split("\t") for line in listing.read_text().splitlines()]
    return result, {path: int(size) for path, size in rows}


def _read_only(folder: Path) -> tuple[str, ...]:
    """Make `folder` read-only for the command run with the prefix returned."""
    if os.geteuid() != 0:  # permissions suffice
        folder.chmod(0o555)
        return ()
    script = 'mount --bind "$0" "$0" && mount -o remount,bind,ro "$0" "$0" && exec "$@"'
    return (*_namespace(), "sh", "-c", script, str(folder))


# ------------------------------------------------------------ 1. nothing of the user's is lost
def test_hier_policy_never_replaces_a_users_files(tmp_path: Path, reference: Path) -> None:
    """A `policies/` folder and a `curves.png` the user put into --out are named, before
    anything trains, and left as they were (hier-policy deleted and overwrote them)."""
    out = tmp_path / "out"
    (out / "policies").mkdir(parents=True)
    (out / "policies" / "mine.txt").write_text("the user's")
    (out / "curves.png").write_bytes(b"the user's figure")
    before = _snapshot(out)
    r = _secli("hier-policy", reference, "--out", out, "--iterations", "1", "--force")
    line = _one_line(r, ExitCode.USAGE)
    assert f"{out / 'policies'} (and 1 more): not written by secli" in line
    assert "move it away or choose another --out" in line
    assert "agent" not in r.stdout  # nothing trained
    assert _snapshot(out) == before and sorted(os.listdir(out)) == ["curves.png", "policies"]


def test_visualize_never_replaces_a_users_figure(tmp_path: Path, reference: Path) -> None:
    out = tmp_path / "figs"
    out.mkdir()
    (out / "h_sn.png").write_bytes(b"the user's figure")
    line = _one_line(_secli("visualize", reference, "--out", out, "--skills", "16"), 2)
    assert f"{out / 'h_sn.png'}: not written by secli" in line and "another --out" in line
    assert _snapshot(out) == {"h_sn.png": b"the user's figure"}


def test_visualize_replaces_only_its_own_figures(tmp_path: Path, reference: Path) -> None:
    """The contract of `visualize --out`: its own earlier figures (the manifest's) are redrawn;
    a figure the user changed since is theirs; a file of another name is never touched."""
    out = tmp_path / "figs"
    args = ("visualize", reference, "--out", out, "--skills", "16")
    assert _secli(*args).returncode == 0
    (out / "notes.txt").write_text("the user's")
    first = _snapshot(out)
    r = _secli(*args, "--seed", "1")  # other rollouts: other figures
    assert r.returncode == 0, r.stderr
    second = _snapshot(out)
    assert second["notes.txt"] == b"the user's" and second["h_sn.png"] != first["h_sn.png"]
    manifest = json.loads((out / ".secli-outputs.json").read_text())
    assert set(manifest["outputs"]) == {n for n in second if n.endswith(".png")}
    (out / "h_z.png").write_bytes(b"edited by the user")
    line = _one_line(_secli(*args), 2)
    assert f"{out / 'h_z.png'}: not written by secli (changed since secli wrote it" in line
    assert (out / "h_z.png").read_bytes() == b"edited by the user"


# ------------------------------------------------------------------ 2. records that can be pasted
def _pasted(command: str, cwd: Path) -> list[str]:
    """The arguments that `command`, pasted into bash, passes to `secli`."""
    echo = "import json, sys; print(json.dumps(sys.argv[1:]))"
    show = f'secli() {{ "{sys.executable}" -c "{echo}" "$@"; }}'
    r = subprocess.run(
        ["bash", "-c", f"{show}\n{command}"], capture_output=True, text=True, cwd=cwd
    )
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def test_a_reach_record_is_the_command_that_ran(tmp_path: Path, reference: Path) -> None:
    """Every option (the oracle's too), each path quoted: pasting it runs no `$(...)`."""
    run_dir = _copy(reference, tmp_path / "x" / PWN)
    records = tmp_path / "records.jsonl"
    args = ["reach", str(run_dir), "--goals", "8", "--seed", "1", "--step", "10"]
    args += ["--oracle-skills", "4", "--oracle-rollouts", "2", "--json"]
    r = _secli(*args, "--record", records, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    [record] = [json.loads(line) for line in records.read_text().splitlines()]
    assert record["result"] == json.loads(r.stdout) and record["run_dir"] == str(run_dir)
    assert _pasted(record["command"], tmp_path) == args
    assert not list(tmp_path.rglob("PWN"))


def test_a_hier_policy_record_is_the_command_that_ran(tmp_path: Path, reference: Path) -> None:
    """Quoted paths, --out included; pasted again, the manifest marks the result secli's."""
    run_dir = _copy(reference, tmp_path / "x" / PWN)
    out = tmp_path / "y" / PWN
    records = tmp_path / "records.jsonl"
    args = ["hier-policy", str(run_dir), "--task", "reach_offset", "--iterations", "1"]
    args += ["--seed", "0", "--seed", "1", "--out", str(out)]
    r = _secli(*args, "--record", records, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    [record] = [json.loads(line) for line in records.read_text().splitlines()]
    assert _pasted(record["command"], tmp_path) == args
    assert not list(tmp_path.rglob("PWN"))
    assert sorted(os.listdir(out)) == [
        ".secli-outputs.json",
        "curves.png",
        "policies",
        "summary.json",
    ]
    line = _one_line(_secli(*args, cwd=tmp_path), 2)  # secli's own result: --force replaces it
    assert (
        f"{out}: holds an earlier hier-policy result (policies, curves.png, summary.json)" in line
    )


# ------------------------------------------------------------- 3. messages that lead somewhere
def test_hier_policy_into_a_read_only_folder_trains_nothing(tmp_path: Path, reference: Path):
    out = tmp_path / "out"
    out.mkdir()
    prefix = _read_only(out)
    r = _secli("hier-policy", reference, "--out", out, "--iterations", "1", prefix=prefix)
    line = _one_line(r, ExitCode.DISK)
    assert f"{out}: not writable" in line and "nothing was done" in line and "--out" in line
    assert "agent" not in r.stdout  # refused before training


def test_hier_policy_on_a_full_disk(tmp_path: Path, reference: Path) -> None:
    """One line naming what could not be written; no orbax temporary folder, no empty --out."""
    disk = tmp_path / "disk"
    r, left = _on_full_disk(
        disk, None, "hier-policy", reference, "--out", disk / "hier", "--iterations", "1"
    )
    line = _one_line(r, ExitCode.DISK)
    assert f"{disk / 'hier' / 'policies'}: cannot write (No space left on device)" in line
    assert left == {}


def test_eval_on_a_full_disk(tmp_path: Path, reference: Path) -> None:
    """The result is printed; the line names eval.jsonl (not a bare "No space left on device")
    and no empty eval.jsonl is left."""
    run_dir = _copy(reference, tmp_path / "run")
    disk = tmp_path / "disk"
    r, left = _on_full_disk(disk, run_dir, "eval", disk / "run", *EVAL, "--json")
    line = _one_line(r, ExitCode.DISK)
    assert f"{disk / 'run' / 'eval.jsonl'}: cannot append the result" in line
    assert "No space left on device" in line and json.loads(r.stdout)["update"] == 20
    assert "run/eval.jsonl" not in left and "run/config.yaml" in left


def test_visualize_on_a_full_disk(tmp_path: Path, reference: Path) -> None:
    disk = tmp_path / "disk"
    r, left = _on_full_disk(
        disk, None, "visualize", reference, "--out", disk / "figs", "--skills", "16"
    )
    line = _one_line(r, ExitCode.DISK)
    assert f"{disk / 'figs' / 'h_sn.png'}: cannot write (No space left on device)" in line
    assert left == {}


# ------------------------------------------------------------------------- 4. advice that works
def test_eval_without_config_says_how_to_put_it_back(tmp_path: Path, reference: Path) -> None:
    """The same line as `train --resume` gives for that directory."""
    run_dir = _copy(reference, tmp_path / "run")
    (run_dir / "config.yaml").unlink()
    evaluated = _one_line(_secli("eval", run_dir, *EVAL), 2)
    resumed = _one_line(_secli("train", SMOKE, "--run-dir", run_dir, "--resume"), 2)
    assert evaluated == resumed and "put back the config it was trained with" in evaluated
    line = _one_line(_secli("eval", run_dir / "checkpoints" / "20", *EVAL), 2)
    assert line == evaluated


def test_resume_advice_for_a_checkpoints_file_works(tmp_path: Path, reference: Path) -> None:
    """`checkpoints` turned into a file: --resume's advice is one that --force then accepts."""
    run_dir = _copy(reference, tmp_path / "run")
    shutil.rmtree(run_dir / "checkpoints")
    (run_dir / "checkpoints").write_text("")
    line = _one_line(_secli("train", SMOKE, "--run-dir", run_dir, "--resume"), 2)
    assert f"move {run_dir / 'checkpoints'} away" in line and "--force" in line
    (run_dir / "checkpoints").rename(tmp_path / "moved")
    r = _secli("train", SMOKE, "--run-dir", run_dir, "--force", "--set", "train.updates=2")
    assert r.returncode == 0, r.stderr
