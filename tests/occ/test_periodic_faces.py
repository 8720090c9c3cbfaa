"""Analytic faces whose parameter range exceeds one period (a CATIA-style cylinder face from -45°
to 405°) are converted exactly: cylinders, cones, spheres, tori and surfaces of revolution built
with a slanted seam, so that their p-curves span 450° while the face covers its band once."""

import math
import subprocess
import sys

import numpy as np
from numpy.polynomial import polynomial as P
import pytest

pytest.importorskip("OCP")

from OCP.BRepGProp import BRepGProp  # noqa: E402
from OCP.BRepPrimAPI import BRepPrimAPI_MakeRevol  # noqa: E402
from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge  # noqa: E402
from OCP.BRepTools import BRepTools  # noqa: E402
from OCP.Geom import (Geom_BezierCurve, Geom_ConicalSurface, Geom_CylindricalSurface, Geom_SphericalSurface,  # noqa: E402
                      Geom_SurfaceOfRevolution, Geom_ToroidalSurface)
from OCP.GProp import GProp_GProps  # noqa: E402
from OCP.gp import gp_Ax1, gp_Ax3, gp_Dir, gp_Pnt  # noqa: E402
from OCP.TColgp import TColgp_Array1OfPnt  # noqa: E402

import propgeo_occ as pg  # noqa: E402
from propgeo_occ.occ.face_convert import face_as_trimmed  # noqa: E402
from propgeo_occ.occ.step_io import write_step  # noqa: E402
from propgeo_occ.occ.step_read import _bodies_of  # noqa: E402
from propgeo_occ.properties import surface_properties  # noqa: E402

from occ_builders import capped_band  # noqa: E402

AX = gp_Ax3(gp_Pnt(0.3, -0.2, 0.1), gp_Dir(0, 0, 1))
U0, SHIFT = -math.pi / 4, math.pi / 2  # p-curves from -45° to 405°
BETA = math.radians(60)


PROFILE = [(2.0, 0.0), (3.0, 1.0), (1.5, 2.0), (2.0, 3.0)]  # (distance from the axis, height)


def _profile():
    poles = TColgp_Array1OfPnt(1, 4)
    for i, (x, z) in enumerate(PROFILE, start=1):
        poles.SetValue(i, gp_Pnt(0.3 + x, -0.2, 0.1 + z))
    return Geom_BezierCurve(poles)


def _closed_forms():
    """name → (surface, v0, v1, exact volume or None, exact total area or None)."""
    out = {}
    R, h = 2.0, 3.0
    out["cylinder"] = (Geom_CylindricalSurface(AX, R), 0.0, h, math.pi * R * R * h, 2 * math.pi * R * h + 2 * math.pi * R * R)
    a, R0, L = math.radians(20), 2.0, 3.0
    hh, R1 = L * math.cos(a), R0 + L * math.sin(a)
    out["cone"] = (Geom_ConicalSurface(AX, a, R0), 0.0, L, math.pi * hh / 3 * (R0 * R0 + R0 * R1 + R1 * R1),
                   math.pi * (R0 + R1) * L + math.pi * (R0 * R0 + R1 * R1))
    r = 2.0
    c = r * math.sin(BETA)
    cap = math.pi * (r * r - c * c)
    out["sphere"] = (Geom_SphericalSurface(AX, r), -BETA, BETA, math.pi * (2 * c * r * r - 2 * c**3 / 3),
                     2 * math.pi * r * 2 * c + 2 * cap)
    R, r = 3.0, 1.0
    c = r * math.sin(BETA)
    rho = R + r * math.cos(BETA)
    vol = math.pi * ((R * R + r * r) * 2 * c - 2 * c**3 / 3 + 2 * R * (r * r * math.sin(BETA) * math.cos(BETA) + r * r * BETA))
    out["torus"] = (Geom_ToroidalSurface(AX, R, r), -BETA, BETA, vol,
                    2 * math.pi * r * (2 * R * BETA + 2 * r * math.sin(BETA)) + 2 * math.pi * rho * rho)
    axis = gp_Ax1(gp_Pnt(0.3, -0.2, 0.1), gp_Dir(0, 0, 1))
    # V = π ∫ ρ(t)² z'(t) dt over the cubic Bézier profile (z = 3t), exactly
    rho = np.zeros(4)
    for i, (x, _) in enumerate(PROFILE):
        rho = P.polyadd(rho, x * math.comb(3, i) * P.polymul(P.polypow([0, 1], i), P.polypow([1, -1], 3 - i)))
    vol = math.pi * P.polyval(1.0, P.polyint(3 * P.polymul(rho, rho)))
    out["revolution"] = (Geom_SurfaceOfRevolution(_profile(), axis), 0.0, 1.0, vol, None)
    return out


CASES = _closed_forms()


def _ours(shape, name="band"):
    out = []
    _bodies_of(shape, name, out)
    (body,) = out
    assert not body.diagnostics, body.diagnostics
    return pg.Solid(body.faces, name)


def _occ(shape, eps=1e-13):
    g = GProp_GProps()
    BRepGProp.VolumeProperties_s(shape, g, eps, False)
    return g.Mass()


def _revolution_reference():
    """The same surface-of-revolution solid built the ordinary way (seam straight, 360°)."""
    edge = BRepBuilderAPI_MakeEdge(_profile()).Edge()
    lateral = BRepPrimAPI_MakeRevol(edge, gp_Ax1(gp_Pnt(0.3, -0.2, 0.1), gp_Dir(0, 0, 1))).Shape()
    return surface_properties(_ours(lateral, "reference"))


@pytest.mark.parametrize("name", list(CASES))
def test_face_past_one_period_converts_exactly(name):
    surface, v0, v1, volume, area = CASES[name]
    solid, band = capped_band(surface, v0, v1, U0, SHIFT)
    u_lo, u_hi, _, _ = BRepTools.UVBounds_s(band)
    assert math.degrees(u_hi - u_lo) == pytest.approx(450.0)  # the case the issue met
    ours = _ours(solid)
    p = pg.mass_properties(ours)
    assert p.volume == pytest.approx(volume, rel=1e-13)
    assert p.error.volume >= abs(p.volume - volume)
    # the seam's 3D curve is OCCT's B-spline fit of the helix: the estimate carries its deviation
    assert 0 < ours.uncertain_area < 1e-7 * p.area
    assert p.error.volume <= 1e-12 * p.volume + ours.uncertain_area * ours.size
    assert p.volume == pytest.approx(_occ(solid), rel=1e-8)  # OCCT reads the face the same way
    if area is not None:
        assert p.area == pytest.approx(area, rel=1e-13)
    else:  # no closed form: the band face against the ordinary 360° face of the same surface
        ref = _revolution_reference()
        face = surface_properties((face_as_trimmed(band, name="band", size=10.0),))
        assert face.area == pytest.approx(ref.area, rel=1e-13)
        np.testing.assert_allclose(face.centroid, ref.centroid, rtol=0, atol=1e-12)


def test_step_file_with_a_450_degree_face_gets_its_volume(tmp_path):
    surface, v0, v1, volume, _ = CASES["cylinder"]
    solid, _ = capped_band(surface, v0, v1, U0, SHIFT)
    path = tmp_path / "cyl450.step"
    write_step(solid, path)
    model = pg.load_step(path)
    (s,) = model.solids()
    assert pg.mass_properties(s).volume == pytest.approx(volume, rel=1e-12)  # the file keeps 15 digits
    res = subprocess.run([sys.executable, "-m", "propgeo_occ.cli", "props", str(path), "--json"],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert "period" not in res.stdout and "sweep" not in res.stdout


def test_a_corrupt_parameter_range_is_still_refused():
    from propgeo_occ.nurbs import make_arc
    from propgeo_occ.errors import NurbsError

    make_arc(np.zeros(2), 1.0, 0.0, math.radians(450), multi_turn=True)
    with pytest.raises(NurbsError, match="360"):
        make_arc(np.zeros(2), 1.0, 0.0, math.radians(450))
    with pytest.raises(NurbsError):
        make_arc(np.zeros(2), 1.0, 0.0, 1e6, multi_turn=True)
