"""Output folders of the lab's commands, checked before any work is done."""

from __future__ import annotations

import tempfile
from os import PathLike
from pathlib import Path


def writable_folder(path: str | PathLike[str], label: str) -> Path:
    """`path` created if needed and checked writable (a file made and removed in it); an
    OSError naming it as `label` (the option or argument it came from) otherwise."""
    out = Path(path)
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out):
            pass
    except OSError as exc:
        raise OSError(f"{label} {out} is not a writable folder: {exc.strerror or exc}") from None
    return out
