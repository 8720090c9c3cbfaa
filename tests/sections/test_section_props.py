"""Plane-figure section properties against closed forms, textbook formulas, a published steel
table and sectionproperties; rotation invariance; equal principal moments; the plot."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from propgeo_occ.sections import Section
from propgeo_occ.sections.figure import PlaneFigure
from propgeo_occ.sections.properties import SectionProperties, section_properties
from propgeo_occ.sections.shapes import annulus, circle, filleted_polygons, rectangle
from propgeo_occ.suite import closed_form
from propgeo_occ.suite.cases import c_beam_section, ipe200_section, rounded_tube_section, wheel_section

EPS = np.finfo(float).eps


def triangle_section():
    return Section.from_table([[0.3, -0.2], [4.3, -0.2], [1.3, 2.8]], [[1, 2, 0], [2, 3, 0], [3, 1, 0]])


def angle_section():
    """An unequal-legs angle with a root radius: unsymmetric, phi far from 0."""
    return filleted_polygons([[[0, 0], [6, 0], [6, 1], [1, 1], [1, 4], [0, 4]]], [[0, 0, 0, 0.5, 0, 0]])


SECTIONS = {
    "rectangle": lambda: filleted_polygons([rectangle(3.0, 2.0, center=(1.0, 0.5))]),
    "circle": lambda: circle(2.0, (1.0, 0.5)),
    "hollow_circle": lambda: annulus(2.0, 1.6, (0.3, -0.2)),
    "triangle": triangle_section,
    "ipe200": ipe200_section,
    "c_beam": c_beam_section,
    "angle": angle_section,
    "rounded_tube": rounded_tube_section,
    "wheel": wheel_section,
}


# --- the oracle: exact integrals of lines and arcs (validate/closed_form), never the NURBS path ----
def _plastic_exact(section, direction, area):
    """Plastic modulus about the area-bisecting line normal to ``direction`` and its offset
    from the centroid: exact clipped integrals, bisected with brentq."""
    n = np.asarray(direction, float)
    t = np.array([n[1], -n[0]])  # frame x' along t, y' along n (right-handed)
    c = np.array([closed_form.section_moment(section, 1, 0), closed_form.section_moment(section, 0, 1)]) / area
    lo, hi = section.extent(n)
    lo, hi = lo - n @ c, hi - n @ c

    def upper(s):
        return closed_form.clipped_moment(section, 0, 0, c + s * n, t) - area / 2

    s = brentq(upper, lo, hi, xtol=1e-15 * (hi - lo), rtol=1e-15) if upper(0.0) != 0 else 0.0
    q_up = closed_form.clipped_moment(section, 0, 1, c + s * n, t)
    q_lo = -closed_form.clipped_moment(section, 0, 1, c + s * n, -t)
    return q_up - q_lo, s


def exact_properties(section: Section) -> dict:
    m = {ab: closed_form.section_moment(section, *ab) for ab in [(0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2)]}
    A = m[0, 0]
    cx, cy = m[1, 0] / A, m[0, 1] / A
    ixx, iyy, ixy = m[0, 2] - A * cy * cy, m[2, 0] - A * cx * cx, m[1, 1] - A * cx * cy
    d = math.hypot((ixx - iyy) / 2, ixy)
    i11, i22 = (ixx + iyy) / 2 + d, (ixx + iyy) / 2 - d
    out = dict(area=A, qx=m[0, 1], qy=m[1, 0], cx=cx, cy=cy, ixx_g=m[0, 2], iyy_g=m[2, 0], ixy_g=m[1, 1],
               ixx_c=ixx, iyy_c=iyy, ixy_c=ixy, ip_c=ixx + iyy, i11_c=i11, i22_c=i22,
               rx_c=math.sqrt(ixx / A), ry_c=math.sqrt(iyy / A), r11_c=math.sqrt(i11 / A), r22_c=math.sqrt(i22 / A),
               boundary_length=closed_form.perimeter(section),
               perimeter=math.fsum(s.length for l in section.outer_loops for s in l.segments))
    x0, x1 = section.extent([1.0, 0.0])
    y0, y1 = section.extent([0.0, 1.0])
    out.update(zxx_plus=ixx / (y1 - cy), zxx_minus=ixx / (cy - y0), zyy_plus=iyy / (x1 - cx), zyy_minus=iyy / (cx - x0))
    out["sxx"], s = _plastic_exact(section, [0.0, 1.0], A)
    out["y_pc"] = cy + s
    out["syy"], s = _plastic_exact(section, [1.0, 0.0], A)
    out["x_pc"] = cx + s
    return out


def _scale(name, exact, props):
    """What a relative error is measured against: the quantity itself, or for quantities that
    vanish by symmetry the natural size (section size, area × size, polar moment)."""
    size = math.sqrt(exact["area"])
    if name in ("cx", "cy", "x_pc", "y_pc"):
        return max(abs(exact[name]), size)
    if name in ("qx", "qy"):
        return max(abs(exact[name]), exact["area"] * size)
    if name in ("ixy_g", "ixy_c"):
        return max(abs(exact[name]), exact["ip_c"])
    return abs(exact[name])


@pytest.mark.parametrize("name", list(SECTIONS))
def test_every_property_matches_the_closed_form(name):
    section = SECTIONS[name]()
    exact = exact_properties(section)
    props = section_properties(section, warping=False)
    for key, value in exact.items():
        err = abs(getattr(props, key) - value)
        assert err <= 1e-13 * _scale(key, exact, props), (name, key, getattr(props, key), value)
        # the estimate bounds the true error (the oracle itself is exact only to its round-off)
        assert props.errors[key] + 8 * EPS * _scale(key, exact, props) >= err, (name, key, props.errors[key], err)
        assert props.errors[key] <= 1e-12 * _scale(key, exact, props), (name, key, props.errors[key])


@pytest.mark.parametrize("name", ["angle", "triangle", "c_beam", "wheel"])
def test_principal_quantities_match_rotated_closed_form(name):
    """Principal moduli and plastic moduli: the closed form of the section rotated onto its
    own principal axes (so the exact extent and clipping are along x and y)."""
    section = SECTIONS[name]()
    props = section_properties(section, warping=False)
    rot = section.moved(angle_deg=-props.phi, offset=(0.0, 0.0))
    exact = exact_properties(rot)
    pairs = dict(i11_c="ixx_c", i22_c="iyy_c", z11_plus="zxx_plus", z11_minus="zxx_minus",
                 z22_plus="zyy_plus", z22_minus="zyy_minus", s11="sxx", s22="syy", r11_c="rx_c", r22_c="ry_c")
    for ours, theirs in pairs.items():
        assert getattr(props, ours) == pytest.approx(exact[theirs], rel=1e-13), (name, ours)


def test_textbook_formulas():
    b, h = 3.0, 2.0
    r = section_properties(filleted_polygons([rectangle(b, h, center=(1.0, 0.5))]), warping=False)
    assert r.ixx_c == pytest.approx(b * h**3 / 12, rel=1e-15) and r.iyy_c == pytest.approx(h * b**3 / 12, rel=1e-15)
    assert r.sxx == pytest.approx(b * h * h / 4, rel=1e-15) and r.syy == pytest.approx(h * b * b / 4, rel=1e-15)
    assert r.zxx_plus == pytest.approx(b * h * h / 6, rel=1e-15) and r.y_pc == pytest.approx(0.5, rel=1e-15)
    c = section_properties(circle(2.0, (1.0, 0.5)), warping=False)
    assert c.area == pytest.approx(4 * math.pi, rel=1e-15) and c.perimeter == pytest.approx(4 * math.pi, rel=1e-15)
    assert c.ixx_c == pytest.approx(math.pi * 16 / 4, rel=1e-15) and c.zxx_plus == pytest.approx(math.pi * 8 / 4, rel=1e-15)
    assert c.sxx == pytest.approx(4.0**3 / 6, rel=1e-15) and c.ip_c == pytest.approx(math.pi * 16 / 2, rel=1e-15)
    ring = section_properties(annulus(2.0, 1.6), warping=False)
    assert ring.sxx == pytest.approx((4.0**3 - 3.2**3) / 6, rel=1e-14)
    assert ring.perimeter == pytest.approx(4 * math.pi, rel=1e-15)
    assert ring.boundary_length == pytest.approx(2 * math.pi * 3.6, rel=1e-15)
    t = section_properties(triangle_section(), warping=False)  # base 4, height 3
    assert t.ixx_c == pytest.approx(4 * 27 / 36, rel=1e-14)
    assert t.cy == pytest.approx(-0.2 + 1.0, rel=1e-14)
    # plastic axis of a triangle: parallel to the base at h (1 - 1/√2) from it
    assert t.y_pc == pytest.approx(-0.2 + 3 * (1 - 1 / math.sqrt(2)), rel=1e-14)


def test_c_beam_paper_values():
    """The corrected Table 1-2 section's closed form (shared/NOTES.md): area 10.25106186954104,
    centroid x -0.0623153007097526 (the issue's 10.25106..., -0.0623153...)."""
    p = section_properties(c_beam_section(), warping=False)
    assert p.area == pytest.approx(10.251061869541, rel=1e-12)
    assert p.cx == pytest.approx(-0.0623153007097, rel=1e-11)


def test_ipe200_published_table():
    """ArcelorMittal / EN 10365 table: A 28.48 cm², Iy 1943 cm⁴, Wel,y 194.3 cm³, Wpl,y 220.6 cm³,
    Iz 142.4 cm⁴, Wel,z 28.47 cm³, Wpl,z 44.61 cm³, iy 8.26 cm, iz 2.24 cm (mm units here)."""
    p = section_properties(ipe200_section(), warping=False)
    table = dict(area=(28.48e2, 1e-2), ixx_c=(1943e4, 1e-2), zxx_plus=(194.3e3, 1e-3), sxx=(220.6e3, 1e-3),
                 iyy_c=(142.4e4, 1e-3), zyy_plus=(28.47e3, 1e-3), syy=(44.61e3, 1e-3), rx_c=(82.6, 1e-2), ry_c=(22.4, 1e-2))
    for key, (value, rounding) in table.items():
        assert getattr(p, key) == pytest.approx(value, rel=rounding), key


@pytest.mark.parametrize("angle", [30.0, 123.4, -71.0])
def test_principal_values_invariant_under_rotation(angle):
    base = section_properties(angle_section(), warping=False)
    rot = section_properties(angle_section().moved(angle_deg=angle, offset=(2.0, -1.0)), warping=False)
    for key in ("area", "perimeter", "ip_c", "i11_c", "i22_c", "s11", "s22", "r11_c", "r22_c"):
        assert getattr(rot, key) == pytest.approx(getattr(base, key), rel=1e-13), key
    # an axis and its opposite are the same principal axis: plus and minus may trade places
    for axis in ("11", "22"):
        pair = lambda p: sorted([getattr(p, f"z{axis}_plus"), getattr(p, f"z{axis}_minus")])  # noqa: E731
        assert pair(rot) == pytest.approx(pair(base), rel=1e-13), axis
    assert ((rot.phi - base.phi - angle + 90) % 180 - 90) == pytest.approx(0.0, abs=1e-10)


@pytest.mark.parametrize("make", [lambda: circle(1.5, (0.2, 0.1)),
                                  lambda: filleted_polygons([rectangle(2.0, 2.0, center=(1.0, 3.0))]),
                                  lambda: filleted_polygons([rectangle(2.0, 2.0)]).moved(angle_deg=17.0)],
                         ids=["circle", "square", "rotated_square"])
def test_equal_principal_moments_are_reported_not_noise(make):
    p = section_properties(make(), warping=False)
    assert not p.principal_axes_defined
    assert p.phi == 0.0 and p.errors["phi"] == 0.0
    assert "equal" in p.note
    assert p.i11_c == p.i22_c
    assert p.z11_plus == pytest.approx(p.zxx_plus, rel=1e-14)


def test_result_is_immutable_and_complete():
    p = section_properties(c_beam_section(), warping=False)
    with pytest.raises(AttributeError):
        p.area = 1.0
    names = set(SectionProperties.VALUE_NAMES)
    assert {"area", "perimeter", "qx", "qy", "cx", "cy", "ixx_g", "iyy_g", "ixy_g", "ixx_c", "iyy_c", "ixy_c",
            "ip_c", "i11_c", "i22_c", "phi", "rx_c", "ry_c", "r11_c", "r22_c", "zxx_plus", "zxx_minus",
            "zyy_plus", "zyy_minus", "z11_plus", "z11_minus", "z22_plus", "z22_minus", "sxx", "syy", "s11",
            "s22"} <= names
    assert set(p.errors) == names
    assert p.max_relative_error < 1e-13
    d = p.as_dict()
    assert d["extreme_fibres"]["y"]["max"] == pytest.approx(3.0, rel=1e-15)


def test_high_weight_spline_is_bisected_until_the_rules_agree():
    """A rational loop with strongly varying weights: the two Gauss rules disagree on the raw
    pieces; bisection brings the estimate down, and the result matches a 2000-point rule."""
    from propgeo_occ.nurbs import NurbsCurve

    ctrl = np.array([[0, 0], [4, 0], [4, 3], [0, 3], [0, 0]], float)
    w = np.array([1.0, 60.0, 0.02, 60.0, 1.0])
    curve = NurbsCurve(2, [0, 0, 0, 0.3, 0.7, 1, 1, 1], ctrl, w)
    fig = PlaneFigure.from_loops([[curve]])
    p = section_properties(fig, warping=False)
    u = np.linspace(0, 1, 200001)
    xy = curve.points(u)
    poly_area = 0.5 * np.sum(xy[:-1, 0] * xy[1:, 1] - xy[1:, 0] * xy[:-1, 1])
    assert p.area == pytest.approx(poly_area, rel=1e-8)  # the polygon itself is only O(h²)
    from propgeo_occ.quadrature.rules import gauss_legendre

    x, wq = gauss_legendre(200)
    brk = np.linspace(0, 1, 201)
    uu = (brk[:-1, None] + np.diff(brk)[:, None] * x).ravel()
    ww = (np.diff(brk)[:, None] * wq).ravel()
    pt, d = curve.derivatives(uu)
    ref = 0.5 * np.sum(ww * (pt[:, 0] * d[:, 1] - pt[:, 1] * d[:, 0]))
    assert abs(p.area - ref) <= p.errors["area"] + 1e-15 * abs(ref)
    assert abs(p.area - ref) <= 1e-13 * abs(ref)


# --- sectionproperties (a test-only dependency): its polygon converges to our exact curve -------
def _polygon(loop, n_per_arc):
    return np.array([s.point_at(i / (n_per_arc if s.is_arc else 1)) for s in loop.segments
                     for i in range(n_per_arc if s.is_arc else 1)])


def _sectionproperties(outer, holes):
    from sectionproperties.analysis.section import Section as SPSection
    from sectionproperties.pre.geometry import Geometry
    from shapely import Polygon

    geom = Geometry(Polygon(outer, holes))
    geom.create_mesh(mesh_sizes=[0])
    sp = SPSection(geom)
    sp.calculate_geometric_properties()
    sp.calculate_plastic_properties()
    ixx, iyy, ixy = sp.get_ic()
    sxx, syy = sp.get_s()
    return dict(area=sp.get_area(), cx=sp.get_c()[0], ixx_c=ixx, iyy_c=iyy, sxx=sxx, syy=syy)


def test_sectionproperties_polygons_converge_to_the_exact_c_beam():
    pytest.importorskip("sectionproperties")
    section = c_beam_section()
    ours = section_properties(section, warping=False)
    keys = ("area", "cx", "ixx_c", "iyy_c", "sxx", "syy")
    history = []
    for n in (4, 16, 64):
        outer = _polygon(section.outer_loops[0], n)
        sp = _sectionproperties(outer, [_polygon(h, n) for h in section.holes])
        scale = {k: math.sqrt(ours.area) if k == "cx" else abs(getattr(ours, k)) for k in keys}
        history.append({k: abs(sp[k] - getattr(ours, k)) / scale[k] for k in keys})
        # the same polygon given to us agrees with sectionproperties: the gap is the polygon's
        m = len(outer)
        poly = Section.from_table(outer, [[i + 1, (i + 1) % m + 1, 0.0] for i in range(m)])
        mine = section_properties(poly, warping=False)
        for k in keys:
            assert getattr(mine, k) == pytest.approx(sp[k], rel=1e-9), (n, k)
    for k in keys:  # second-order convergence of the chords: ~16× per 4× segments
        assert history[0][k] > 8 * history[1][k] > 64 * history[2][k], (k, [h[k] for h in history])
    assert max(history[2].values()) < 1e-4
