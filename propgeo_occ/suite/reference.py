"""The stored reference values under ``reference/`` and the regression check against them.

``scripts/make_reference.py`` writes one JSON file per built-in case (closed form, every
engine's values, provenance) next to the case's STEP files. A fresh run is compared with it
quantity by quantity; every difference beyond tolerance becomes a message naming the case, the
engine and the quantity.
"""

from __future__ import annotations

import json
from pathlib import Path

# A fresh RIM must reproduce its stored values to its own accuracy; OCCT is deterministic for
# a given build, so a looser bound only absorbs platform round-off.
RTOL = {"rim": 1e-13, "occt": 1e-10}


def reference_record(entry: dict, header: dict) -> dict:
    """What is stored for one case: its input, the closed form, every engine, provenance."""
    return {
        "case": entry["name"],
        "description": entry["description"],
        "operation": entry["operation"],
        "section": entry["section"],
        "closed_form": entry["closed_form"],
        "engines": {k: e["values"] for k, e in entry["engines"].items()},
        "errors_vs_closed_form": entry["errors"],
        "step_files": entry.get("step_files", []),
        "provenance": header,
    }


def load_reference(folder: Path, case: str) -> dict:
    return json.loads((Path(folder) / f"{case}.json").read_text(encoding="utf-8"))


def check_against_reference(ref: dict, fresh: dict) -> list[str]:
    """Messages for every engine value of ``fresh`` (a run_case entry) that differs from the
    stored ``ref`` beyond :data:`RTOL`, relative to the quantity's scale (the closed form's
    volume, area, a length of the solid for the centroid, and the largest inertia entry)."""
    name = ref["case"]
    cf = ref["closed_form"]
    scale = {
        "volume": abs(cf["volume"]),
        "area": abs(cf["area"]),
        # a length of the solid, so a centroid on a symmetry plane is judged against the size
        "centroid": max(max(abs(cf[f"centroid_{a}"]) for a in "xyz"), abs(cf["area"]) ** 0.5),
        "inertia": max(abs(cf[q]) for q in ("Ixx", "Iyy", "Izz", "Ixy", "Iyz", "Ixz")),
    }
    out = []
    for engine, stored in ref["engines"].items():
        if engine not in fresh.get("engines", {}):
            out.append(f"{name}: engine {engine} missing from the fresh run")
            continue
        values = fresh["engines"][engine]["values"]
        rtol = RTOL["rim"] if engine == "rim" else RTOL["occt"]
        for q, v in stored.items():
            kind = "centroid" if q.startswith("centroid") else ("inertia" if q.startswith("I") else q)
            rel = abs(values[q] - v) / scale[kind]
            if rel > rtol:
                out.append(
                    f"{name}: {engine} {q} = {values[q]!r} differs from the reference {v!r} "
                    f"by {rel:.2e} relative (tolerance {rtol:.0e})"
                )
    return out
