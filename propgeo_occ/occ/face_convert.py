"""OCCT faces as our trimmed NURBS faces, exactly.

The surface becomes a NURBS surface: B-spline and Bézier surfaces as they are; planes,
cylinders, cones, spheres, tori, surfaces of revolution and of linear extrusion by our exact
constructions (rational quadratic arcs). Where OCCT parametrises by angle, the trimming loops
stay in that angle space and the face carries an exact :class:`ArcParamMap` to the NURBS
parameter. Offset and other surfaces without an exact form are converted with a measured
error (:mod:`.approximate`), which the face carries into every estimate. The trimming loops are the edges' p-curves (converted exactly to 2D NURBS), walked in
wire order with their orientation, on the FORWARD face so the face's region is on their left;
seam edges give their two p-curves, degenerated edges their p-curve on the pole line.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from OCP.BRep import BRep_Tool
from OCP.BRepAdaptor import BRepAdaptor_Curve
from OCP.BRepLib import BRepLib_ValidateEdge
from OCP.BRepTools import BRepTools, BRepTools_WireExplorer
from OCP.GCPnts import GCPnts_AbscissaPoint
from OCP.Geom import (Geom_BSplineCurve, Geom_BSplineSurface, Geom_BezierCurve, Geom_BezierSurface, Geom_Circle,
                      Geom_ConicalSurface, Geom_CylindricalSurface, Geom_Ellipse, Geom_Line, Geom_OffsetSurface, Geom_Plane,
                      Geom_RectangularTrimmedSurface, Geom_SphericalSurface, Geom_SurfaceOfLinearExtrusion,
                      Geom_SurfaceOfRevolution, Geom_ToroidalSurface, Geom_TrimmedCurve)
from OCP.Geom2d import (Geom2d_BSplineCurve, Geom2d_BezierCurve, Geom2d_Circle, Geom2d_Ellipse, Geom2d_Line,
                        Geom2d_TrimmedCurve)
from OCP.Geom2dConvert import Geom2dConvert, Geom2dConvert_ApproxCurve
from OCP.GeomAbs import GeomAbs_C2
from OCP.GeomConvert import GeomConvert, GeomConvert_ApproxCurve
from OCP.ShapeFix import ShapeFix_Edge
from OCP.TopAbs import TopAbs_EDGE, TopAbs_FORWARD, TopAbs_REVERSED, TopAbs_WIRE
from OCP.TopExp import TopExp, TopExp_Explorer
from OCP.TopLoc import TopLoc_Location
from OCP.TopoDS import TopoDS
from OCP.gp import gp_TrsfForm

from ..errors import GeometryError
from ..nurbs import ArcParamMap, NurbsCurve, NurbsSurface, make_arc, make_line
from ..brep import CoEdge, TrimmedFace
from ..solids.revolve import revolved_surface
from ..settings import TOL
from .approximate import Converted, approximated, equivalent_offset, measured, offset_fit
from .step_io import raise_if_out_of_memory



def _pnt(p) -> np.ndarray:
    return np.array([p.X(), p.Y(), p.Z()])


def _frame(ax3):
    """Origin, X, Y of a gp_Ax3 (Y as stored: an indirect frame keeps its handedness)."""
    return _pnt(ax3.Location()), _pnt(ax3.XDirection()), _pnt(ax3.YDirection()), _pnt(ax3.Direction())


def _knots_from(occ_knots, occ_mults) -> np.ndarray:
    k = [occ_knots.Value(i) for i in range(occ_knots.Lower(), occ_knots.Upper() + 1)]
    m = [occ_mults.Value(i) for i in range(occ_mults.Lower(), occ_mults.Upper() + 1)]
    return np.repeat(np.array(k), np.array(m))


def nurbs_from_bspline_surface(bs) -> NurbsSurface:
    """Our NurbsSurface from a Geom_BSplineSurface (a non-periodic copy: same parametrisation)."""
    bs = bs.Copy()
    if bs.IsUPeriodic():
        bs.SetUNotPeriodic()
    if bs.IsVPeriodic():
        bs.SetVNotPeriodic()
    nu, nv = bs.NbUPoles(), bs.NbVPoles()
    poles = bs.Poles()
    ctrl = np.array([[_pnt(poles.Value(i, j)) for j in range(1, nv + 1)] for i in range(1, nu + 1)])
    if bs.IsURational() or bs.IsVRational():
        w = bs.Weights()
        weights = np.array([[w.Value(i, j) for j in range(1, nv + 1)] for i in range(1, nu + 1)])
    else:
        weights = np.ones((nu, nv))
    ku = _knots_from(bs.UKnots(), bs.UMultiplicities())
    kv = _knots_from(bs.VKnots(), bs.VMultiplicities())
    return NurbsSurface.trusted(bs.UDegree(), bs.VDegree(), ku, kv, ctrl, weights)  # OCCT checked it


def nurbs_from_bspline_curve(bc, dim: int) -> NurbsCurve:
    bc = bc.Copy()
    if bc.IsPeriodic():
        bc.SetNotPeriodic()
    n = bc.NbPoles()
    poles = bc.Poles()
    pts = [poles.Value(i) for i in range(1, n + 1)]
    ctrl = np.array([[p.X(), p.Y()] for p in pts]) if dim == 2 else np.array([_pnt(p) for p in pts])
    if bc.IsRational():
        w = bc.Weights()
        weights = np.array([w.Value(i) for i in range(1, n + 1)])
    else:
        weights = np.ones(n)
    return NurbsCurve.trusted(bc.Degree(), _knots_from(bc.Knots(), bc.Multiplicities()), ctrl, weights)  # OCCT checked it


# --- 3D curves (basis curves of revolution and extrusion surfaces) -----------------------------
def curve_as_nurbs(curve, t0: float, t1: float, size: float):
    """A Geom_Curve on [t0, t1] as (NurbsCurve, ArcParamMap or None, approximation tolerance)."""

    while isinstance(curve, Geom_TrimmedCurve):
        curve = curve.BasisCurve()
    if isinstance(curve, Geom_Line):
        p, d = _pnt(curve.Position().Location()), _pnt(curve.Position().Direction())
        line = make_line(p + t0 * d, p + t1 * d)
        return NurbsCurve(1, np.array([t0, t0, t1, t1]), line.ctrl, line.weights), None, 0.0
    if isinstance(curve, (Geom_Circle, Geom_Ellipse)):
        ax = curve.Position()
        o, x, y = _pnt(ax.Location()), _pnt(ax.XDirection()), _pnt(ax.YDirection())
        if isinstance(curve, Geom_Circle):
            rx = ry = curve.Radius()
        else:
            rx, ry = curve.MajorRadius(), curve.MinorRadius()
        arc = make_arc(o, 1.0, t0, t1 - t0, x_axis=rx * x, y_axis=ry * y, multi_turn=True)
        return arc, ArcParamMap(t0, t1 - t0), 0.0
    if isinstance(curve, Geom_BSplineCurve):
        return nurbs_from_bspline_curve(curve, 3), None, 0.0
    if isinstance(curve, Geom_BezierCurve):
        return nurbs_from_bspline_curve(GeomConvert.CurveToBSplineCurve_s(curve), 3), None, 0.0
    tol = TOL.approx * size
    approx = GeomConvert_ApproxCurve(Geom_TrimmedCurve(curve, t0, t1), tol, GeomAbs_C2, 200, 14)
    if not approx.HasResult():
        raise GeometryError(f"cannot represent a {type(curve).__name__} as NURBS")
    return nurbs_from_bspline_curve(approx.Curve(), 3), None, max(approx.MaxError(), tol)


def _transpose(s: NurbsSurface) -> NurbsSurface:
    return NurbsSurface.trusted(s.degree_v, s.degree_u, s.knots_v, s.knots_u, s.ctrl.transpose(1, 0, 2), s.weights.T)


def _revolution(profile: NurbsCurve, origin, x, y, u0: float, u1: float) -> NurbsSurface:
    """Revolve ``profile`` (drawn at angle 0, i.e. in the half-plane of ``x``) from angle u0 to u1
    in the rotation that takes x towards y, as a surface with parameters (angle, profile)."""
    axis = np.cross(x, y)
    axis /= np.linalg.norm(axis)
    from ..solids.revolve import rotation_matrix

    rot = rotation_matrix(axis, u0)
    start = NurbsCurve(profile.degree, profile.knots, (profile.ctrl - origin) @ rot.T + origin, profile.weights)
    return _transpose(revolved_surface(start, origin, axis, u1 - u0, multi_turn=True))


def surface_as_nurbs(surface, bounds, size: float) -> Converted:
    """A Geom_Surface over the face's UV ``bounds`` as NURBS with its parameter maps and, for a
    surface that has no exact form, the measured bounds of the approximation
    (:mod:`.approximate`)."""

    u0, u1, v0, v1 = bounds
    while isinstance(surface, Geom_RectangularTrimmedSurface):
        surface = surface.BasisSurface()
    ident = (None, None)
    if isinstance(surface, Geom_Plane):
        o, x, y, _ = _frame(surface.Position())
        corners = np.array([[o + u * x + v * y for v in (v0, v1)] for u in (u0, u1)])
        return Converted(NurbsSurface(1, 1, [u0, u0, u1, u1], [v0, v0, v1, v1], corners, np.ones((2, 2))), ident)
    if isinstance(surface, (Geom_CylindricalSurface, Geom_ConicalSurface)):
        o, x, y, z = _frame(surface.Position())
        if isinstance(surface, Geom_CylindricalSurface):
            r0, sa = surface.Radius(), 0.0
        else:
            r0, sa = surface.RefRadius(), surface.SemiAngle()
        # profile at angle 0: O + (r0 + v sin a) X + v cos a Z (Z along OCCT's main direction)
        pts = [o + (r0 + v * math.sin(sa)) * x + v * math.cos(sa) * z for v in (v0, v1)]
        profile = NurbsCurve(1, np.array([v0, v0, v1, v1]), np.array(pts), np.ones(2))
        return Converted(_revolution(profile, o, x, y, u0, u1), (ArcParamMap(u0, u1 - u0), None))
    if isinstance(surface, (Geom_SphericalSurface, Geom_ToroidalSurface)):
        o, x, y, z = _frame(surface.Position())
        if isinstance(surface, Geom_SphericalSurface):
            big, small = 0.0, surface.Radius()
        else:
            big, small = surface.MajorRadius(), surface.MinorRadius()
        profile = make_arc(o + big * x, 1.0, v0, v1 - v0, x_axis=small * x, y_axis=small * z, multi_turn=True)
        return Converted(_revolution(profile, o, x, y, u0, u1), (ArcParamMap(u0, u1 - u0), ArcParamMap(v0, v1 - v0)))
    if isinstance(surface, Geom_SurfaceOfRevolution):
        ax = surface.Axis()
        o, d = _pnt(ax.Location()), _pnt(ax.Direction())
        profile, vmap, tol = curve_as_nurbs(surface.BasisCurve(), v0, v1, size)
        # any x ⟂ d; the basis curve already sits at angle 0
        x = np.cross(d, [1.0, 0, 0]) if abs(d[0]) < 0.9 else np.cross(d, [0, 1.0, 0])
        x /= np.linalg.norm(x)
        y = np.cross(d, x)
        return _checked(surface, Converted(_revolution(profile, o, x, y, u0, u1), (ArcParamMap(u0, u1 - u0), vmap)),
                        tol, bounds)
    if isinstance(surface, Geom_SurfaceOfLinearExtrusion):
        d = _pnt(surface.Direction())
        curve, umap, tol = curve_as_nurbs(surface.BasisCurve(), u0, u1, size)
        ctrl = np.stack([curve.ctrl + v0 * d, curve.ctrl + v1 * d], axis=1)
        w = np.repeat(curve.weights[:, None], 2, axis=1)
        return _checked(surface, Converted(NurbsSurface(curve.degree, 1, curve.knots, [v0, v0, v1, v1], ctrl, w),
                                           (umap, None)), tol, bounds)
    if isinstance(surface, Geom_BSplineSurface):
        return Converted(nurbs_from_bspline_surface(surface), ident)
    if isinstance(surface, Geom_BezierSurface):
        return Converted(nurbs_from_bspline_surface(GeomConvert.SurfaceToBSplineSurface_s(surface)), ident)
    tol = TOL.approx * size
    if isinstance(surface, Geom_OffsetSurface):
        exact = equivalent_offset(surface, bounds, size)
        if exact is not None:
            return surface_as_nurbs(exact, bounds, size)
        try:
            basis = surface_as_nurbs(surface.BasisSurface(), bounds, size)
        except GeometryError:
            basis = None
        if basis is not None and basis.distance == 0.0:
            fit = offset_fit(basis.surface, basis.maps, surface.Offset(), bounds, tol)
            if fit is not None:  # checked against OCCT's own offset (its normal, its parameters) too
                distance, area = measured(surface, fit.surface, fit.maps, bounds)
                if distance <= 10 * max(fit.distance, tol):
                    return Converted(fit.surface, fit.maps, max(fit.distance, distance), max(fit.area, area))
    return approximated(surface, bounds, tol, nurbs_from_bspline_surface)


def _checked(surface, conv: Converted, tol: float, bounds) -> Converted:
    """``conv`` as it is when its curve was exact (``tol`` 0), else with its error measured
    against the true surface."""
    if tol == 0.0:
        return conv
    distance, area = measured(surface, conv.surface, conv.maps, bounds)
    return Converted(conv.surface, conv.maps, max(distance, tol), area)


# --- p-curves ----------------------------------------------------------------------------------
def pcurve_as_nurbs(curve2d, first: float, last: float, size: float) -> tuple[NurbsCurve, ArcParamMap | None, bool]:
    """A p-curve on [first, last] as (curve in the edge's direction, edge parameter ↦ curve
    parameter map or None, whether the curve keeps the edge's parametrisation). Lines,
    B-splines and Bézier curves keep it; circles and ellipses become our exact arcs with their
    angle map; other curves are converted (or approximated) by OCCT without a known map."""

    basis = curve2d
    while isinstance(basis, Geom2d_TrimmedCurve):
        basis = basis.BasisCurve()
    if isinstance(basis, (Geom2d_Circle, Geom2d_Ellipse)) and last > first:
        ax = basis.Position()
        o = np.array([ax.Location().X(), ax.Location().Y()])
        x = np.array([ax.XDirection().X(), ax.XDirection().Y()])
        y = np.array([ax.YDirection().X(), ax.YDirection().Y()])
        rx, ry = (basis.Radius(), basis.Radius()) if isinstance(basis, Geom2d_Circle) else (basis.MajorRadius(), basis.MinorRadius())
        arc = make_arc(o, 1.0, first, last - first, x_axis=rx * x, y_axis=ry * y, multi_turn=True)
        return arc, ArcParamMap(first, last - first), True
    if isinstance(basis, Geom2d_Line) and last > first:  # what OCCT's conversion gives, without its objects
        a, b = curve2d.Value(first), curve2d.Value(last)
        ctrl = np.array([[a.X(), a.Y()], [b.X(), b.Y()]])
        return NurbsCurve.trusted(1, np.array([first, first, last, last]), ctrl, np.ones(2)), None, True
    trimmed = Geom2d_TrimmedCurve(curve2d, first, last)
    kept = True
    try:
        bs = Geom2dConvert.CurveToBSplineCurve_s(trimmed)
    except Exception as exc:  # offset and other curves: approximate (the region, not the surface)
        raise_if_out_of_memory(exc, "a p-curve's conversion")
        approx = Geom2dConvert_ApproxCurve(trimmed, 1e-10 * size, GeomAbs_C2, 200, 14)
        if not approx.HasResult():
            raise GeometryError("a p-curve cannot be represented as NURBS") from None
        bs, kept = approx.Curve(), False
    c = nurbs_from_bspline_curve(bs, 2)
    a, b = c.domain
    # lines, B-splines and Bezier curves are converted by restricting their own parametrisation
    # (a segment of the same curve): only the domain needs checking; other curves also a point
    same_curve = isinstance(basis, (Geom2d_Line, Geom2d_BSplineCurve, Geom2d_BezierCurve))
    if kept and same_curve:
        kept = abs(a - first) <= 1e-12 * max(1.0, abs(first)) and abs(b - last) <= 1e-12 * max(1.0, abs(last))
    elif kept:  # the parametrisation is kept where the domain is the edge's and a point agrees
        mid = 0.5 * (first + last)
        p = curve2d.Value(mid)
        scale = max(float(np.abs(c.ctrl).max()), 1e-300)
        kept = (abs(a - first) <= 1e-12 * max(1.0, abs(first)) and abs(b - last) <= 1e-12 * max(1.0, abs(last))
                and float(np.hypot(*(c.points(np.array([mid]))[0] - (p.X(), p.Y())))) <= 1e-10 * scale)
    return c, None, kept


def _use_keys(face_fwd, uses: list, edge_key) -> dict:
    """{(edge key, forward): (deviation, length, allowed)} from :func:`edge_tolerances`' list (the
    same TopExp order on the face as located)."""

    out = {}
    exp = TopExp_Explorer(face_fwd, TopAbs_EDGE)
    for use in uses:
        if not exp.More():
            break
        edge = TopoDS.Edge_s(exp.Current())
        exp.Next()
        if use is not None:
            out[(edge_key(edge), edge.Orientation() != TopAbs_REVERSED)] = use
    return out


def _wire_uses(wire, face_fwd) -> list:
    """The wire's edge uses, in OCCT's loop order where its wire explorer visits them all;
    otherwise every use, in the wire's own order (to be chained by :func:`_chained`). The
    explorer connects uses by their vertices and, at a seam, by their p-curves' ends: where a
    p-curve misses the next by more than it tolerates (an NX seam whose two p-curves are 3.5e-7
    apart) it stops early, and the loop would lose the rest of its edges."""
    ordered = []
    we = BRepTools_WireExplorer(wire, face_fwd)
    while we.More():
        ordered.append(TopoDS.Edge_s(we.Current()))
        we.Next()
    uses = []
    exp = TopExp_Explorer(wire, TopAbs_EDGE)
    while exp.More():
        uses.append(TopoDS.Edge_s(exp.Current()))
        exp.Next()
    return ordered if len(ordered) == len(uses) else uses


def _loop_gaps(curves: list, order) -> np.ndarray:
    """The gaps between consecutive trimming curves of a cyclic loop taken in ``order``, each
    direction relative to the loop's extent in it."""
    start = np.array([curves[k].ctrl[0] for k in order])
    end = np.array([curves[k].ctrl[-1] for k in order])
    scale = np.maximum(np.ptp(np.concatenate([start, end]), axis=0), 1e-300)
    return np.abs(np.roll(start, -1, axis=0) - end).max(axis=1) / max(float(scale.max()), 1e-300)


def _chained(curves: list) -> list[int]:
    """The order of the trimming curves that follows each by the curve starting nearest to
    where it ends (from the first): a loop joined by its p-curves' ends, whatever the order of
    the uses it was given in."""
    start = np.array([c.ctrl[0] for c in curves])
    end = np.array([c.ctrl[-1] for c in curves])
    scale = np.maximum(np.ptp(np.concatenate([start, end]), axis=0), 1e-300)
    start, end = start / scale, end / scale
    left, chain = list(range(1, len(curves))), [0]
    while left:  # over a wire's edges (a handful), not over points
        d = np.linalg.norm(start[left] - end[chain[-1]], axis=1)
        chain.append(left.pop(int(np.argmin(d))))
    return chain


LOOP_JOIN = 1e-9  # a loop whose curves are this far apart (of its extent) is checked against its chained order


def _wire_loops(face_fwd, size: float, where: str, edge_key=None, deviations=None):
    """The face's trimming loops (in loop direction) and its coedges (see :class:`CoEdge`);
    ``edge_key(edge) -> int`` names the edges shared between faces (None: no coedges). A loop is
    taken in the order whose largest gap between consecutive p-curves is the smaller: OCCT's
    wire order, or the uses chained by their p-curves' ends (:func:`_chained`), which a wire
    whose explorer stops early or takes the wrong use of a seam needs."""

    loops, coedges = [], []
    exp = TopExp_Explorer(face_fwd, TopAbs_WIRE)
    while exp.More():
        wire = TopoDS.Wire_s(exp.Current())
        uses = _wire_uses(wire, face_fwd)
        found = []  # (curve in loop direction, coedge fields) per use with a range
        for edge in uses:
            c2d = BRep_Tool.CurveOnSurface_s(edge, face_fwd, 0.0, 0.0)
            if c2d is None:
                ShapeFix_Edge().FixAddPCurve(edge, face_fwd, False, 1e-7 * size)
                c2d = BRep_Tool.CurveOnSurface_s(edge, face_fwd, 0.0, 0.0)
                if c2d is None:
                    raise GeometryError(f"{where}: an edge has no p-curve and none can be rebuilt")
            first, last = BRep_Tool.Range_s(edge, face_fwd)
            if abs(last - first) > 0:
                curve, pmap, kept = pcurve_as_nurbs(c2d, first, last, size)
                forward = edge.Orientation() != TopAbs_REVERSED
                found.append((curve if forward else curve.reversed(), edge, curve, first, last, pmap, kept, forward))
        order = list(range(len(found)))
        if len(found) > 2:
            gaps = _loop_gaps([f[0] for f in found], order)
            if gaps.max() > LOOP_JOIN:
                chained = _chained([f[0] for f in found])
                if _loop_gaps([f[0] for f in found], chained).max() < gaps.max():
                    order = chained
        for pos, k in enumerate(order):
            _, edge, curve, first, last, pmap, kept, forward = found[k]
            if edge_key is not None:
                key = edge_key(edge)
                dev, length, allowed = (deviations or {}).get((key, forward), (math.inf, math.inf, math.inf))
                coedges.append(CoEdge(key, curve, first, last, pmap, kept and BRep_Tool.SameParameter_s(edge), forward,
                                      len(loops), pos, BRep_Tool.Degenerated_s(edge), dev, length, allowed))
        if found:
            loops.append(tuple(found[k][0] for k in order))
        exp.Next()
    return tuple(loops), tuple(coedges)


def _trim_bounds(uv_bounds, loops) -> tuple[float, float, float, float]:
    """The parameter rectangle an analytic surface is built over: OCCT's UV bounds, unless they
    reach far beyond the loops (a face made on an infinite surface whose p-curves came later,
    bounds of ±2e100): then the loops' own box, so the NURBS keeps its digits."""
    u0, u1, v0, v1 = uv_bounds
    pts = np.concatenate([c.ctrl for loop in loops for c in loop]) if loops else np.zeros((0, 2))
    if not pts.size:
        return u0, u1, v0, v1
    lo, hi = pts.min(0), pts.max(0)
    ext = np.maximum(hi - lo, 1e-300)
    out = [u0, u1, v0, v1]
    for d, (a, b) in enumerate(((u0, u1), (v0, v1))):
        if not (math.isfinite(a) and math.isfinite(b)) or (b - a) > 4 * ext[d] + 1e-9 * max(1.0, abs(lo[d])):
            out[2 * d], out[2 * d + 1] = float(lo[d]), float(hi[d])
    return out[0], out[1], out[2], out[3]


def face_as_trimmed(face, *, name: str, size: float, edge_key=None) -> TrimmedFace:
    """An OCCT face (any orientation, any location) as a TrimmedFace; ``edge_key(edge) -> int``
    names its edges so that the faces sharing one can be closed along it (see :class:`CoEdge`)."""

    fwd = TopoDS.Face_s(face.Oriented(TopAbs_FORWARD))
    surface = BRep_Tool.Surface_s(fwd)  # a located copy when the face has a location
    if surface is None:
        raise GeometryError(f"{name}: the face has no surface (a tessellated-only face?)")
    edge_tol, uncertain, uncertain_volume, uses = edge_tolerances(fwd)
    deviations = _use_keys(fwd, uses, edge_key) if edge_key is not None else {}
    loops, coedges = _wire_loops(fwd, size, name, edge_key, deviations)
    u0, u1, v0, v1 = _trim_bounds(BRepTools.UVBounds_s(fwd), loops)
    if not all(map(math.isfinite, (u0, u1, v0, v1))) or u1 <= u0 or v1 <= v0:
        raise GeometryError(f"{name}: empty or unbounded parameter range")
    conv = surface_as_nurbs(surface, (u0, u1, v0, v1), size)
    nurbs, maps, tol = conv.surface, conv.maps, conv.distance
    reversed_ = face.Orientation() == TopAbs_REVERSED
    face_obj = TrimmedFace(nurbs, loops or ((),), reversed_, name, maps, tol, edge_tol, uncertain, uncertain_volume,
                           coedges, conv.area) if loops else None
    (du0, du1), (dv0, dv1) = (face_obj.trim_domain() if face_obj else nurbs.domain)
    if not loops or _is_natural_rectangle(loops, (du0, du1, dv0, dv1)):
        # The face is the whole parameter rectangle (the surface was built over exactly these
        # bounds): an untrimmed face, integrated span by span, with no parameter map needed.
        # Its coedges stay, snapped onto the rectangle it is integrated over (their p-curves lie on
        # it to 1e-12: left as they are, the closing ribbons would start 1e-12 of a turn away).
        coedges = tuple(dataclasses.replace(c, curve=_snapped(c.curve, (du0, du1, dv0, dv1))) for c in coedges)
        return TrimmedFace(nurbs, (), reversed_, name, maps if coedges else (None, None), tol, edge_tol, uncertain,
                           uncertain_volume, coedges, conv.area)
    return face_obj


def edge_tolerances(face) -> tuple[float, float, float, list]:
    """(largest edge tolerance or deviation, uncertain area, uncertain volume, per edge use in
    TopExp order (deviation, length, the tolerance the file states for it: the edge's or its
    vertices', the larger) or None for degenerated ones) of a face. The uncertain area is Σ over its
    edges of length × how far the edge's p-curve on this face strays from its 3D curve: the
    width of the sliver by which the face's boundary is undefined. The deviation is OCCT's
    measure (BRepLib_ValidateEdge, as BRepCheck does it), doubled for what falls between its
    control points; where it cannot be measured, the edge's tolerance. Exact geometry gives
    round-off; a file that breaks its own tolerances gives what it really does. A seam counts
    twice; degenerated edges have no length. The uncertain volume is Σ ½ (2 deviation)² × length:
    a closed surface whose boundary moves by that much within its faces changes its volume only
    by the slivers' cross-sections."""

    local = TopoDS.Face_s(face.Located(TopLoc_Location()))  # the curve-on-surface adaptor drops locations
    largest, total, volume = 0.0, 0.0, 0.0
    uses: list = []
    exp = TopExp_Explorer(local, TopAbs_EDGE)
    while exp.More():
        edge = TopoDS.Edge_s(exp.Current())
        exp.Next()
        if BRep_Tool.Degenerated_s(edge) or not BRep_Tool.IsGeometric_s(edge):
            uses.append(None)
            continue
        tol = BRep_Tool.Tolerance_s(edge)
        largest = max(largest, tol)
        # what the file allows the faces' boundary images to stray by along this edge: its own
        # tolerance, or its vertices' where they are larger (OCCT's validity: each image within it)
        allowed = max(tol, *(BRep_Tool.Tolerance_s(v) for v in (TopExp.FirstVertex_s(edge), TopExp.LastVertex_s(edge))
                             if not v.IsNull()))
        try:
            curve = BRepAdaptor_Curve(edge)
            length = GCPnts_AbscissaPoint.Length_s(curve)
            on_face = BRepAdaptor_Curve(edge, local)
            # the curve-on-surface lives in the frame before the adaptor's own transformation
            # (an edge placed inside its face); bring the 3D reference into that frame too
            moved = on_face.Trsf()
            reference = curve if moved.Form() == gp_TrsfForm.gp_Identity else BRepAdaptor_Curve(
                TopoDS.Edge_s(edge.Moved(TopLoc_Location(moved.Inverted()))))
            check = BRepLib_ValidateEdge(reference, on_face.CurveOnSurface(), BRep_Tool.SameParameter_s(edge))
            check.Process()
            measured = check.GetMaxDistance() if check.IsDone() else tol
        except Exception as exc:  # OCCT raises Standard_Failure subclasses: take the file's bound
            raise_if_out_of_memory(exc, "an edge's tolerance check")
            length, measured = float("nan"), tol
        largest = max(largest, measured)  # a file may break its own tolerance
        uses.append((2 * measured, length, allowed))
        if math.isfinite(length) and math.isfinite(measured):
            total += 2 * measured * length
            volume += 2 * measured * measured * length
    return largest, total, volume, uses


def _snapped(curve: NurbsCurve, bounds, rel: float = 1e-9) -> NurbsCurve:
    """``curve`` with every control coordinate within ``rel`` of the rectangle's extent from one
    of its sides set exactly onto it."""
    u0, u1, v0, v1 = bounds
    ctrl = curve.ctrl.copy()
    for d, (a, b) in enumerate(((u0, u1), (v0, v1))):
        tol = rel * (b - a)
        for side in (a, b):
            on = np.abs(ctrl[:, d] - side) <= tol
            ctrl[on, d] = side
    return NurbsCurve.trusted(curve.degree, curve.knots, ctrl, curve.weights)


def _is_natural_rectangle(loops, bounds, rel: float = 1e-12) -> bool:
    """True when the trim is one loop of straight iso-parametric pieces on the boundary of the
    rectangle ``bounds`` enclosing all of it (seams and degenerated edges included)."""
    if len(loops) != 1:
        return False
    u0, u1, v0, v1 = bounds
    du, dv = u1 - u0, v1 - v0
    loop = loops[0]
    p = np.concatenate([c.ctrl for c in loop])  # every curve's control points, curve after curve
    counts = np.array([len(c.ctrl) for c in loop])
    starts = np.cumsum(counts) - counts
    first, last = p[starts], p[starts + counts - 1]
    owner = np.repeat(np.arange(len(loop)), counts)
    d = (last - first)[owner]
    length = np.hypot(d[:, 0], d[:, 1])
    r = p - first[owner]
    off = np.abs(r[:, 0] * d[:, 1] - r[:, 1] * d[:, 0])  # |(p - p0) × d|
    if np.any((length > 0) & (off > rel * max(du, dv) * length)):  # a piece that is not straight
        return False
    on_u = np.minimum(np.abs(p[:, 0] - u0), np.abs(p[:, 0] - u1)) <= rel * du
    on_v = np.minimum(np.abs(p[:, 1] - v0), np.abs(p[:, 1] - v1)) <= rel * dv
    if not np.all(on_u | on_v):
        return False
    poly = first
    area = 0.5 * float(np.sum(poly[:, 0] * np.roll(poly[:, 1], -1) - np.roll(poly[:, 0], -1) * poly[:, 1]))
    return abs(area - du * dv) <= 1e-9 * du * dv
