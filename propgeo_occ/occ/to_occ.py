"""Our trimmed-NURBS solids as OCCT shapes: ``Geom_BSplineSurface`` faces bounded by their
trimming curves as p-curves (``Geom2d_BSplineCurve``), sewn into a closed, valid solid. The
NURBS we integrate is the NURBS we hand to OCCT and write to STEP, control point for control
point."""

from __future__ import annotations

import numpy as np

from ..errors import GeometryError
from ..nurbs import NurbsCurve, NurbsSurface
from ..brep import Solid, TrimmedFace


def _knots_mults(knots: np.ndarray):
    from OCP.TColStd import TColStd_Array1OfInteger, TColStd_Array1OfReal

    values, mults = np.unique(knots, return_counts=True)
    k = TColStd_Array1OfReal(1, len(values))
    m = TColStd_Array1OfInteger(1, len(values))
    for i, (x, c) in enumerate(zip(values, mults), start=1):  # OCCT arrays: element by element
        k.SetValue(i, float(x))
        m.SetValue(i, int(c))
    return k, m


def bspline_surface(s: NurbsSurface):
    """``Geom_BSplineSurface`` with the same degrees, knots, poles and weights."""
    from OCP.Geom import Geom_BSplineSurface
    from OCP.gp import gp_Pnt
    from OCP.TColgp import TColgp_Array2OfPnt
    from OCP.TColStd import TColStd_Array2OfReal

    nu, nv = s.weights.shape
    poles = TColgp_Array2OfPnt(1, nu, 1, nv)
    weights = TColStd_Array2OfReal(1, nu, 1, nv)
    ctrl = s.ctrl.tolist()
    w = s.weights.tolist()
    for i in range(nu):  # filling OCCT's arrays (its API has no bulk setter)
        for j in range(nv):
            poles.SetValue(i + 1, j + 1, gp_Pnt(*ctrl[i][j]))
            weights.SetValue(i + 1, j + 1, w[i][j])
    uk, um = _knots_mults(s.knots_u)
    vk, vm = _knots_mults(s.knots_v)
    return Geom_BSplineSurface(poles, weights, uk, vk, um, vm, s.degree_u, s.degree_v, False, False)


def bspline_curve(c: NurbsCurve):
    """``Geom2d_BSplineCurve`` for a 2D (u, v) trimming curve, ``Geom_BSplineCurve`` for a 3D one."""
    from OCP import Geom, Geom2d, gp, TColgp
    from OCP.TColStd import TColStd_Array1OfReal

    planar = c.dim == 2
    point = gp.gp_Pnt2d if planar else gp.gp_Pnt
    array = TColgp.TColgp_Array1OfPnt2d if planar else TColgp.TColgp_Array1OfPnt
    make = Geom2d.Geom2d_BSplineCurve if planar else Geom.Geom_BSplineCurve
    n = len(c.weights)
    poles = array(1, n)
    weights = TColStd_Array1OfReal(1, n)
    for i, (p, w) in enumerate(zip(c.ctrl.tolist(), c.weights.tolist()), start=1):
        poles.SetValue(i, point(*p))
        weights.SetValue(i, w)
    k, m = _knots_mults(c.knots)
    return make(poles, weights, k, m, c.degree, False)


def affine_image(surface: NurbsSurface, c: NurbsCurve) -> NurbsCurve | None:
    """The exact 3D image of a (u, v) curve on an affine surface (a bilinear parallelogram
    patch: our planar caps), or None when the surface is not affine."""
    if (surface.degree_u, surface.degree_v) != (1, 1) or surface.ctrl.shape[:2] != (2, 2) or surface.is_rational:
        return None
    p = surface.ctrl
    size = float(np.abs(p).max()) or 1.0
    if np.abs(p[1, 1] - p[1, 0] - p[0, 1] + p[0, 0]).max() > 1e-14 * size:
        return None
    (u0, u1), (v0, v1) = surface.domain
    eu, ev = (p[1, 0] - p[0, 0]) / (u1 - u0), (p[0, 1] - p[0, 0]) / (v1 - v0)
    matrix = np.column_stack([eu, ev])  # (3, 2)
    origin = p[0, 0] - u0 * eu - v0 * ev
    return NurbsCurve(c.degree, c.knots, c.ctrl @ matrix.T + origin, c.weights)


def _wire_on_surface(loop, surface: NurbsSurface, occ_surface, tol: float):
    from OCP.BRep import BRep_Builder
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge, BRepBuilderAPI_MakeWire
    from OCP.BRepLib import BRepLib

    mw = BRepBuilderAPI_MakeWire()
    builder = BRep_Builder()
    for c in loop:
        edge = BRepBuilderAPI_MakeEdge(bspline_curve(c), occ_surface).Edge()
        image = affine_image(surface, c)
        if image is not None:
            builder.UpdateEdge(edge, bspline_curve(image), tol)  # exact 3D curve
        else:
            BRepLib.BuildCurves3d_s(edge, tol)
        mw.Add(edge)
    if not mw.IsDone():
        raise GeometryError("a trimming loop does not form a connected wire in OCCT")
    return mw.Wire()


def face_to_occ(face: TrimmedFace, tol: float):
    """One trimmed face as a ``TopoDS_Face`` oriented outward."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace
    from OCP.ShapeFix import ShapeFix_Face

    surface = bspline_surface(face.surface)
    if not face.is_trimmed:
        mf = BRepBuilderAPI_MakeFace(surface, tol)
    else:
        wires = [_wire_on_surface(loop, face.surface, surface, tol) for loop in face.loops]
        areas = [_loop_area(loop) for loop in face.loops]
        outer = int(np.argmax(areas))
        mf = BRepBuilderAPI_MakeFace(surface, wires[outer], True)
        for k, w in enumerate(wires):
            if k != outer:
                mf.Add(w)
    if not mf.IsDone():
        raise GeometryError(f"OCCT could not build {face.name or 'a face'}")
    occ_face = mf.Face()
    if face.is_trimmed:
        fix = ShapeFix_Face(occ_face)
        fix.Perform()
        occ_face = fix.Face()
    return occ_face.Reversed() if face.reversed else occ_face


def _loop_area(loop) -> float:
    """Signed area of a (u, v) loop from its control polygons (enough to tell outer from holes)."""
    pts = np.concatenate([c.ctrl for c in loop])
    x, y = pts[:, 0], pts[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def solid_to_occ(solid: Solid, *, rel_tol: float = 1e-7):
    """Sew the faces of ``solid`` into a closed OCCT solid and check it.

    ``rel_tol`` times the control-box diagonal is the sewing tolerance. Raises
    :class:`GeometryError` if the result is not one closed, valid solid.
    """
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeSolid, BRepBuilderAPI_Sewing
    from OCP.BRepCheck import BRepCheck_Analyzer
    from OCP.BRepLib import BRepLib
    from OCP.BRep import BRep_Builder
    from OCP.TopAbs import TopAbs_FACE, TopAbs_SHELL
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS, TopoDS_Shell

    tol = rel_tol * solid.size
    sewing = BRepBuilderAPI_Sewing(tol)
    for face in solid.faces:
        sewing.Add(face_to_occ(face, tol * 1e-3))
    sewing.Perform()
    sewed = sewing.SewedShape()
    if sewed.ShapeType() == TopAbs_FACE:  # a single closed face (a sphere): its own shell
        shell = TopoDS_Shell()
        builder = BRep_Builder()
        builder.MakeShell(shell)
        builder.Add(shell, sewed)
        shell.Closed(True)
        sewed = shell
    exp = TopExp_Explorer(sewed, TopAbs_SHELL)
    shells = []
    while exp.More():
        shells.append(TopoDS.Shell_s(exp.Current()))
        exp.Next()
    if len(shells) != 1:
        raise GeometryError(f"sewing {solid.name or 'the solid'} gave {len(shells)} shells, expected one closed shell")
    if sewing.NbFreeEdges() > 0:
        raise GeometryError(f"{solid.name or 'solid'}: {sewing.NbFreeEdges()} free edges after sewing (not closed)")
    ms = BRepBuilderAPI_MakeSolid(shells[0])
    occ_solid = ms.Solid()
    BRepLib.OrientClosedSolid_s(occ_solid)
    if not BRepCheck_Analyzer(occ_solid).IsValid():
        raise GeometryError(f"{solid.name or 'solid'}: the sewn OCCT solid fails BRepCheck")
    return occ_solid
