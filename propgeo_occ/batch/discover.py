"""The files a batch run covers: files as given, folders searched recursively for *.step and
*.stp (any case), following links to folders once. Entries that cannot be read are not skipped
in silence: each becomes a problem row (STEP-named FIFOs, sockets, devices and dangling links;
symlink loops of any name, and links back into a folder already searched)."""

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


def _walk(top: Path, files: dict, problems: dict) -> None:
    """Every STEP file under ``top``: links to folders are followed once; a link back into a
    folder already searched is a "symlink loop" row, as is any entry that loops on itself."""
    seen: set[tuple[int, int]] = set()
    for here, dirs, names in os.walk(top, followlinks=True):
        st = os.stat(here)
        if (st.st_dev, st.st_ino) in seen:
            dirs[:] = []
            continue
        seen.add((st.st_dev, st.st_ino))
        keep = []
        for d in dirs:
            link = Path(here) / d
            dst = os.stat(link)
            if link.is_symlink() and (dst.st_dev, dst.st_ino) in seen | _ancestors(link):
                problems[link.absolute()] = f"symlink loop (to {os.readlink(link)}, a folder already searched)"
            else:
                keep.append(d)
        dirs[:] = keep
        for n in names:
            f = Path(here) / n
            why = _problem(f)
            if why is None:
                if n.lower().endswith(SUFFIXES):
                    files[f.resolve()] = None
            elif why == "symlink loop" or n.lower().endswith(SUFFIXES):
                problems[f.absolute()] = why


def _ancestors(link: Path) -> set[tuple[int, int]]:
    out = set()
    for a in link.absolute().parents:
        st = os.stat(a)
        out.add((st.st_dev, st.st_ino))
    return out


def discover_all(paths) -> tuple[list[Path], list[tuple[Path, str]]]:
    """(sorted, de-duplicated STEP files, [(path, why it cannot be read)]) under ``paths``; a
    path given that does not exist at all is an error."""
    files: dict[Path, None] = {}
    problems: dict[Path, str] = {}
    for raw in paths:
        p = Path(raw)
        if p.is_dir():
            before = len(files) + len(problems)
            _walk(p, files, problems)
            if len(files) + len(problems) == before:
                problems[p.absolute()] = "a folder with no STEP file (*.step, *.stp) under it"
        elif os.path.lexists(p):
            why = _problem(p)
            if why is None:
                files[p.resolve()] = None
            else:
                problems[p.absolute()] = why
        else:
            raise PropgeoError(f"{p}: no such file or folder")
    empty = [p for p, why in problems.items() if why.startswith("a folder with no STEP file")]
    if not files and len(empty) == len(problems) and empty:  # nothing at all to validate: bad input, no report
        raise PropgeoError(f"{empty[0]}: no STEP file (*.step, *.stp) under it" if len(empty) == 1 else
                           f"no STEP file (*.step, *.stp) under any of the {len(empty)} folders given ({empty[0]}, ...)")
    return sorted(files), sorted(problems.items())


def discover(paths) -> list[Path]:
    """Sorted, de-duplicated STEP files under ``paths`` (problem entries left out)."""
    return discover_all(paths)[0]
