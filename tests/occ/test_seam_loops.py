"""A seam whose two p-curves miss each other at a vertex (an NX part: 3.5e-7 apart): OCCT's wire
explorer stops at the vertex and drops the rest of the loop, which then encloses the wrong part
of the face (half the cylinder here, 28x a real face's area). The loop is chained by its
p-curves' ends instead, so every use is kept: the area agrees with OCCT's adaptive rule to
1e-12 and the solid's volume with OCCT's within its estimate."""

import math

import pytest

pytest.importorskip("OCP")

from OCP.BRep import BRep_Builder, BRep_Tool  # noqa: E402
from OCP.BRepGProp import BRepGProp  # noqa: E402
from OCP.BRepPrimAPI import BRepPrimAPI_MakeCylinder  # noqa: E402
from OCP.GProp import GProp_GProps  # noqa: E402
from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE, TopAbs_FORWARD, TopAbs_REVERSED  # noqa: E402
from OCP.TopExp import TopExp_Explorer  # noqa: E402
from OCP.TopoDS import TopoDS  # noqa: E402
from OCP.gp import gp_Trsf2d, gp_Vec2d  # noqa: E402

import propgeo_occ as pg  # noqa: E402
from propgeo_occ.brep import Solid  # noqa: E402
from propgeo_occ.nurbs import make_line  # noqa: E402
from propgeo_occ.occ.face_convert import _chained, face_as_trimmed  # noqa: E402
from propgeo_occ.properties import surface_properties  # noqa: E402

R, H = 5.0, 10.0


def _cylinder_with_a_split_seam(du: float, dv: float, which: str):
    """A cylinder solid whose lateral face's seam p-curve (the forward use, the reversed one or
    both) is moved by (du, dv) in (angle, height): the two uses miss each other at the vertices."""
    solid = BRepPrimAPI_MakeCylinder(R, H).Shape()
    exp = TopExp_Explorer(solid, TopAbs_FACE)
    while exp.More():
        face = TopoDS.Face_s(exp.Current())
        if BRep_Tool.Surface_s(face).DynamicType().Name() == "Geom_CylindricalSurface":
            break
        exp.Next()
    edges = TopExp_Explorer(face, TopAbs_EDGE)
    while edges.More():
        seam = TopoDS.Edge_s(edges.Current())
        if BRep_Tool.IsClosed_s(seam, face):
            break
        edges.Next()
    fwd = TopoDS.Face_s(face.Oriented(TopAbs_FORWARD))
    e1, e2 = TopoDS.Edge_s(seam.Oriented(TopAbs_FORWARD)), TopoDS.Edge_s(seam.Oriented(TopAbs_REVERSED))
    c1 = BRep_Tool.CurveOnSurface_s(e1, fwd, 0.0, 0.0).Copy()
    c2 = BRep_Tool.CurveOnSurface_s(e2, fwd, 0.0, 0.0).Copy()
    move = gp_Trsf2d()
    move.SetTranslation(gp_Vec2d(du, dv))
    if which in ("forward", "both"):
        c1.Transform(move)
    if which in ("reversed", "both"):
        c2.Transform(move)
    BRep_Builder().UpdateEdge(e1, c1, c2, fwd, 1e-7)
    return solid, face


def _occt(shape, volume: bool) -> float:
    p = GProp_GProps()
    (BRepGProp.VolumeProperties_s if volume else BRepGProp.SurfaceProperties_s)(shape, p, 1e-12)
    return p.Mass()


CASES = [(1e-7, 0.0, "reversed"), (1e-7, 0.0, "forward"), (-1e-7, 0.0, "reversed"), (0.0, 1e-7, "forward"),
         (-3.5e-7, -3.5e-7, "reversed"), (3.5e-7, 3.5e-7, "forward"), (2e-7, -1e-7, "both")]


@pytest.mark.parametrize("du,dv,which", CASES)
def test_a_split_seam_keeps_every_edge_of_its_loop(du, dv, which):
    solid, face = _cylinder_with_a_split_seam(du, dv, which)
    trimmed = face_as_trimmed(face, name="side", size=H)
    assert sum(len(loop) for loop in trimmed.loops) in (0, 4)  # untrimmed, or bottom, seam, top, seam
    area = surface_properties(Solid((trimmed,), "side")).area
    assert area == pytest.approx(_occt(face, volume=False), rel=1e-12, abs=0)
    assert area == pytest.approx(2 * math.pi * R * H, rel=1e-6)  # the seam moves the face by 1e-7 at most
    props = pg.mass_properties(solid)
    assert abs(props.volume - _occt(solid, volume=True)) <= props.error.volume + 1e-12 * props.volume


def test_chaining_follows_each_curve_by_the_one_that_starts_where_it_ends():
    square = [((0, 0), (1, 0)), ((1, 0), (1, 1)), ((1, 1), (0, 1)), ((0, 1), (0, 0))]
    curves = [make_line(*map(lambda p: tuple(map(float, p)), square[k])) for k in (0, 2, 3, 1)]  # shuffled
    order = _chained(curves)
    assert order == [0, 3, 1, 2]
    near = [make_line((0.0, 0.0), (1.0, 0.0)), make_line((0.0, 1.0 + 1e-7), (0.0, 0.0)),
            make_line((1.0 + 1e-7, 0.0), (1.0, 1.0)), make_line((1.0, 1.0), (0.0, 1.0))]
    assert _chained(near) == [0, 2, 3, 1]  # ends that miss by 1e-7 still chain
