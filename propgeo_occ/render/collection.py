"""The collection report of ``propgeo compare DIR_A DIR_B``: compare.json, compare.csv and
compare.html, one row per pair, from the stored results (each file written atomically)."""

from __future__ import annotations

from pathlib import Path

from ..io import dumps, write_atomic
from .cells import csv_text
from .html import esc, page, table


def _row(r: dict) -> dict:
    c = r["result"].get("comparison") or {}
    pairs = c.get("pairs", [])
    worst = max((d["relative"] for p in pairs for d in p["differences"].values()), default=None)
    return {"pair": r["path"], "status": r["status"], "verdict": r["verdict"], "detail": c.get("verdict", r["result"].get("error", "")),
            "bodies": len(pairs), "unmatched": len(c.get("unmatched", [])), "scale": c.get("scale"),
            "worst_property_difference": worst,
            "max_deviation": max((p["deviation"]["hausdorff"] for p in pairs), default=None),
            "unit": c.get("unit", "")}


def write_collection_reports(rows, unpaired, summary, out: Path) -> None:
    """``summary``: the run's BatchSummary (files, computed, reused, verdicts, code)."""
    flat = [_row(r) for r in rows]
    head = {"pairs": summary.files, "computed": summary.computed, "reused": summary.reused, "verdicts": summary.verdicts,
            "code": summary.code, "unpaired": [str(u) for u in unpaired]}
    write_atomic(out / "compare.json", dumps({"summary": head, "pairs": [dict(f, comparison=r["result"].get("comparison"))
                                                                         for f, r in zip(flat, rows)]}))
    keys = list(_row({"path": "", "status": "", "verdict": "", "result": {}}))
    write_atomic(out / "compare.csv", csv_text(flat, keys))
    body = ["<p>" + esc(", ".join(f"{k}: {v}" for k, v in head.items() if k != "unpaired")) + "</p>",
            table(keys, [["" if f[k] is None else str(f[k]) for k in keys] for f in flat], id="pairs",
                  row_classes=["bad" if f["verdict"] != "pass" else "" for f in flat])]
    if unpaired:
        body.append("<h2>Without a partner</h2><ul>" + "".join(f"<li>{esc(u)}</li>" for u in unpaired) + "</ul>")
    write_atomic(out / "compare.html", page("propgeo compare: collection", body, ".bad{background:#fddbc7}"))
