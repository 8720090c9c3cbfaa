"""OCP-built shapes for tests of real-file cases that the corpus lacks (tests may use OCP; the
package keeps it in ``propgeo_occ/occ/``)."""

from __future__ import annotations

import math

from OCP.BRep import BRep_Builder, BRep_Tool
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge, BRepBuilderAPI_MakeFace, BRepBuilderAPI_MakeVertex, BRepBuilderAPI_MakeWire
from OCP.BRepCheck import BRepCheck_Analyzer
from OCP.BRepLib import BRepLib
from OCP.Geom2d import Geom2d_Line
from OCP.gp import gp_Dir2d, gp_Pnt2d
from OCP.TopLoc import TopLoc_Location
from OCP.TopoDS import TopoDS_Face, TopoDS_Shell, TopoDS_Solid, TopoDS_Wire

TOL = 1e-7
TWO_PI = 2 * math.pi


def slanted_band(surface, v0: float, v1: float, u0: float, shift: float):
    """The full band v0 <= v <= v1 of a u-periodic surface, as one face whose seam is slanted:
    its region is the parallelogram ``u0 + shift·t <= u <= u0 + 2π + shift·t`` (t = (v-v0)/(v1-v0)),
    so its p-curves span 2π + |shift| in u (a CATIA-style face past one period) while it covers
    the band exactly once. Returns (face, bottom edge, top edge)."""
    pa, pc = surface.Value(u0, v0), surface.Value(u0 + shift, v1)
    va, vc = BRepBuilderAPI_MakeVertex(pa).Vertex(), BRepBuilderAPI_MakeVertex(pc).Vertex()
    bottom = BRepBuilderAPI_MakeEdge(surface.VIso(v0), va, va, u0, u0 + TWO_PI).Edge()
    top = BRepBuilderAPI_MakeEdge(surface.VIso(v1), vc, vc, u0 + shift, u0 + shift + TWO_PI).Edge()
    direction = gp_Dir2d(shift, v1 - v0)
    right = Geom2d_Line(gp_Pnt2d(u0 + TWO_PI, v0), direction)
    left = Geom2d_Line(gp_Pnt2d(u0, v0), direction)
    seam = BRepBuilderAPI_MakeEdge(right, surface, va, vc, 0.0, math.hypot(shift, v1 - v0)).Edge()
    BRepLib.BuildCurve3d_s(seam, 1e-9)
    b = BRep_Builder()
    face = TopoDS_Face()
    b.MakeFace(face, surface, TopLoc_Location(), TOL)
    b.UpdateEdge(bottom, Geom2d_Line(gp_Pnt2d(0, v0), gp_Dir2d(1, 0)), face, TOL)
    b.UpdateEdge(top, Geom2d_Line(gp_Pnt2d(0, v1), gp_Dir2d(1, 0)), face, TOL)
    b.UpdateEdge(seam, right, left, face, TOL)
    for e, (p, q) in ((bottom, (u0, u0 + TWO_PI)), (top, (u0 + shift, u0 + shift + TWO_PI))):
        b.Range(e, p, q)  # OCCT moved the periodic range into [0, 2π)
    for e in (bottom, top, seam):
        b.Range(e, face, *BRep_Tool.Range_s(e))
    wire = TopoDS_Wire()
    b.MakeWire(wire)
    for e in (bottom, seam, top.Reversed(), seam.Reversed()):
        b.Add(wire, e)
    b.Add(face, wire)
    assert BRepCheck_Analyzer(face).IsValid()
    return face, bottom, top


def capped_band(surface, v0: float, v1: float, u0: float, shift: float):
    """The solid bounded by :func:`slanted_band` and two planar caps on its boundary circles
    (the surface's S_u × S_v must point out of the solid). Returns (solid, band face)."""
    face, bottom, top = slanted_band(surface, v0, v1, u0, shift)
    caps = [BRepBuilderAPI_MakeFace(BRepBuilderAPI_MakeWire(e).Wire(), True).Face() for e in (bottom, top)]
    b = BRep_Builder()
    shell = TopoDS_Shell()
    b.MakeShell(shell)
    for f in (face, caps[0].Reversed(), caps[1]):
        b.Add(shell, f)
    shell.Closed(True)
    solid = TopoDS_Solid()
    b.MakeSolid(solid)
    b.Add(solid, shell)
    assert BRepCheck_Analyzer(solid).IsValid()
    return solid, face


def square_with_a_pcurve_gap(delta: float):
    """The unit square of the plane z = 0 as one face whose top edge's p-curve is moved by
    ``delta`` in v (to v = 1 + δ), so consecutive p-curves miss each other by δ at two vertices;
    that edge's tolerance is raised to hold the face together (as a sloppy writer's file is).
    Closed by straight pieces the region is 1 × (1 + δ); its boundary is undefined by δ."""
    from OCP.Geom import Geom_Plane
    from OCP.gp import gp_Pln, gp_Pnt

    plane = Geom_Plane(gp_Pln())
    corners = [gp_Pnt(0, 0, 0), gp_Pnt(1, 0, 0), gp_Pnt(1, 1, 0), gp_Pnt(0, 1, 0)]
    verts = [BRepBuilderAPI_MakeVertex(p).Vertex() for p in corners]
    b = BRep_Builder()
    face = TopoDS_Face()
    b.MakeFace(face, plane, TopLoc_Location(), TOL)
    wire = TopoDS_Wire()
    b.MakeWire(wire)
    for k in range(4):
        v0, v1 = verts[k], verts[(k + 1) % 4]
        edge = BRepBuilderAPI_MakeEdge(v0, v1).Edge()
        p0, p1 = corners[k], corners[(k + 1) % 4]
        shift = delta if k == 2 else 0.0
        length = p0.Distance(p1)
        line = Geom2d_Line(gp_Pnt2d(p0.X(), p0.Y() + shift), gp_Dir2d((p1.X() - p0.X()) / length, (p1.Y() - p0.Y()) / length))
        b.UpdateEdge(edge, line, face, max(TOL, 2 * shift))
        b.Range(edge, face, 0.0, length)
        b.Add(wire, edge)
    b.Add(face, wire)
    return face


def leaky_box(delta: float, kind: str = "top", a: float = 40.0, b: float = 20.0, h: float = 10.0, eps: float = 0.0,
              tol: float | None = None):
    """A box a × b × h whose faces do not close (the watertight issue's constructed cases):

    * ``top``: the top face raised δ above the side faces' top edges, its p-curves those of the
      plane it came from (the edges' projections onto the raised plane); closed by vertical
      ribbons it is the box a × b × (h + δ);
    * ``two``: also the x = a face pushed out by δ; closed, it is that box, the slab
      [a, a + δ] × b × h and the prism under the diagonal ribbon (b δ² / 2);
    * ``scaled``: the raised top with its p-curves scaled by 1 + ``eps`` about the face centre;
      closed by planar trapezoids it is the box below z = h and a frustum of height δ.

    ``tol``: the moved face's edge tolerance (default max(1e-7, 2 δ); a scaled face needs its
    overshoot or shortfall covered too, or the file is defective).

    Returns the OCP solid (edges shared, geometry apart)."""
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox
    from OCP.Geom2d import Geom2d_BSplineCurve
    from OCP.gp import gp_Vec, gp_Pnt2d
    from OCP.TopAbs import TopAbs_FACE, TopAbs_WIRE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS
    from OCP.BRepTools import BRepTools_WireExplorer
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    box = BRepPrimAPI_MakeBox(a, b, h).Shape()
    faces = []
    exp = TopExp_Explorer(box, TopAbs_FACE)
    while exp.More():
        faces.append(TopoDS.Face_s(exp.Current()))
        exp.Next()

    def centre(f):
        g = GProp_GProps()
        BRepGProp.SurfaceProperties_s(f, g)
        c = g.CentreOfMass()
        return c.X(), c.Y(), c.Z()

    moves = {"top": [(2, h, (0, 0, delta))], "two": [(2, h, (0, 0, delta)), (0, a, (delta, 0, 0))],
             "scaled": [(2, h, (0, 0, delta))]}[kind]
    b_ = BRep_Builder()
    new_faces = []
    for f in faces:
        c = centre(f)
        move = next((m for m in moves if abs(c[m[0]] - m[1]) < 1e-9), None)
        if move is None:
            new_faces.append(f)
            continue
        surf = BRep_Tool.Surface_s(f)
        plane = surf.Translated(gp_Vec(*move[2]))
        nf = TopoDS_Face()
        b_.MakeFace(nf, plane, TopLoc_Location(), TOL)
        u_c = v_c = None
        if kind == "scaled":
            from OCP.BRepTools import BRepTools
            u0, u1, v0, v1 = BRepTools.UVBounds_s(f)
            u_c, v_c = 0.5 * (u0 + u1), 0.5 * (v0 + v1)
        wexp = TopExp_Explorer(f, TopAbs_WIRE)
        while wexp.More():
            wire = TopoDS.Wire_s(wexp.Current())
            we = BRepTools_WireExplorer(wire, f)
            while we.More():
                e = TopoDS.Edge_s(we.Current())
                first, last = BRep_Tool.Range_s(e, f)
                pc = BRep_Tool.CurveOnSurface_s(e, f, 0.0, 0.0)
                if u_c is not None:  # the scaled segment on the same parameter range
                    from OCP.TColgp import TColgp_Array1OfPnt2d
                    from OCP.TColStd import TColStd_Array1OfInteger, TColStd_Array1OfReal

                    poles = TColgp_Array1OfPnt2d(1, 2)
                    for i, t in enumerate((first, last), start=1):
                        q = pc.Value(t)
                        poles.SetValue(i, gp_Pnt2d(u_c + (1 + eps) * (q.X() - u_c), v_c + (1 + eps) * (q.Y() - v_c)))
                    knots, mults = TColStd_Array1OfReal(1, 2), TColStd_Array1OfInteger(1, 2)
                    knots.SetValue(1, first)
                    knots.SetValue(2, last)
                    mults.SetValue(1, 2)
                    mults.SetValue(2, 2)
                    pc = Geom2d_BSplineCurve(poles, knots, mults, 1)
                b_.UpdateEdge(e, pc, nf, max(TOL, 2 * delta) if tol is None else tol)
                b_.Range(e, nf, first, last)
                we.Next()
            b_.Add(nf, wire)
            wexp.Next()
        new_faces.append(TopoDS.Face_s(nf.Oriented(f.Orientation())))
    shell = TopoDS_Shell()
    b_.MakeShell(shell)
    for f in new_faces:
        b_.Add(shell, f)
    shell.Closed(True)
    solid = TopoDS_Solid()
    b_.MakeSolid(solid)
    b_.Add(solid, shell)
    return solid


def box_with_a_moved_vertex(d: float, a: float = 40.0, b: float = 20.0, h: float = 10.0):
    """A box a × b × h whose corner (a, b, h) is moved to (a + d, b + d, h + d), off its three
    planes, as a CAD file gives it: the three edges that meet there are straight lines to the
    moved vertex, their p-curves on each plane the lines' projections (so the three faces reach
    past the box near the corner, and the two images of each such edge part by up to d√2 there),
    tolerances raised to cover it. Returns the OCP solid."""
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox
    from OCP.ElSLib import ElSLib
    from OCP.Geom import Geom_Line
    from OCP.Geom2d import Geom2d_BSplineCurve
    from OCP.gp import gp_Dir, gp_Pnt
    from OCP.TColgp import TColgp_Array1OfPnt2d
    from OCP.TColStd import TColStd_Array1OfInteger, TColStd_Array1OfReal
    from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE, TopAbs_FORWARD
    from OCP.TopExp import TopExp, TopExp_Explorer
    from OCP.TopoDS import TopoDS

    solid = BRepPrimAPI_MakeBox(a, b, h).Shape()
    corner, moved = gp_Pnt(a, b, h), gp_Pnt(a + d, b + d, h + d)
    tol = max(TOL, 2 * math.sqrt(3) * d)
    builder = BRep_Builder()
    faces = []
    exp = TopExp_Explorer(solid, TopAbs_FACE)
    while exp.More():
        faces.append(TopoDS.Face_s(exp.Current()))
        exp.Next()
    exp = TopExp_Explorer(solid, TopAbs_EDGE)
    done = []
    while exp.More():
        edge = TopoDS.Edge_s(exp.Current().Oriented(TopAbs_FORWARD))
        exp.Next()
        if any(edge.IsSame(e) for e in done):
            continue
        done.append(edge)
        v0, v1 = TopExp.FirstVertex_s(edge), TopExp.LastVertex_s(edge)
        p0, p1 = BRep_Tool.Pnt_s(v0), BRep_Tool.Pnt_s(v1)
        if not (p0.Distance(corner) < 1e-9 or p1.Distance(corner) < 1e-9):
            continue
        p0 = moved if p0.Distance(corner) < 1e-9 else p0
        p1 = moved if p1.Distance(corner) < 1e-9 else p1
        length = p0.Distance(p1)
        line = Geom_Line(p0, gp_Dir(p1.X() - p0.X(), p1.Y() - p0.Y(), p1.Z() - p0.Z()))
        builder.UpdateEdge(edge, line, tol)
        builder.Range(edge, 0.0, length)
        for face in faces:
            fe = TopExp_Explorer(face, TopAbs_EDGE)
            while fe.More() and not fe.Current().IsSame(edge):
                fe.Next()
            if not fe.More():
                continue
            plane = BRep_Tool.Surface_s(face).Pln()
            poles = TColgp_Array1OfPnt2d(1, 2)
            for i, p in enumerate((p0, p1), start=1):
                u, v = ElSLib.Parameters_s(plane, p)
                poles.SetValue(i, gp_Pnt2d(u, v))
            knots, mults = TColStd_Array1OfReal(1, 2), TColStd_Array1OfInteger(1, 2)
            knots.SetValue(1, 0.0), knots.SetValue(2, length)
            mults.SetValue(1, 2), mults.SetValue(2, 2)
            builder.UpdateEdge(edge, Geom2d_BSplineCurve(poles, knots, mults, 1), face, tol)
            builder.Range(edge, face, 0.0, length)
    exp = TopExp_Explorer(solid, TopAbs_EDGE)
    while exp.More():
        for v in (TopExp.FirstVertex_s(TopoDS.Edge_s(exp.Current())), TopExp.LastVertex_s(TopoDS.Edge_s(exp.Current()))):
            if BRep_Tool.Pnt_s(v).Distance(corner) < 1e-9:
                builder.UpdateVertex(v, moved, tol)
            elif BRep_Tool.Pnt_s(v).Distance(moved) < 1e-9:
                builder.UpdateVertex(v, tol)
        exp.Next()
    return solid


def grid_cube(n: int, side: float = 10.0):
    """A closed polyhedron: a cube whose sides are each an n × n grid of planar quadrilateral
    faces (6 n² faces, shared edges and vertices, outward), volume side³: the many-faced solid
    of a scale test."""
    import numpy as np
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeSolid
    from OCP.BRepLProp import BRepLProp_SLProps
    from OCP.gp import gp_Pnt
    from OCP.TopAbs import TopAbs_REVERSED

    index: dict = {}
    vertices: list = []

    def vertex(p) -> int:
        key = tuple(p)
        if key not in index:
            index[key] = len(vertices)
            vertices.append(BRepBuilderAPI_MakeVertex(gp_Pnt(*(float(c) * side / n for c in key))).Vertex())
        return index[key]

    edges: dict = {}

    def edge(a: int, b: int):
        key = (min(a, b), max(a, b))
        if key not in edges:
            edges[key] = BRepBuilderAPI_MakeEdge(vertices[key[0]], vertices[key[1]]).Edge()
        return edges[key]

    builder, shell = BRep_Builder(), TopoDS_Shell()
    builder.MakeShell(shell)
    for axis in range(3):
        u, v = (axis + 1) % 3, (axis + 2) % 3
        for sign in (0, 1):
            normal = np.zeros(3)
            normal[axis] = 1.0 if sign else -1.0
            for i in range(n):
                for j in range(n):
                    corners = []
                    for a, b in ((i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)):
                        p = [0, 0, 0]
                        p[axis], p[u], p[v] = sign * n, a, b
                        corners.append(vertex(p))
                    wire = BRepBuilderAPI_MakeWire()
                    for k in range(4):
                        wire.Add(edge(corners[k], corners[(k + 1) % 4]))
                    face = BRepBuilderAPI_MakeFace(wire.Wire(), True).Face()
                    ad = BRepAdaptor_Surface(face)
                    um, vm = 0.5 * (ad.FirstUParameter() + ad.LastUParameter()), 0.5 * (ad.FirstVParameter() + ad.LastVParameter())
                    nrm = BRepLProp_SLProps(ad, um, vm, 1, 1e-9).Normal()
                    outward = nrm.X() * normal[0] + nrm.Y() * normal[1] + nrm.Z() * normal[2]
                    if (outward < 0) != (face.Orientation() == TopAbs_REVERSED):
                        face.Reverse()
                    builder.Add(shell, face)
    shell.Closed(True)
    return BRepBuilderAPI_MakeSolid(shell).Solid()
