"""Writing reports: atomic file writes and the Markdown/JSON forms of a validation run."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` so that readers see the old file or the new one, never half."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def write_json(path: Path, data) -> None:
    write_atomic(path, json.dumps(data, indent=2, sort_keys=False) + "\n")


def _fmt(x: float) -> str:
    return f"{x:.1e}"


def markdown_report(rows: list[dict], header: dict) -> str:
    lines = [
        "# propgeo validate: built-in suite",
        "",
        f"propgeo_occ {header['version']}, {header['date']}. Tolerance: relative {header['tolerance']:.0e} "
        "on volume, area, centroid (per bounding-box diagonal) and inertia (per largest entry).",
        "Each cell: RIM vs the closed form (|difference|, relative) / the RIM's own error estimate.",
        "",
        "| case | operation | faces | volume | area | centroid | inertia | estimate holds | time ms | verdict |",
        "|---|---|---:|---|---|---|---|---|---:|---|",
    ]
    for r in rows:
        if "error" in r:
            lines.append(f"| {r['name']} | {r.get('operation', '')} | | | | | | | | FAILED: {r['error']} |")
            continue
        cells = [f"{_fmt(r['diff'][q])} / {_fmt(r['estimate'][q])}" for q in ("volume", "area", "centroid", "inertia")]
        lines.append(
            f"| {r['name']} | {r['operation']} | {r['faces']} | " + " | ".join(cells)
            + f" | {'yes' if r['estimate_holds'] else 'NO'} | {r['time_ms']:.1f} | {r['verdict']} |"
        )
    n_pass = sum(1 for r in rows if r.get("verdict") == "pass")
    lines += ["", f"**{n_pass} of {len(rows)} cases pass.**", ""]
    return "\n".join(lines)
