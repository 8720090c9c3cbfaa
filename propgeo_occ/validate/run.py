"""Running the built-in suite: build every case, compute its RIM properties, compare them with
the closed form, and write the report."""

from __future__ import annotations

import datetime as _dt
import time
from pathlib import Path

import numpy as np

from .. import __version__
from ..errors import PropgeoError
from ..properties import mass_properties
from .cases import Case, builtin_cases
from .compare import compare
from .report import markdown_report, write_atomic, write_json

TOLERANCE = 1e-13


def run_case(case: Case, tolerance: float = TOLERANCE) -> dict:
    """One case as a report row (a failure is recorded in the row, never raised)."""
    row = {"name": case.name, "description": case.description, "operation": case.describe_operation()}
    try:
        t0 = time.perf_counter()
        solid = case.solid()
        props = mass_properties(solid)
        elapsed = time.perf_counter() - t0
        exact = case.exact()
    except PropgeoError as exc:
        row["error"] = str(exc)
        row["verdict"] = "error"
        return row
    box = solid.control_box()
    size = float(np.linalg.norm(box[1] - box[0]))
    cmp = compare(props, exact, size)
    row.update(
        faces=len(solid.faces),
        time_ms=1e3 * elapsed,
        closed_form_source=case.closed_form_source,
        closed_form=exact.as_dict(),
        rim=props.to_dict(),
        diff=cmp.diff,
        estimate=cmp.estimate,
        estimate_holds=cmp.estimate_holds(),
        verdict="pass" if cmp.worst() <= tolerance and cmp.estimate_holds() else "fail",
    )
    return row


def run_suite(out_dir: Path | None, tolerance: float = TOLERANCE, cases: list[Case] | None = None) -> list[dict]:
    """Run every case; write ``report.md`` and ``report.json`` into ``out_dir`` (atomically)."""
    rows = [run_case(c, tolerance) for c in (cases or builtin_cases())]
    if out_dir is not None:
        header = {
            "version": __version__,
            "date": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
            "tolerance": tolerance,
        }
        write_json(Path(out_dir) / "report.json", {"header": header, "cases": rows})
        write_atomic(Path(out_dir) / "report.md", markdown_report(rows, header))
    return rows
