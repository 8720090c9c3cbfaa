"""A pytest plugin for cadquery's own test suite (scripts/bench_cadquery.py loads it with ``-p``):
``Shape.Volume``, ``Shape.Area`` and ``Shape.Center`` (and the edges' and wires' ``Center``) are
answered by propgeo, and every call is recorded with OCCT's own answer beside ours.

For each call, OCCT's value is computed by the original method and timed; ours by
``pg.mass_properties`` / ``pg.surface_properties`` / ``pg.linear_properties`` as cadquery's
lookup table chooses the rule (volume for solids and compounds, area for faces and shells,
length for edges and wires), and timed. With ``PROPGEO_CQ_MODE=answer`` (the default) ours is
returned, so a test fails wherever ours differs beyond its tolerance or we refuse; with
``observe`` OCCT's is, so the suite runs as it does without us. Where the two differ by more
than our estimate plus the file band, the referee (an independent tessellation of the same
shape) says who is off. Records are JSON lines at ``$PROPGEO_CQ_RECORD``.
"""

from __future__ import annotations

import json
import math
import os
import time
import traceback

_STATE = {"test": ""}


def _vec(v):
    return [float(v.x), float(v.y), float(v.z)]


def _number(v):
    if isinstance(v, (int, float)):
        return float(v)
    return [float(x) for x in v]


def _kind(shape) -> str:
    try:
        return shape.ShapeType()
    except Exception:  # noqa: BLE001 - a shape cadquery cannot type
        return "?"


def _ours(method: str, shape):
    """(value, estimate, band, referee-able) of our answer for ``method`` on ``shape``."""
    import propgeo_occ as pg

    kind = _kind(shape)
    if method == "Volume" and kind in ("Face", "Shell"):  # cadquery's table: the "mass" of a face or shell is its area
        p = pg.surface_properties(shape)
        return p.area, p.area_error, 0.0
    if method == "Volume" and kind in ("Edge", "Wire"):  # ... and of an edge or wire its length
        lp = pg.linear_properties(shape)
        return lp.length, lp.length_error, 0.0
    if method == "Volume":
        p = pg.mass_properties(shape)
        return p.volume, p.error.volume, 0.0
    if method == "Area":
        p = pg.surface_properties(shape)
        return p.area, p.area_error, 0.0
    # Center: the centroid of what the shape is made of, as cadquery's table picks it (a vertex
    # is its own point there, with no integral: cadquery answers that without any rule)
    if kind == "Vertex":
        from OCP.BRep import BRep_Tool
        from OCP.TopoDS import TopoDS

        pt = BRep_Tool.Pnt_s(TopoDS.Vertex_s(shape.wrapped))
        return [pt.X(), pt.Y(), pt.Z()], [0.0, 0.0, 0.0], 0.0
    if kind in ("Edge", "Wire"):
        p = pg.linear_properties(shape)
        return p.centroid.tolist(), p.centroid_error.tolist(), 0.0
    if kind in ("Face", "Shell"):
        p = pg.surface_properties(shape)
        return p.centroid.tolist(), p.centroid_error.tolist(), 0.0
    try:
        p = pg.mass_properties(shape)
        return p.centroid.tolist(), p.error.centroid.tolist(), 0.0
    except pg.NoVolumeError:  # a compound of faces or of edges: the centroid of those
        try:
            s = pg.surface_properties(shape)
            return s.centroid.tolist(), s.centroid_error.tolist(), 0.0
        except pg.NoAreaError:
            lp = pg.linear_properties(shape)
            return lp.centroid.tolist(), lp.centroid_error.tolist(), 0.0


def _record(row: dict) -> None:
    path = os.environ.get("PROPGEO_CQ_RECORD")
    if path:
        with open(path, "a", encoding="utf-8") as f:
            f.write(json.dumps(row, allow_nan=False, default=str) + "\n")


def _size(shape) -> float:
    try:
        return float(shape.BoundingBox().DiagonalLength)
    except Exception:  # noqa: BLE001 - an empty shape has no box
        return 0.0


ROUNDOFF = 64 * 2.220446049250313e-16  # OCCT's own round-off, of the shape's size (its value carries no estimate)


def _differs(ours, occt, est, band, size=0.0) -> bool:
    """|ours − OCCT's| beyond our estimate, the band and OCCT's round-off."""
    if isinstance(ours, list):
        return any(abs(a - b) > e + band + ROUNDOFF * max(size, abs(b)) for a, b, e in zip(ours, occt, est))
    return abs(ours - occt) > est + band + ROUNDOFF * max(size, abs(occt))


def _referee(method: str, shape, ours, estimate, occt):
    from propgeo_occ.occ.referee import rule

    try:
        return rule(shape, method, ours, estimate, occt).to_dict()
    except Exception as exc:  # noqa: BLE001 - a referee that cannot run says so
        return {"side": "undecided", "error": f"{type(exc).__name__}: {exc}"[:300]}


def _wrap(cls, method: str):
    original = getattr(cls, method)

    def answered(self, *args, **kwargs):
        t0 = time.perf_counter()
        occt = original(self, *args, **kwargs)
        t_occt = time.perf_counter() - t0
        occt_value = _vec(occt) if method == "Center" else float(occt)
        row = {"test": _STATE["test"], "method": method, "type": _kind(self), "occt": occt_value, "occt_s": t_occt,
               "args": bool(args or kwargs), "size": _size(self)}
        t0 = time.perf_counter()
        try:
            ours, est, band = _ours(method, self)
        except Exception as exc:  # noqa: BLE001 - a refusal (or our bug): recorded, then raised in answer mode
            row.update(ours=None, ours_s=time.perf_counter() - t0, refused=f"{type(exc).__name__}: {exc}"[:400],
                       internal=not _is_refusal(exc))
            if row["internal"]:
                row["trace"] = traceback.format_exc()[-1500:]
            _record(row)
            if os.environ.get("PROPGEO_CQ_MODE", "answer") == "answer":
                raise
            return occt
        row.update(ours=ours, ours_s=time.perf_counter() - t0, estimate=est, band=band, refused=None)
        finite = all(math.isfinite(x) for x in (ours if isinstance(ours, list) else [ours]))
        if finite and _differs(ours, occt_value, est, band, row["size"]):
            asked = {"Face": "Area", "Shell": "Area", "Edge": "Length", "Wire": "Length"}.get(row["type"], method) \
                if method == "Volume" else method  # what cadquery's Volume() means for that kind
            row["referee"] = _referee(asked, self, ours, est, occt_value)
        _record(row)
        if os.environ.get("PROPGEO_CQ_MODE", "answer") != "answer":
            return occt
        if method == "Center":
            return type(occt)(*ours)
        return ours

    answered.__wrapped__ = original
    setattr(cls, method, answered)


def _is_refusal(exc: BaseException) -> bool:
    from propgeo_occ.errors import PropgeoError

    return isinstance(exc, PropgeoError)


def pytest_configure(config):
    from cadquery.occ_impl import shapes

    for method in ("Volume", "Area", "Center"):
        _wrap(shapes.Shape, method)
    _wrap(shapes.Mixin1D, "Center")


def pytest_runtest_logstart(nodeid, location):
    _STATE["test"] = nodeid
