"""Torsion, warping and shear by isogeometric BEM (sections/bem.py, sections/torsion.py): closed
forms, symmetry, identities, convergence at corners, sectionproperties, and bad input."""

from __future__ import annotations

import json
import math
import subprocess
import sys
import warnings

import numpy as np
import pytest

import propgeo_occ as pg
from propgeo_occ.errors import SectionError
from propgeo_occ.sections import bem, shapes
from propgeo_occ.sections.figure import PlaneFigure
from propgeo_occ.sections.section import Section
from propgeo_occ.sections.torsion import _omega_squared, torsion_properties
from propgeo_occ.suite.sections import saint_venant_rectangle  # Saint-Venant's series, its ζ(5) tail exact


def _run(*args):
    return subprocess.run([sys.executable, "-m", "propgeo_occ.cli", *args], capture_output=True, text=True)


def _rect(b: float, t: float) -> Section:
    return Section.from_table([[0, 0], [b, 0], [b, t], [0, t]], [[1, 2, 0], [2, 3, 0], [3, 4, 0], [4, 1, 0]])


def test_gauss_log_rule_is_exact_for_log_times_polynomials():
    x, w = bem.gauss_log(12)
    for k in range(24):
        assert abs(w @ x ** k - 1 / (k + 1) ** 2) <= 1e-15 * max(1, 1 / (k + 1) ** 2) * 4


@pytest.mark.parametrize("ratio", [1, 2, 5, 10])
def test_rectangle_torsion_constant_matches_saint_venant_series(ratio):
    sp = pg.section_properties(_rect(float(ratio), 1.0))
    exact = saint_venant_rectangle(float(ratio), 1.0)
    assert abs(sp.j - exact) <= 1e-10 * exact
    assert abs(sp.j - exact) <= sp.torsion.errors["j"]  # the estimate covers the error
    assert sp.torsion.errors["j"] <= 1e-9 * exact       # and is not vacuous
    # two axes of symmetry: both shear centres at the centroid
    for k, c in (("x_se", sp.cx), ("x_st", sp.cx), ("y_se", sp.cy), ("y_st", sp.cy)):
        assert abs(getattr(sp, k) - c) <= 1e-10 * ratio
    # ν = 0: the flexure functions are polynomials and the shear area is 5/6 of the area
    assert sp.a_sx == pytest.approx(5 / 6 * sp.area, rel=1e-11)
    assert sp.a_sy == pytest.approx(5 / 6 * sp.area, rel=1e-11)


@pytest.mark.parametrize("outer, inner", [(1.0, None), (2.0, 1.0), (1.0, 0.9), (3.0, 0.2)])
def test_circle_and_annulus(outer, inner):
    sec = shapes.circle(outer, (0.3, -2.0)) if inner is None else shapes.annulus(outer, inner, (0.3, -2.0))
    sp = pg.section_properties(sec)
    exact = math.pi * (outer ** 4 - (inner or 0.0) ** 4) / 2
    assert abs(sp.j - exact) <= 1e-12 * exact
    assert abs(sp.j - exact) <= sp.torsion.errors["j"]
    assert abs(sp.gamma) <= 1e-12 * exact * outer * outer  # ω = 0: no warping
    for k, c in (("x_se", 0.3), ("x_st", 0.3), ("y_se", -2.0), ("y_st", -2.0)):
        assert abs(getattr(sp, k) - c) <= 1e-12 * outer
    if inner is None:  # ν = 0: 6/7 of the area (sectionproperties agrees, see below)
        assert sp.a_sx == pytest.approx(6 / 7 * sp.area, rel=1e-12)


def test_thin_tube_follows_bredt_without_a_special_case():
    """A thin square tube: Bredt's J = 4 A_m² t / s to O(t/b), with no special case for the
    closed section."""
    b, t = 100.0, 2.0
    sec = shapes.filleted_polygons([shapes.rectangle(b, b), shapes.rectangle(b - 2 * t, b - 2 * t)])
    sp = pg.section_properties(sec)
    bm = b - t
    bredt = 4 * (bm * bm) ** 2 * t / (4 * bm)
    assert abs(sp.j - bredt) / bredt < 3 * t / b
    assert sp.torsion.errors["j"] < 1e-6 * sp.j


def test_omega_squared_identity_on_a_multiply_connected_figure():
    """∫∫ ω² dA from the boundary (with unknown per-loop constants of the conjugate) against the
    polynomial integral, for ω = x² − y² and x³ − 3xy² on an off-centre annulus."""
    fig = PlaneFigure.from_section(shapes.annulus(2.0, 0.7, (0.4, 0.1)))
    b = bem.boundary(bem.build_panels(fig, np.array([0.0, 0.0]), -1, rtol=1e-10, size=1.0), 12)
    x, y = b.x[:, 0], b.x[:, 1]
    cases = ((x * x - y * y, 2 * x * y, x ** 5 / 5 - 2 * x ** 3 * y * y / 3 + x * y ** 4),
             (x ** 3 - 3 * x * y * y, 3 * x * x * y - y ** 3,
              x ** 7 / 7 - 6 * x ** 5 * y * y / 5 + 9 * x ** 3 * y ** 4 / 3))
    for omega, conj, antider in cases:
        exact = float(np.sum(b.w * antider * b.n[:, 0]))  # ∫∫ f dA = ∮ F n_x ds, F_x = f
        value = _omega_squared(b, omega, conj + 0.37 * (b.loop == 1) - 1.1 * (b.loop == 0))
        assert value == pytest.approx(exact, rel=1e-12)


def test_omega_squared_with_a_period_around_the_hole():
    """ω = Re 1/(z − z₀), z₀ inside the hole but off its centre: h has a nonzero period around the
    hole, so the antiderivative needs its logarithm and the hole's constant; against polar
    quadrature (Gauss in r, the periodic trapezoid in θ: both spectral here)."""
    c, z0 = np.array([0.4, 0.1]), np.array([0.65, -0.05])
    fig = PlaneFigure.from_section(shapes.annulus(2.0, 0.7, tuple(c)))
    b = bem.boundary(bem.build_panels(fig, np.array([0.0, 0.0]), -1, rtol=1e-10, size=1.0), 12)
    d = b.x - z0 / 2  # the panels are in units of 2^-1
    r2 = (d * d).sum(axis=1)
    value = _omega_squared(b, d[:, 0] / r2, -d[:, 1] / r2 + 0.3 * (b.loop == 1))
    rg, wr = np.polynomial.legendre.leggauss(60)
    r = 0.35 + 0.65 * (rg + 1) / 2  # radii in units of 2^-1: 0.7/2 .. 2/2
    th = np.linspace(0, 2 * np.pi, 800, endpoint=False)
    x = c[0] / 2 + r[:, None] * np.cos(th) - z0[0] / 2
    y = c[1] / 2 + r[:, None] * np.sin(th) - z0[1] / 2
    omega = x / (x * x + y * y)
    exact = float(np.sum((wr * 0.65 / 2 * r)[:, None] * omega ** 2) * 2 * np.pi / len(th))
    assert value == pytest.approx(exact, rel=1e-12)


def test_gamma_of_a_section_with_two_unequal_holes_against_sectionproperties():
    """No symmetry, two holes whose periods do not vanish: Γ (and J) against sectionproperties'
    fine mesh."""
    warnings.simplefilter("ignore")
    from sectionproperties.analysis import Section as SpSection
    from sectionproperties.pre.library import rectangular_section

    outer = shapes.rectangle(100, 60)
    holes = [shapes.rectangle(30, 40, center=(-25, 0))[::-1], shapes.rectangle(20, 20, center=(25, 10))[::-1]]
    ours = pg.section_properties(shapes.filleted_polygons([outer] + holes))
    geom = (rectangular_section(d=60, b=100).shift_section(-50, -30)
            - rectangular_section(d=40, b=30).shift_section(-40, -20)
            - rectangular_section(d=20, b=20).shift_section(15, 0))
    geom.create_mesh(mesh_sizes=[2.0])
    s = SpSection(geom)
    s.calculate_geometric_properties()
    s.calculate_warping_properties()
    assert ours.gamma == pytest.approx(s.get_gamma(), rel=1e-3)
    assert ours.j == pytest.approx(s.get_j(), rel=1e-3)
    assert ours.torsion.errors["gamma"] < 1e-6 * ours.gamma


def test_reentrant_corner_converges_with_grading():
    """An L (one 270° corner, ω ~ r^(2/3)): the error falls as the grading deepens, and each
    estimate covers the difference to the finest solve."""
    sec = Section.from_table([[0, 0], [2, 0], [2, 0.4], [0.4, 0.4], [0.4, 1.5], [0, 1.5]],
                             [[1, 2, 0], [2, 3, 0], [3, 4, 0], [4, 5, 0], [5, 6, 0], [6, 1, 0]])
    fig = PlaneFigure.from_section(sec)
    best = torsion_properties(fig, rtol=1e-13)
    errs = []
    for rtol in (1e-4, 1e-7, 1e-10):
        t = torsion_properties(fig, rtol=rtol)
        err = abs(t.j - best.j)
        errs.append(err)
        assert err <= t.errors["j"] + best.errors["j"]
    assert errs[0] > 30 * errs[1] > 0 and errs[1] > 30 * errs[2]
    assert errs[2] <= 1e-10 * best.j


def test_symmetric_sections_put_the_shear_centre_on_their_axes():
    ipe = pg.section_properties(Section.from_json("examples/ipe200.json"))
    for k in ("x_se", "y_se", "x_st", "y_st"):
        assert abs(getattr(ipe, k)) <= 1e-10 * 200
    ch = pg.section_properties(shapes.channel_section(250, 90, 15, 8, 12), nu=0.3)
    assert abs(ch.y_se - 125.0) <= 1e-10 * 250 and abs(ch.y_st - 125.0) <= 1e-10 * 250
    assert ch.x_se < 0 and ch.x_st < 0  # behind the web, away from the flanges
    assert ch.x_se != ch.x_st  # ν = 0.3 moves the elastic centre off Trefftz's


def test_elastic_and_trefftz_shear_centres_agree_at_zero_poisson_ratio():
    sp = pg.section_properties(shapes.angle_section(150, 90, 12, 10, 5), nu=0.0)
    assert sp.x_se == pytest.approx(sp.x_st, abs=1e-9 * 150)
    assert sp.y_se == pytest.approx(sp.y_st, abs=1e-9 * 150)


SP_CASES = {
    "i_section": (dict(d=200, b=100, t_f=8.5, t_w=5.6, r=12), lambda: shapes.i_section(200, 100, 8.5, 5.6, 12)),
    "channel_section": (dict(d=250, b=90, t_f=15, t_w=8, r=12), lambda: shapes.channel_section(250, 90, 15, 8, 12)),
    "angle_section": (dict(d=150, b=90, t=12, r_r=10, r_t=5), lambda: shapes.angle_section(150, 90, 12, 10, 5)),
}


@pytest.mark.parametrize("name", sorted(SP_CASES))
def test_sectionproperties_converges_towards_ours(name):
    """sectionproperties (triangles, polygonal fillets) on a coarse and a fine mesh: its fine
    answer is within its own discretisation error of ours, and closer than its coarse one."""
    warnings.simplefilter("ignore")
    from sectionproperties.analysis import Section as SpSection
    from sectionproperties.pre import Material
    import sectionproperties.pre.library as lib

    kwargs, ours_of = SP_CASES[name]
    ours = pg.section_properties(ours_of(), nu=0.3)
    mat = Material("steel", elastic_modulus=1.0, poissons_ratio=0.3, yield_strength=1.0, density=1.0, color="w")
    theirs = []
    for mesh, n_r in ((8.0, 12), (2.0, 24)):
        geom = getattr(lib, name)(**kwargs, n_r=n_r, material=mat)
        geom.create_mesh(mesh_sizes=[mesh])
        s = SpSection(geom)
        s.calculate_geometric_properties()
        s.calculate_warping_properties()
        (xse, yse), (xst, yst) = s.get_sc(), s.get_sc_t()
        asx, asy = s.get_eas()
        theirs.append(dict(j=s.get_ej(), gamma=s.get_egamma(), x_se=xse, y_se=yse, x_st=xst, y_st=yst, a_sx=asx, a_sy=asy))
    size = max(kwargs.get("d", 0), kwargs.get("b", 0))
    for k, coarse in theirs[0].items():
        fine, mine = theirs[1][k], getattr(ours, k)
        scale = size if k[0] in "xy" else abs(mine)
        assert abs(fine - mine) <= 2e-3 * scale, k
        if abs(coarse - mine) > 1e-6 * scale:  # those it resolves at all
            assert abs(fine - mine) < abs(coarse - mine), k
        assert ours.torsion.errors[k] < 1e-6 * scale  # ours: far below theirs


def test_cli_prints_torsion_with_estimates():
    out = _run("section", "examples/ipe200.json")
    assert out.returncode == 0
    for label in ("torsion constant j", "warping constant gamma", "shear centre x_se", "shear area a_sx"):
        line = next(l for l in out.stdout.splitlines() if label in l)
        assert "(±" in line
    j = pg.section_properties(Section.from_json("examples/ipe200.json")).j
    data = json.loads(_run("section", "examples/ipe200.json", "--json", "--nu", "0.3").stdout)
    assert data["j"] == pytest.approx(j, rel=1e-9) and data["nu"] == 0.3
    names = {"j", "gamma", "x_se", "y_se", "x_st", "y_st", "a_sx", "a_sy"}
    assert names <= set(data) and names <= set(data["errors"])
    quiet = json.loads(_run("section", "examples/ipe200.json", "--json", "--no-warping").stdout)
    assert "j" not in quiet
    bad = _run("section", "examples/ipe200.json", "--nu", "0.7")
    assert bad.returncode == 2 and "Poisson" in bad.stderr and "Traceback" not in bad.stderr


def test_separate_regions_have_no_torsion_and_say_why():
    two = shapes.filleted_polygons([shapes.rectangle(1, 1), shapes.rectangle(1, 1, center=(3, 0))])
    sp = pg.section_properties(two)
    assert sp.torsion is None and "connected region" in sp.note
    with pytest.raises(AttributeError, match="connected region"):
        _ = sp.j
    with pytest.raises(SectionError, match="connected region"):
        torsion_properties(PlaneFigure.from_section(two))
    with pytest.raises(SectionError, match="Poisson"):
        pg.section_properties(_rect(1, 1), nu=0.5)
    assert pg.section_properties(_rect(1, 1), warping=False).torsion is None


def test_builtin_section_suite_passes_and_catches_a_wrong_answer():
    from dataclasses import replace

    from propgeo_occ.render.suite import sections_markdown
    from propgeo_occ.suite.sections import TORSION_TOLERANCE, run_section_case, section_cases

    cases = {c.name: c for c in section_cases()}
    rows = [run_section_case(cases[n]) for n in ("circle", "rectangle_5", "channel_shear_centre")]
    assert all(r["verdict"] == "pass" for r in rows)
    assert "rectangle_5" in "\n".join(sections_markdown(rows, TORSION_TOLERANCE))
    wrong = replace(cases["rectangle_5"], exact=lambda: {"j": cases["rectangle_5"].exact()["j"] * (1 + 1e-9)})
    assert run_section_case(wrong)["verdict"] == "differs"


def test_ellipse_closed_forms_and_the_warping_function_inside():
    """An ellipse (smooth, no corners): J = πa³b³/(a² + b²) and ω = −k x y exactly, so
    Γ = k² ∫∫ x²y² dA = k² π a³ b³ / 24, with k = (a² − b²)/(a² + b²)."""
    from propgeo_occ.sections.torsion import warping_function

    a, b = 3.0, 1.0
    fig = shapes.ellipse(a, b, (2.0, 1.0))
    sp = pg.section_properties(fig)
    k = (a * a - b * b) / (a * a + b * b)
    assert sp.j == pytest.approx(math.pi * a ** 3 * b ** 3 / (a * a + b * b), rel=1e-13)
    assert sp.gamma == pytest.approx(k * k * math.pi * a ** 3 * b ** 3 / 24, rel=1e-12)
    assert abs(sp.x_se - 2.0) < 1e-12 and abs(sp.y_se - 1.0) < 1e-12
    pts = np.array([[2.5, 1.3], [0.8, 1.5], [4.0, 0.8], [2.0, 1.0]])
    w = warping_function(fig, pts, geometry=sp)
    assert w == pytest.approx(-k * (pts[:, 0] - 2.0) * (pts[:, 1] - 1.0), abs=1e-9)


def test_plot_draws_the_warping_function_and_the_shear_centre(tmp_path):
    from propgeo_occ.sections.plot import plot_section

    sec = shapes.channel_section(250, 90, 15, 8, 12)
    sp = pg.section_properties(sec)
    out = plot_section(PlaneFigure.from_section(sec), sp, tmp_path / "c.png")
    import matplotlib.image as mpimg

    img = mpimg.imread(out)
    assert img.shape[:2] == (600, 800)
    assert img[..., :3].std(axis=(0, 1)).max() > 0.05  # a colour map, not one flat fill
