"""Properties of a user's STEP file: per body and in total, by our RIM and by OCCT, compared
with each other and with the validation properties the originating CAD system wrote."""

from __future__ import annotations

import math
import time

import numpy as np

from ..errors import GeometryError, PropgeoError
from ..properties import combined, mass_properties, scaled, surface_properties
from ..brep import Solid
from ..properties.compare import relative_differences

TOLERANCE_DOMINATED = 1e-5  # largest edge/vertex tolerance per box diagonal beyond which we say so
CLOSURE_TOL = 1e-7  # imported faces meet within the file's tolerance, not to round-off
LOOSE_CLOSURE_TOL = 1e-3  # beyond CLOSURE_TOL: computed, with the gap in the error estimate
CLOSED_TO_ROUND_OFF = 1e-11  # |∮ n dS| / area below which a solid counts as closed to round-off


def _flip(faces):
    import dataclasses

    return tuple(dataclasses.replace(f, reversed=not f.reversed) for f in faces)


def _rim_volume(body, notes: list[str]):
    solid = Solid(body.faces, body.name)
    tol = CLOSURE_TOL
    try:
        return mass_properties(solid, closure_tol=tol)
    except GeometryError as exc:
        if "is not closed" in str(exc):
            notes.append(f"{exc} (beyond {CLOSURE_TOL:g}): its faces meet only within the file's tolerance; "
                         "the gap's effect is included in the error estimate")
            tol = LOOSE_CLOSURE_TOL
            try:
                return mass_properties(solid, closure_tol=tol)
            except GeometryError as exc2:
                if "oriented inward" not in str(exc2):
                    raise
        elif "oriented inward" not in str(exc):
            raise
    props = mass_properties(Solid(_flip(body.faces), body.name), closure_tol=tol)
    notes.append(f"reversed orientation (volume {-props.volume:.6g}): corrected by flipping its faces")
    return props


def _occ_volume(shape, eps):
    from ..occ.gprop import occ_mass_properties

    out = {}
    t0 = time.perf_counter()
    out["occt_default"] = occ_mass_properties(shape)
    t1 = time.perf_counter()
    out["occt_adaptive"] = occ_mass_properties(shape, eps=eps)
    t2 = time.perf_counter()
    if out["occt_default"].volume < 0:  # OCCT sums reversed solids as negative
        out = {k: _negated(v) for k, v in out.items()}
    return out, {"occt_default": t1 - t0, "occt_adaptive": t2 - t1}


def _negated(p):
    import dataclasses

    return dataclasses.replace(p, volume=-p.volume, mass=-p.mass, inertia=-p.inertia, inertia_origin=-p.inertia_origin,
                               principal_moments=-p.principal_moments[::-1])


def _mass_dict(p, f: float) -> dict:
    q = scaled(p, f)
    return {"volume": q.volume, "area": q.area, "centroid": q.centroid.tolist(), "inertia": q.inertia.tolist(),
            "principal_moments": q.principal_moments.tolist(), "error": q.error.to_dict()}


def analyse_body(body, *, eps: float, engines: tuple[str, ...], f: float) -> tuple[dict, object]:
    """One body's entry and its RIM MassProperties (None when no volume was computed)."""
    entry = {"name": body.name, "product": body.product, "kind": body.kind, "faces": len(body.faces),
             "approximated_faces": body.approximated_faces, "diagnostics": list(body.diagnostics)}
    if not body.faces:
        entry["status"] = "unreadable"
        entry["diagnostics"].append("no B-rep face could be read (tessellated-only or unsupported geometry)")
        return entry, None
    from ..occ.checks import shape_checks

    checks, size = shape_checks(body.shape, TOLERANCE_DOMINATED)
    entry["diagnostics"] += checks
    entry["size"] = size * f  # bounding-box diagonal, the scale of centroid differences
    if body.diagnostics:
        entry["status"] = "incomplete"
        entry["diagnostics"].append("faces are missing, so no volume or area is given (it would be wrong)")
        return entry, None
    rim = None
    if body.has_volume:
        notes = []
        try:
            t0 = time.perf_counter()
            rim = _rim_volume(body, notes) if "rim" in engines else None
            entry["rim_seconds"] = time.perf_counter() - t0
        except GeometryError as exc:
            entry["status"] = "not closed"
            entry["diagnostics"].append(f"{exc}; area only")
        entry["diagnostics"] += notes
        if rim is not None:
            entry["status"] = "ok"
            entry["rim"] = _mass_dict(rim, f)
            entry["diagnostics"] += [f"quadrature: {n}" for n in rim.notes]
            if CLOSED_TO_ROUND_OFF < rim.error.closure <= CLOSURE_TOL:
                entry["diagnostics"].append(
                    f"closed only to {rim.error.closure:.1e} of its area (the file's precision): the volume "
                    f"depends on that gap by up to {rim.error.volume / rim.volume:.1e} relative (in the error estimate)")
        if "occt" in engines:
            occ, times = _occ_volume(body.shape, eps)
            entry["occt"] = {k: _mass_dict(v, f) for k, v in occ.items()}
            entry["occt_seconds"] = times
            if rim is not None:
                entry["comparison"] = {k: relative_differences(rim, v, size) for k, v in occ.items()}
        if rim is not None:
            return entry, rim
    sp = surface_properties(body.faces)
    entry.setdefault("status", "ok")
    entry["note"] = "open: area and area centroid only, no volume exists" if not body.has_volume else entry.get("note", "")
    entry["rim_surface"] = {"area": sp.area * f**2, "centroid": (sp.centroid * f).tolist(),
                            "error": {"area": sp.area_error * f**2, "centroid": (sp.centroid_error * f).tolist()}}
    if "occt" in engines:
        from ..occ.checks import occ_surface_properties

        area, c = occ_surface_properties(body.shape, eps)
        entry["occt_surface"] = {"area": area * f**2, "centroid": [x * f for x in c]}
    return entry, None


def _match_validation(props, bodies_rim: list, total, f: float) -> list[dict]:
    """Each file validation property next to our value and OCCT's for what it is attached to."""
    out = []
    by_product: dict[str, list] = {}
    for body, entry, rim in bodies_rim:
        leaf = body.product.split("/")[-1].strip()
        by_product.setdefault(leaf, []).append((body, entry, rim))
    with_volume = [x for x in bodies_rim if x[2] is not None]
    for p in props:
        target = p.target.split(":")[0].strip()
        if p.attached_to == "assembly occurrence":  # "occurrence (product)": that instance
            occurrence = target.split(" (")[0]
            cands = [x for x in bodies_rim if x[2] is not None and occurrence in x[0].product.split("/")]
        else:
            cands = [x for x in by_product.get(target, []) if x[2] is not None]
        if not cands and len(with_volume) == 1:
            cands = with_volume
        ours = occ = None
        matched = None
        if cands:
            matched = cands[0][0].name
            ours, entry = cands[0][2], cands[0][1]
            occ = entry.get("occt", {}).get("occt_adaptive")
        elif total is not None and p.attached_to in ("product", "shape aspect"):
            matched, ours = "file total", total
        row = {"kind": p.kind, "file_value": _scale_value(p.kind, p.value, f), "attached_to": p.attached_to,
               "target": p.target, "entity": p.entity, "matched": matched, "note": p.note}
        if ours is not None:
            mine = {"volume": ours.volume, "area": ours.area, "centroid": ours.centroid}[p.kind]
            row["rim"] = _scale_value(p.kind, mine, f)
            row["rim_rel_diff"] = _rel(p.kind, mine, p.value, ours)
        if occ is not None:
            row["occt_adaptive"] = occ[p.kind]  # already in the output unit
            row["occt_rel_diff"] = _rel(p.kind, np.array(row["occt_adaptive"]) / _power(p.kind, f), p.value, ours)
        out.append(row)
    return out


def _power(kind, f):
    return {"volume": f**3, "area": f**2, "centroid": f}[kind]


def _scale_value(kind, v, f):
    if kind == "centroid":
        return [float(c) * f for c in v]
    return float(v) * _power(kind, f)


def _rel(kind, mine, file_value, ours) -> float:
    if kind == "centroid":
        scale = max(float(np.linalg.norm(ours.centroid)), ours.volume ** (1 / 3))
        return float(np.abs(np.asarray(mine, float) - np.asarray(file_value, float)).max()) / scale
    return abs(float(mine) - float(file_value)) / abs(float(file_value)) if file_value else math.inf


def analyse_step(path, *, units: str | None = None, eps: float = 1e-9, engine: str = "all", model=None) -> dict:
    """Everything ``propgeo props`` reports for one file (JSON-ready). Raises
    :class:`StepReadError` when the file cannot be read at all. ``model``: the file already
    read with :func:`~propgeo_occ.occ.load.load_step`."""
    from ..occ.load import load_step

    engines = ("rim", "occt") if engine == "all" else (engine,)
    model = model or load_step(path, units)
    f = 1.0 / model.unit[1]
    rows = []
    for body in model.bodies:
        try:
            entry, rim = analyse_body(body, eps=eps, engines=engines, f=f)
        except PropgeoError as exc:
            entry, rim = {"name": body.name, "product": body.product, "kind": body.kind, "status": "error",
                          "diagnostics": [str(exc)]}, None
        rows.append((body, entry, rim))
    solids = [r for _, _, r in rows if r is not None]
    total = combined(solids) if solids else None
    products = {}
    for body, entry, rim in rows:
        if rim is not None:
            products.setdefault(body.product, []).append(rim)
    report = {
        "file": str(path),
        "file_unit": model.file_unit[0],
        "unit": model.unit[0],
        "solids": [e for _, e, _ in rows],
        "products": {k: _mass_dict(combined(v), f) for k, v in products.items()},
        "total": _mass_dict(total, f) if total is not None else None,
        "validation_properties": _match_validation(model.validation, rows, total, f),
    }
    cmp = [e["comparison"]["occt_adaptive"] for _, e, _ in rows if "comparison" in e]
    report["comparison"] = {
        "solids_compared": len(cmp),
        "worst_rim_vs_occt_adaptive": {q: max(c[q] for c in cmp) for q in ("volume", "area", "centroid", "inertia")} if cmp else None,
        "statuses": {s: sum(1 for _, e, _ in rows if e.get("status") == s) for s in {e.get("status") for _, e, _ in rows}},
    }
    return report
