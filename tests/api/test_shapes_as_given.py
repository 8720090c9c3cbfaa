"""Shapes as users hand them to ``pg.mass_properties``, ``pg.surface_properties`` and
``pg.linear_properties``: a face, an open shell, a compound of faces or of edges, an empty
compound, from build123d, cadquery or OCP. Area and centroid are given wherever there are faces,
volume only for solids and closed shells, length and centroid for edges; an empty compound has
zeros, as OCCT gives. Every refusal is typed and names what would be accepted. The values are
OCCT's on these analytic shapes (planes, cylinders, lines and circles, where its default rule
is exact)."""

import math

import numpy as np
import pytest

pytest.importorskip("OCP")
cq = pytest.importorskip("cadquery")
bd = pytest.importorskip("build123d")

from OCP.BRepGProp import BRepGProp  # noqa: E402
from OCP.GProp import GProp_GProps  # noqa: E402

import propgeo_occ as pg  # noqa: E402


def _occt(shape, kind: str):
    p = GProp_GProps()
    getattr(BRepGProp, f"{kind}Properties_s")(shape.wrapped if hasattr(shape, "wrapped") else shape, p)
    c = p.CentreOfMass()
    return p.Mass(), np.array([c.X(), c.Y(), c.Z()])


def _agrees(ours_value, ours_centroid, shape, kind, size):
    value, centroid = _occt(shape, kind)
    assert ours_value == pytest.approx(value, rel=1e-13)
    np.testing.assert_allclose(ours_centroid, centroid, rtol=0, atol=1e-13 * size)


BOX = cq.Workplane().box(2.0, 3.0, 4.0).faces(">Z").hole(1.0)


@pytest.mark.parametrize("face", [BOX.faces(">Z").val(), bd.Cylinder(1.5, 2.0).faces().sort_by(bd.Axis.Z)[0],
                                  BOX.faces(">Z").val().wrapped], ids=["cadquery", "build123d", "OCP"])
def test_a_face_has_area_and_centroid_and_no_volume(face):
    sp = pg.surface_properties(face)
    _agrees(sp.area, sp.centroid, face, "Surface", 4.0)
    assert sp.area_error <= 1e-13 * sp.area
    with pytest.raises(pg.NoVolumeError, match=r"bounds no volume .*pg\.surface_properties"):
        pg.mass_properties(face)


def test_an_open_shell_and_a_compound_of_faces_have_their_faces_area():
    faces = BOX.faces("not >Z").vals()
    shell = cq.Shell.makeShell(faces)
    assert not shell.Closed()
    for shape in (shell, cq.Compound.makeCompound(faces)):
        sp = pg.surface_properties(shape)
        _agrees(sp.area, sp.centroid, shape, "Surface", 4.0)
        with pytest.raises(pg.NoVolumeError, match="Shell|Compound"):
            pg.mass_properties(shape)


def test_a_solid_has_its_faces_area_too():
    solid = BOX.val()
    sp, mp = pg.surface_properties(solid), pg.mass_properties(solid)
    assert sp.area == pytest.approx(mp.area, rel=1e-14)
    _agrees(mp.volume, mp.centroid, solid, "Volume", 4.0)


def test_edges_have_length_and_centroid_and_no_area():
    edges = cq.Compound.makeCompound(BOX.edges().vals())
    with pytest.raises(pg.NoAreaError, match=r"12 edges|edges\) has no faces.*pg\.linear_properties"):
        pg.surface_properties(edges)
    with pytest.raises(pg.NoVolumeError, match="pg.linear_properties"):
        pg.mass_properties(edges)
    lp = pg.linear_properties(edges)
    _agrees(lp.length, lp.centroid, edges, "Linear", 4.0)
    arc = cq.Edge.makeCircle(2.0, angle1=0, angle2=90)
    lp = pg.linear_properties(arc)
    assert lp.length == pytest.approx(math.pi, rel=1e-14) and lp.length_error <= 1e-13
    np.testing.assert_allclose(lp.centroid[:2], [4 / math.pi, 4 / math.pi], rtol=1e-14)  # 2r/θ · sin(θ/2) on the bisector


def test_an_empty_compound_has_zeros_as_occt_gives():
    empty = cq.Compound.makeCompound([])
    assert empty.Volume() == 0.0 and empty.Area() == 0.0
    mp, sp, lp = pg.mass_properties(empty), pg.surface_properties(empty), pg.linear_properties(empty)
    assert (mp.volume, mp.area, sp.area, lp.length) == (0.0, 0.0, 0.0, 0.0)
    assert not mp.centroid.any() and not mp.inertia.any() and "empty" in mp.notes[0]


def test_what_is_not_a_shape_is_refused_by_name():
    with pytest.raises(pg.PropgeoError, match="cannot read a builtins.int"):
        pg.surface_properties(3)
    with pytest.raises(pg.PropgeoError, match="is a path, not a shape"):
        pg.mass_properties("part.step")
