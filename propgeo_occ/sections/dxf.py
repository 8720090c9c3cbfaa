"""Plane figures from DXF drawings (ezdxf): every entity becomes an exact NURBS curve.

LINE, ARC, CIRCLE, LWPOLYLINE / POLYLINE (bulges are exact arcs), ELLIPSE (an affine image of a
rational circle) and SPLINE (its own control points, knots and weights) are read in their
object coordinate systems and mapped to world coordinates through the OCS matrix, so arcs drawn
with extrusion (0, 0, -1) come out right. All entities must lie in one plane z = const.
Curve ends are joined when closer than the chaining tolerance (default
:data:`TOL.dxf_join` times the drawing's size, or an absolute ``tol``), and snapped together.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..errors import PropgeoError, SectionError
from ..io import regular_file
from ..nurbs import NurbsCurve, make_arc, make_circle, make_line
from .figure import PlaneFigure
from ..settings import TOL

SUPPORTED = ("LINE", "ARC", "CIRCLE", "LWPOLYLINE", "POLYLINE", "ELLIPSE", "SPLINE")


def _label(e) -> str:
    return f"{e.dxftype()} #{e.dxf.handle}"


def _ocs_matrix(e) -> np.ndarray:
    """3×3 matrix mapping OCS coordinates of entity ``e`` to WCS (columns: the OCS axes)."""
    ocs = e.ocs()
    return np.array([list(ocs.ux), list(ocs.uy), list(ocs.uz)]).T


def _to_wcs(curve2d: NurbsCurve, e, z: float) -> NurbsCurve:
    ctrl = np.column_stack([curve2d.ctrl, np.full(curve2d.ctrl.shape[0], z)])
    return NurbsCurve(curve2d.degree, curve2d.knots, ctrl @ _ocs_matrix(e).T, curve2d.weights)


def _bulge_curve(p0: np.ndarray, p1: np.ndarray, bulge: float) -> NurbsCurve:
    """The polyline segment p0 -> p1 with DXF bulge ``tan(θ/4)`` (θ > 0 counter-clockwise)."""
    if bulge == 0.0:
        return make_line(p0, p1)
    theta = 4.0 * math.atan(bulge)
    d = p1 - p0
    c = math.hypot(*d)
    left = np.array([-d[1], d[0]]) / c
    center = 0.5 * (p0 + p1) + left * (0.5 * c / math.tan(0.5 * theta))
    r = 0.5 * c / abs(math.sin(0.5 * theta))
    v = p0 - center
    return make_arc(center, r, math.atan2(v[1], v[0]), theta, endpoints=(p0, p1))


def _polyline_curves(e, label: str):
    """(curve in WCS, label) per non-degenerate segment of an LWPOLYLINE or POLYLINE."""
    if e.dxftype() == "LWPOLYLINE":
        rows = np.array([(x, y, b) for x, y, b in e.get_points("xyb")], dtype=float)
        z = float(e.dxf.elevation)
        closed, ocs_based = bool(e.closed), True
    else:
        if e.is_polygon_mesh or e.is_poly_face_mesh:
            raise SectionError(f"unsupported entity {label}: a polygon mesh, not a boundary curve")
        loc = [v.dxf.location for v in e.vertices]
        rows = np.array([(p[0], p[1], v.dxf.bulge) for p, v in zip(loc, e.vertices)], dtype=float)
        ocs_based = e.is_2d_polyline
        z = float(e.dxf.elevation[2]) if ocs_based else 0.0
        zs = np.array([p[2] for p in loc], dtype=float)
        closed = bool(e.is_closed)
        if not ocs_based:  # 3D polyline: straight segments in WCS
            pts = np.column_stack([rows[:, :2], zs])
            pairs = list(zip(pts[:-1], pts[1:])) + ([(pts[-1], pts[0])] if closed else [])
            return [(make_line(a, b), f"{label} segment {k + 1}") for k, (a, b) in enumerate(pairs)
                    if np.linalg.norm(b - a) > 0]
    n = len(rows)
    out = []
    for k in range(n if closed else n - 1):  # over the polyline's vertices (input entities)
        p0, p1, b = rows[k, :2], rows[(k + 1) % n, :2], rows[k, 2]
        if math.hypot(*(p1 - p0)) == 0.0:
            continue  # a repeated vertex is no segment
        out.append((_to_wcs(_bulge_curve(p0, p1, b), e, z), f"{label} segment {k + 1}"))
    return out


def _entity_curves(e):
    """Exact WCS NURBS curves of one entity, with labels."""
    kind, label = e.dxftype(), _label(e)
    if kind == "LINE":
        return [(make_line(np.array(e.dxf.start, float), np.array(e.dxf.end, float)), label)]
    if kind in ("ARC", "CIRCLE"):
        center = np.array(e.dxf.center, float)
        r = float(e.dxf.radius)
        if not r > 0:
            raise SectionError(f"{label} has radius {r:g}")
        if kind == "CIRCLE":
            arc = make_circle(center[:2], r)
        else:
            a0, a1 = math.radians(e.dxf.start_angle), math.radians(e.dxf.end_angle)
            sweep = (a1 - a0) % (2 * math.pi) or 2 * math.pi
            arc = make_arc(center[:2], r, a0, sweep)
        return [(_to_wcs(arc, e, float(center[2])), label)]
    if kind in ("LWPOLYLINE", "POLYLINE"):
        return _polyline_curves(e, label)
    if kind == "ELLIPSE":
        c = np.array(e.dxf.center, float)
        major = np.array(e.dxf.major_axis, float)
        normal = np.array(e.dxf.extrusion, float)
        minor = float(e.dxf.ratio) * np.cross(normal / np.linalg.norm(normal), major)
        t0, t1 = float(e.dxf.start_param), float(e.dxf.end_param)
        sweep = (t1 - t0) % (2 * math.pi) or 2 * math.pi
        unit = make_arc(np.zeros(2), 1.0, t0, sweep)
        ctrl = c + unit.ctrl[:, :1] * major + unit.ctrl[:, 1:] * minor
        return [(NurbsCurve(2, unit.knots, ctrl, unit.weights), label)]
    if kind == "SPLINE":
        ctrl = np.array(e.control_points, float)
        if ctrl.size == 0:
            raise SectionError(
                f"{label} is defined by fit points only; its curve depends on the CAD system's "
                "interpolation (save it with control points)"
            )
        w = np.array(e.weights, float) if len(e.weights) else np.ones(len(ctrl))
        try:
            return [(NurbsCurve(int(e.dxf.degree), np.array(e.knots, float), ctrl, w), label)]
        except ValueError as exc:
            raise SectionError(f"{label}: invalid spline ({exc})") from None
    raise SectionError(f"unsupported entity {label} (supported: {', '.join(SUPPORTED)})")


def read_dxf(path: str | Path, tol: float | None = None) -> PlaneFigure:
    """The plane figure drawn in a DXF file's model space (see the module notes)."""
    import ezdxf  # noqa: PLC0415  (only DXF input needs it)

    path = Path(path)
    try:
        regular_file(path, "DXF file")
    except PropgeoError as exc:
        raise SectionError(str(exc)) from None
    try:
        doc = ezdxf.readfile(str(path))
    except OSError as exc:
        raise SectionError(f"cannot read DXF file {path}: {exc.strerror or exc}") from None
    except Exception as exc:  # ezdxf.DXFStructureError and friends: a broken file
        raise SectionError(f"{path}: not a readable DXF file ({type(exc).__name__}: {exc})") from None
    curves, labels = [], []
    try:
        for e in doc.modelspace():
            for c, name in _entity_curves(e):
                curves.append(c)
                labels.append(name)
    except SectionError as exc:
        raise SectionError(f"{path}: {exc}") from None
    except Exception as exc:  # a malformed entity ezdxf could not interpret
        raise SectionError(f"{path}: unreadable entity ({type(exc).__name__}: {exc})") from None
    if not curves:
        raise SectionError(f"{path}: no boundary curves in the model space")
    ctrl = np.concatenate([c.ctrl for c in curves])
    size = float(np.linalg.norm(ctrl.max(0) - ctrl.min(0)))
    tol = TOL.dxf_join * size if tol is None else float(tol)
    z = ctrl[:, 2]
    for c, name in zip(curves, labels):  # the plane check: every control point at one z
        off = np.abs(c.ctrl[:, 2] - z[0])
        if off.max() > tol:
            raise SectionError(
                f"{path}: {name} is out of the drawing plane z = {z[0]:.6g} (by {off.max():.3g}; "
                "a section must be drawn in one plane z = const)"
            )
    flat = [NurbsCurve(c.degree, c.knots, c.ctrl[:, :2], c.weights) for c in curves]
    units = _units(doc)
    try:
        return PlaneFigure.from_curves(flat, labels, tol, units=units, source=str(path))
    except SectionError as exc:
        raise SectionError(f"{path}: {exc}") from None


_INSUNITS = {1: "in", 2: "ft", 4: "mm", 5: "cm", 6: "m", 7: "km", 8: "µin", 9: "mil", 10: "yd",
             11: "Å", 12: "nm", 13: "µm", 14: "dm"}


def _units(doc) -> str | None:
    try:
        return _INSUNITS.get(int(doc.header.get("$INSUNITS", 0)))
    except (TypeError, ValueError):
        return None
