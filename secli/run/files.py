"""Writing files whole, and writing into a folder without touching what is not secli's.  No JAX.

`write_whole` writes one file through a temporary file beside it, so a crash or a failed write
never leaves a half-written file in its place.

`OutputFolder` is how a command writes its outputs into a folder (`secli hier-policy --out`,
`secli visualize --out`): a file or folder there that secli did not write is never replaced or
removed, and secli's own earlier outputs are replaced only where the caller allows it, and then
whole.  What secli wrote into a folder the user named is listed in that folder's manifest,
`.secli-outputs.json`:

    {"written_by": "secli", "outputs": {"curves.png": ["<sha256>"], "policies": ["<sha256>"]}}

one name per output with the SHA-256 of its bytes (of a folder: of its files' paths and bytes),
so a file the user put in its place, or changed, is not taken for secli's.  A folder secli owns
by contract (a run directory's `figures/` and `hier/<task>/`, which `secli train --force`
manages) gets no manifest: the outputs' names there are secli's.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import os
import shutil
from collections.abc import Callable, Iterable
from pathlib import Path

from secli.errors import DiskError, UserError

MANIFEST = ".secli-outputs.json"


def write_whole(path: Path, write: Callable[[Path], object]) -> Path:
    """`write(tmp)` a temporary file beside `path` (with its suffix, for writers that read the
    format from it), then replace `path` by it; a failed write removes it.  Returns `path`."""
    tmp = temporary(path)
    try:
        write(tmp)
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def temporary(path: Path, tag: str = "partial") -> Path:
    """A hidden name beside `path` for this process, with `path`'s suffix: `.<stem>.<pid>.<tag>`."""
    return path.with_name(f".{path.stem}.{os.getpid()}.{tag}{path.suffix}")


def replace(tmp: Path, path: Path) -> None:
    """Move the complete file or folder `tmp` to `path`, replacing what is there (a folder too)."""
    if not os.path.lexists(path) or (tmp.is_file() and path.is_file()):
        tmp.replace(path)
        return
    old = temporary(path, "old")
    path.rename(old)
    tmp.rename(path)
    remove(old)


def remove(path: Path) -> None:
    """Delete the file or folder `path`, if it is there."""
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    else:
        path.unlink(missing_ok=True)


@dataclasses.dataclass(frozen=True)
class OutputFolder:
    """The folder `path` that a command writes named outputs into.

    `owned`: the folder is secli's by contract (a run directory's default output folder), so
    the outputs' names there are secli's and no manifest is kept; otherwise only what the
    manifest lists, unchanged, is.  Call `check` before any work and `write` at the end.
    """

    path: Path
    owned: bool = False

    @property
    def manifest(self) -> Path:
        return self.path / MANIFEST

    def check(self, names: Iterable[str], *, replace_earlier: bool, what: str) -> None:
        """Refuse, before any work, to write the outputs `names`: `UserError` (exit 2) naming a
        file or folder of these names that secli did not write, or secli's earlier output
        unless `replace_earlier` (`what`: the command, for the message); `DiskError` (exit 5)
        if the folder cannot be written (a read-only disk, no permission).  Reads only."""
        present = [n for n in names if os.path.lexists(self.path / n)]
        self._refuse_foreign(present)
        if present and not replace_earlier:
            raise UserError(
                f"{self.path}: holds an earlier {what} result ({', '.join(present)}); pass --force"
                " to replace it, or --out DIR to write elsewhere"
            )
        base = _existing(self.path)
        if not base.is_dir():
            raise UserError(f"--out {self.path}: {base} is a file, not a directory")
        if not os.access(base, os.W_OK | os.X_OK):
            where = "" if base == self.path else f" ({base} cannot hold a new folder)"
            raise DiskError(
                f"{self.path}: not writable{where}: a read-only disk or no permission; nothing"
                " was done: choose another --out or make it writable"
            )

    def write(self, outputs: dict[str, Callable[[Path], object]]) -> list[Path]:
        """Write every output whole, then give them their names: `write(tmp)` creates output
        `name` (a file or a folder) at a temporary path beside it; only once all are written is
        the manifest updated and each moved into place.  A failed write leaves nothing behind
        (no temporary, no new empty folder) and replaces nothing: a `DiskError` naming the
        output.  Returns the outputs' paths."""
        base = _existing(self.path)
        self._refuse_foreign([n for n in outputs if os.path.lexists(self.path / n)])
        temps: dict[str, Path] = {}
        new: dict[str, str] = {}
        try:
            _named(self.path, lambda: self.path.mkdir(parents=True, exist_ok=True))
            for name, write in outputs.items():
                temps[name] = temporary(self.path / name)
                _named(self.path / name, lambda w=write, t=temps[name]: w(t))
            if not self.owned:
                new = {name: _fingerprint(tmp) for name, tmp in temps.items()}
                both = {n: [*self._written().get(n, []), f] for n, f in new.items()}
                _named(self.manifest, lambda: self._record(both))
            for name in list(temps):
                _named(self.path / name, lambda n=name: replace(temps[n], self.path / n))
                del temps[name]
        except BaseException:
            for tmp in temps.values():
                remove(tmp)
            for folder in (self.path, *self.path.parents):  # the folders this call created
                if folder == base or not folder.is_dir() or any(folder.iterdir()):
                    break
                folder.rmdir()
            raise
        if new:  # the earlier fingerprints are no longer needed
            with contextlib.suppress(OSError):  # else both stay: each is a version secli wrote
                self._record({n: [f] for n, f in new.items()})
        return [self.path / name for name in outputs]

    def _refuse_foreign(self, present: list[str]) -> None:
        """`UserError` naming the first of the outputs `present` here that secli did not write
        (not listed in the manifest, or changed since); none in a folder secli owns."""
        if self.owned:
            return
        written = self._written()
        foreign = [n for n in present if not _is_written(self.path / n, written.get(n, []))]
        if foreign:
            path, more = self.path / foreign[0], len(foreign) - 1
            why = "changed since secli wrote it" if foreign[0] in written else "not listed"
            raise UserError(
                f"{path}{f' (and {more} more)' if more else ''}: not written by secli ({why}"
                f" in {self.manifest}); secli never replaces or removes a file of yours: move it"
                " away or choose another --out"
            )

    def _written(self) -> dict[str, list[str]]:
        """The manifest's outputs (name -> fingerprints); empty without a manifest."""
        if not os.path.lexists(self.manifest):
            return {}
        try:
            data = json.loads(self.manifest.read_text(encoding="utf-8"))
        except (OSError, ValueError) as e:
            why = str(e)
        else:
            secli = isinstance(data, dict) and data.get("written_by") == "secli"
            if secli and _fingerprints(data.get("outputs")):
                return data["outputs"]
            why = 'no "written_by": "secli" with "outputs": {name: [sha256, ...]}'
        raise UserError(
            f"{self.manifest}: not a list of secli's outputs ({why}); move it away or choose"
            " another --out"
        )

    def _record(self, outputs: dict[str, list[str]]) -> None:
        """Write the manifest whole: the earlier entries, with `outputs` replacing theirs."""
        entries = {**self._written(), **outputs}
        data = {"written_by": "secli", "outputs": dict(sorted(entries.items()))}
        text = json.dumps(data, indent=1) + "\n"
        write_whole(self.manifest, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def _fingerprints(outputs: object) -> bool:
    """Whether `outputs` is a manifest's {name: [fingerprint, ...]}."""
    return isinstance(outputs, dict) and all(
        isinstance(v, list) and all(isinstance(f, str) for f in v) for v in outputs.values()
    )


def _existing(path: Path) -> Path:
    """`path` or its nearest ancestor that exists."""
    while not os.path.lexists(path) and path != path.parent:
        path = path.parent
    return path


def _is_written(path: Path, fingerprints: list[str]) -> bool:
    """Whether `path` is one of the versions secli wrote (`fingerprints`): never a link."""
    if path.is_symlink():
        return False
    try:
        return _fingerprint(path) in fingerprints
    except OSError:  # unreadable: not a file secli wrote
        return False


def _fingerprint(path: Path) -> str:
    """SHA-256 of a file's bytes, or of a folder's files (their relative paths and bytes)."""
    digest = hashlib.sha256()
    files = [path] if not path.is_dir() else sorted(p for p in path.rglob("*") if p.is_file())
    for file in files:
        digest.update(str(file.relative_to(path)).encode() + b"\0")
        with file.open("rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                digest.update(block)
    return digest.hexdigest()


def _named(path: Path, action: Callable[[], object]) -> None:
    """Run `action`, a write of `path`; a refused write (a full or read-only disk, no
    permission) becomes a `DiskError` naming `path`."""
    try:
        action()
    except OSError as e:
        why = e.strerror or str(e)
    except Exception as e:  # tensorstore (orbax) reports a full disk as RESOURCE_EXHAUSTED
        first = (str(e).strip().splitlines() or [""])[0]
        if not first.startswith("RESOURCE_EXHAUSTED"):
            raise
        why = "No space left on device" if "No space left" in first else first[:160]
    else:
        return
    raise DiskError(
        f"{path}: cannot write ({why}); nothing was replaced: free some disk space or fix the"
        " folder's permissions, then run the command again"
    ) from None
