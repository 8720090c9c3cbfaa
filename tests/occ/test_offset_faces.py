"""Offset faces, whose surfaces have no exact NURBS form unless their basis is analytic: an offset
plane, cylinder, cone, sphere or torus is converted exactly; any other is fitted by our own
B-spline to the face's tolerance, and the measured distance and area-element error of the fit
enter every estimate (never a silent approximation). Checked against true surfaces with known
properties: the offset of a rational B-spline cylinder (a cylinder of radius r + d), of a torus
built as a surface of revolution (a torus of minor radius r - d), and a bicubic saddle thickened
by cadquery (its volume by a 60-point Gauss rule on the swept normal segments)."""

import math

import numpy as np
import pytest

pytest.importorskip("OCP")

from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeFace  # noqa: E402
from OCP.Geom import (Geom_Circle, Geom_ConicalSurface, Geom_CylindricalSurface, Geom_OffsetSurface,  # noqa: E402
                      Geom_Plane, Geom_RectangularTrimmedSurface, Geom_SphericalSurface, Geom_SurfaceOfRevolution,
                      Geom_ToroidalSurface)
from OCP.GeomConvert import GeomConvert  # noqa: E402
from OCP.gp import gp_Ax1, gp_Ax2, gp_Ax3, gp_Dir, gp_Pnt  # noqa: E402

import propgeo_occ as pg  # noqa: E402
from propgeo_occ.occ.face_convert import face_as_trimmed, nurbs_from_bspline_surface  # noqa: E402
from propgeo_occ.nurbs.fit import grid_second_derivatives  # noqa: E402

AX = gp_Ax3(gp_Pnt(0.5, -0.3, 0.2), gp_Dir(0.3, 0.4, 0.866))


def _face(surface, bounds):
    return BRepBuilderAPI_MakeFace(surface, *bounds, 1e-9).Face()


@pytest.mark.parametrize("basis,bounds", [
    (Geom_Plane(AX), (-1.0, 2.0, -0.5, 1.5)),
    (Geom_CylindricalSurface(AX, 2.0), (0.0, 4.0, -1.0, 2.0)),
    (Geom_ConicalSurface(AX, 0.3, 2.0), (0.5, 5.0, 0.0, 2.0)),
    (Geom_SphericalSurface(AX, 2.0), (0.0, 5.0, -1.0, 1.2)),
    (Geom_ToroidalSurface(AX, 5.0, 2.0), (0.0, 6.0, 0.5, 4.0)),
], ids=["plane", "cylinder", "cone", "sphere", "torus"])
@pytest.mark.parametrize("d", [0.5, -0.7])
def test_an_offset_of_an_analytic_surface_is_converted_exactly(basis, bounds, d):
    face = _face(Geom_OffsetSurface(basis, d), bounds)
    converted = face_as_trimmed(face, name="offset", size=10.0)
    assert converted.approximated == 0.0 and converted.approximated_area == 0.0
    exact = pg.surface_properties(_face(Geom_OffsetSurface(basis, d).Surface(), bounds))
    assert pg.surface_properties(face).area == pytest.approx(exact.area, rel=1e-13)


def _nurbs_half_cylinder(r: float = 2.0, h: float = 3.0):
    cyl = Geom_CylindricalSurface(gp_Ax3(gp_Pnt(0, 0, 0), gp_Dir(0, 0, 1)), r)
    return GeomConvert.SurfaceToBSplineSurface_s(Geom_RectangularTrimmedSurface(cyl, 0.0, math.pi, 0.0, h))


@pytest.mark.parametrize("d", [0.4, -0.7])
def test_the_offset_of_a_rational_bspline_cylinder_is_fitted_and_its_estimate_covers(d):
    bs = _nurbs_half_cylinder()
    u0, u1, v0, v1 = bs.Bounds()
    face = _face(Geom_OffsetSurface(bs, d), (u0, u1, v0, v1))
    converted = face_as_trimmed(face, name="offset", size=10.0)
    assert 0 < converted.approximated <= 1e-8 and 0 < converted.approximated_area <= 1e-7
    sp = pg.surface_properties(face)
    exact = math.pi * (2.0 + d) * 3.0  # a half cylinder of radius r + d
    assert abs(sp.area - exact) <= sp.area_error <= 1e-7 * exact


def test_an_offset_surface_of_revolution_is_fitted_through_its_angle_maps():
    """A torus made as a circle revolved (not OCCT's toroidal surface, so no exact equivalent):
    the fit is made in the face's angle parameters."""
    circle = Geom_Circle(gp_Ax2(gp_Pnt(4.0, 0, 0), gp_Dir(0, 1, 0)), 1.0)
    rev = Geom_SurfaceOfRevolution(circle, gp_Ax1(gp_Pnt(0, 0, 0), gp_Dir(0, 0, 1)))
    for d in (0.3, -0.4):
        off = Geom_OffsetSurface(rev, d)
        assert off.Surface() is None
        face = _face(off, (0.0, 2 * math.pi, 0.0, 2 * math.pi))
        sp = pg.surface_properties(face)
        exact = 4 * math.pi**2 * 4.0 * (1.0 - d)  # this revolution's normal points into the tube
        assert abs(sp.area - exact) <= sp.area_error <= 1e-8 * exact


def _saddle():
    """The bicubic z = a (x² - y²) on [-1, 1]², exactly, as an OCCT B-spline face."""
    from math import comb

    from OCP.Geom import Geom_BSplineSurface
    from OCP.TColgp import TColgp_Array2OfPnt
    from OCP.TColStd import TColStd_Array1OfInteger, TColStd_Array1OfReal

    a, t = 0.2, np.linspace(0, 1, 4)
    bern = np.array([[comb(3, k) * s**k * (1 - s) ** (3 - k) for k in range(4)] for s in t])
    x, xx = np.linalg.solve(bern, -1 + 2 * t), np.linalg.solve(bern, a * (-1 + 2 * t) ** 2)
    poles = TColgp_Array2OfPnt(1, 4, 1, 4)
    for i in range(4):
        for j in range(4):
            poles.SetValue(i + 1, j + 1, gp_Pnt(x[i], x[j], xx[i] - xx[j]))
    knots, mults = TColStd_Array1OfReal(1, 2), TColStd_Array1OfInteger(1, 2)
    knots.SetValue(1, 0.0), knots.SetValue(2, 1.0), mults.SetValue(1, 4), mults.SetValue(2, 4)
    return Geom_BSplineSurface(poles, knots, knots, mults, mults, 3, 3)


def _swept_volume(bs, d: float) -> float:
    """|d| ∫∫ ∫₀¹ det[S_u + s d n_u, S_v + s d n_v, n] ds du dv: the volume between a surface and
    its offset, swept by the normal segments (60-point Gauss in u and v, s exactly)."""
    x, w = np.polynomial.legendre.leggauss(60)
    g, w = 0.5 * (x + 1), 0.5 * w
    s, su, sv, suu, suv, svv = grid_second_derivatives(nurbs_from_bspline_surface(bs), g, g)
    big = np.cross(su, sv)
    length = np.linalg.norm(big, axis=-1, keepdims=True)
    n = big / length

    def d_n(dn):
        return (dn - n * np.sum(n * dn, -1, keepdims=True)) / length

    nu, nv = d_n(np.cross(suu, sv) + np.cross(su, suv)), d_n(np.cross(suv, sv) + np.cross(su, svv))
    c0 = np.sum(big * n, -1)
    c1 = np.sum((np.cross(nu, sv) + np.cross(su, nv)) * n, -1)
    c2 = np.sum(np.cross(nu, nv) * n, -1)
    return abs(d) * float(np.einsum("i,j,ij->", w, w, c0 + d * c1 / 2 + d * d * c2 / 3))


@pytest.mark.parametrize("d", [0.1, -0.2])
def test_a_thickened_bspline_face_has_its_offset_face_in_the_estimate(d):
    cq = pytest.importorskip("cadquery")
    bs = _saddle()
    solid = cq.Face(BRepBuilderAPI_MakeFace(bs, 1e-9).Face()).thicken(d)
    assert [f.geomType() for f in solid.Faces()].count("OFFSET") == 1
    props = pg.mass_properties(solid)
    reference = _swept_volume(bs, d)
    assert abs(props.volume - reference) <= props.error.volume <= 1e-8 * reference
    assert props.error.conversion_volume > 0 and any("without an exact NURBS form" in n for n in props.notes)
