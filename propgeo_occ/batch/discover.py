"""The files a batch run covers: files as given, folders searched recursively for *.step and
*.stp (any case)."""

from __future__ import annotations

from pathlib import Path

from ..errors import PropgeoError

SUFFIXES = (".step", ".stp")


def discover(paths) -> list[Path]:
    """Sorted, de-duplicated STEP files under ``paths``; a path that does not exist is an error."""
    out: dict[Path, None] = {}
    for raw in paths:
        p = Path(raw)
        if p.is_dir():
            for f in sorted(p.rglob("*")):
                if f.is_file() and f.suffix.lower() in SUFFIXES:
                    out[f.resolve()] = None
        elif p.is_file():
            out[p.resolve()] = None
        else:
            raise PropgeoError(f"{p}: no such file or folder")
    return list(out)
