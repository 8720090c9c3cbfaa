"""Writing files atomically: readers see the old file or the new one, never half of either;
and a figure as inline PNG data."""

from __future__ import annotations

import json
import math
import os
import stat
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _kind(st: os.stat_result) -> str:
    """What a path that is not a regular file is, in words."""
    return "a folder" if stat.S_ISDIR(st.st_mode) else "not a regular file (a device, FIFO or socket)"


def regular_file(path: str | Path, what: str = "file") -> Path:
    """``path`` as a Path if it is a regular file; else :class:`~propgeo_occ.errors.PropgeoError`
    naming it (a FIFO or a device would block a reader forever, a folder cannot be read)."""
    from .errors import PropgeoError

    path = Path(path)
    try:
        st = path.stat()
    except OSError as exc:
        raise PropgeoError(f"cannot read {what} {path}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(st.st_mode):
        raise PropgeoError(f"{path}: {_kind(st)}, not a {what}")
    return path


def output_target(path: str | Path) -> Path:
    """The file an output named ``path`` really goes to: a symlink is followed to what it points
    at (the link stays a link, to the new file), and a target that exists but is not a regular
    file (a device such as /dev/full or /dev/stdout, a FIFO, a socket, a folder) is refused with
    :class:`~propgeo_occ.errors.PropgeoError` naming it: writing by rename would replace it."""
    from .errors import PropgeoError

    given = Path(path)
    target = Path(os.path.realpath(given)) if given.is_symlink() else given
    try:
        st = given.stat()  # what the name leads to, links followed (/dev/stdout: a pipe or a terminal)
    except FileNotFoundError:
        return target  # a new file (or a dangling link's target, created where it points)
    except OSError as exc:
        raise PropgeoError(f"{given}: cannot write to it ({exc.strerror or exc})") from None
    if not stat.S_ISREG(st.st_mode):
        raise PropgeoError(f"{given}: {_kind(st)}; give the name of a file to write")
    return target


@contextmanager
def atomic_path(path: str | Path, suffix: str | None = None) -> Iterator[Path]:
    """A temporary path beside the target of ``path`` (:func:`output_target`) to write to; on
    leaving the block without an error it replaces the target (with the usual file mode), else
    it is removed. A failure to write (a full disk, ``ulimit -f``, a read-only folder) is a
    :class:`~propgeo_occ.errors.PropgeoError` that names ``path``, never the temporary file."""
    from .errors import PropgeoError

    given = Path(path)
    path = output_target(given)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, name = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=suffix if suffix is not None else path.suffix,
                                    dir=path.parent)
    except OSError as exc:
        raise PropgeoError(f"{given}: cannot write it ({exc.strerror or exc})") from None
    os.close(fd)
    tmp = Path(name)
    try:
        try:
            yield tmp
            os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual file mode
            os.replace(tmp, path)
        except OSError as exc:
            raise PropgeoError(f"{given}: cannot write it ({exc.strerror or exc})") from None
    finally:
        if tmp.exists():
            tmp.unlink()


def write_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` so that readers see the old file or the new one, never half."""
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())


def finite_or_none(data):
    """``data`` with every float that is NaN or infinite replaced by None (JSON ``null``: a
    value that was not computed, such as the error estimate OCCT's default rule does not give);
    numpy scalars and arrays become Python numbers and lists."""
    if isinstance(data, dict):
        return {str(k): finite_or_none(v) for k, v in data.items()}
    if isinstance(data, (list, tuple)):
        return [finite_or_none(v) for v in data]
    if hasattr(data, "tolist"):  # numpy arrays and scalars
        return finite_or_none(data.tolist())
    if isinstance(data, float) and not math.isfinite(data):
        return None
    return data


def dumps(data, indent: int | None = 1) -> str:
    """Strict JSON that any parser reads: NaN and infinities become null (see
    :func:`finite_or_none`)."""
    return json.dumps(finite_or_none(data), indent=indent, allow_nan=False)


def write_json(path: str | Path, data) -> None:
    """Strict JSON (see :func:`dumps`), written atomically."""
    write_atomic(path, dumps(data) + "\n")


def png_base64(fig, dpi: int, **savefig) -> str:
    """A matplotlib figure as base64 PNG data (for pages that carry their images inline)."""
    import base64
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, **savefig)
    return base64.b64encode(buf.getvalue()).decode()
