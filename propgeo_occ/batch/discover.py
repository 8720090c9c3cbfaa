"""The files a batch run covers: files as given, folders searched recursively for *.step and
*.stp (any case), without following links to folders. Entries with a STEP name that are not regular files (FIFOs, sockets,
devices, symlink loops, dangling links) are not skipped in silence: each becomes a problem row."""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path

from ..errors import PropgeoError

SUFFIXES = (".step", ".stp")


def _problem(p: Path) -> str | None:
    """Why ``p`` is not a regular file (None when it is one)."""
    try:
        mode = os.stat(p).st_mode
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            return "symlink loop"
        if os.path.islink(p):
            return f"dangling symlink (to {os.readlink(p)})"
        return exc.strerror or str(exc)
    if stat.S_ISREG(mode):
        return None
    kind = ("FIFO" if stat.S_ISFIFO(mode) else "socket" if stat.S_ISSOCK(mode) else
            "device" if stat.S_ISBLK(mode) or stat.S_ISCHR(mode) else "folder" if stat.S_ISDIR(mode) else "special file")
    return f"not a regular file ({kind})"


def discover_all(paths) -> tuple[list[Path], list[tuple[Path, str]]]:
    """(sorted, de-duplicated STEP files, [(path, why it cannot be read)]) under ``paths``; a
    path given that does not exist at all is an error."""
    files: dict[Path, None] = {}
    problems: dict[Path, str] = {}
    for raw in paths:
        p = Path(raw)
        if p.is_dir():
            found = []
            for top, dirs, names in os.walk(p, followlinks=False):  # a linked folder is not entered: no loops
                found += [Path(top) / n for n in names + dirs if n.lower().endswith(SUFFIXES)]
            for f in sorted(found):
                why = _problem(f)
                if why is None:
                    files[f.resolve()] = None
                elif why != "not a regular file (folder)":
                    problems[f.absolute()] = why
        elif os.path.lexists(p):
            why = _problem(p)
            if why is None:
                files[p.resolve()] = None
            else:
                problems[p.absolute()] = why
        else:
            raise PropgeoError(f"{p}: no such file or folder")
    return list(files), sorted(problems.items())


def discover(paths) -> list[Path]:
    """Sorted, de-duplicated STEP files under ``paths`` (problem entries left out)."""
    return discover_all(paths)[0]
