"""Writing a file whole: through a temporary file beside it, so a crash or a failed write never
leaves a half-written file in its place.  No JAX."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path


def write_whole(path: Path, write: Callable[[Path], object]) -> Path:
    """`write(tmp)` a temporary file beside `path` (with its suffix, for writers that read the
    format from it), then replace `path` by it; a failed write removes it.  Returns `path`."""
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.partial{path.suffix}")
    try:
        write(tmp)
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)
    return path
