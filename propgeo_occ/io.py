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
        kind = "a folder" if stat.S_ISDIR(st.st_mode) else "not a regular file (a FIFO, socket or device)"
        raise PropgeoError(f"{path}: {kind}, not a {what}")
    return path


@contextmanager
def atomic_path(path: str | Path, suffix: str | None = None) -> Iterator[Path]:
    """A temporary path beside ``path`` to write to; on leaving the block without an error it
    replaces ``path`` (with the usual file mode), else it is removed."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=suffix if suffix is not None else path.suffix,
                                dir=path.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual file mode
        os.replace(tmp, path)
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
