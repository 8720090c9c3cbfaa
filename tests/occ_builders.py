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
