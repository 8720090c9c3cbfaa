"""The RIM engine against closed forms, textbook formulas, published tables and invariants."""

import dataclasses
import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from propgeo_occ import GeometryError, Solid, extrude, integrate, mass_properties, revolve
from propgeo_occ.nurbs import insert_knot_surface
from propgeo_occ.sections.shapes import circle, filleted_polygons, rectangle
from propgeo_occ.suite import closed_form
from propgeo_occ.suite.cases import builtin_cases, c_beam_section, ipe200_section, wheel_section
from propgeo_occ.suite.compare import compare

RTOL = 1e-13
CASES = {c.name: c for c in builtin_cases()}


def _size(solid):
    return solid.size


@pytest.mark.parametrize("name", list(CASES))
def test_builtin_case_matches_closed_form(name):
    case = CASES[name]
    solid = case.solid()
    props = mass_properties(solid)
    cmp = compare(props, case.exact(), _size(solid))
    for q, d in cmp.diff.items():
        assert d <= RTOL, f"{name}: {q} differs by {d:.2e} relative"
    assert cmp.estimate_holds(), f"{name}: error estimate {cmp.estimate} below true {cmp.diff}"


@pytest.mark.parametrize("name", [n for n, c in CASES.items() if c.textbook])
def test_builtin_case_matches_textbook_formula(name):
    """Independent of the closed-form module: textbook formulas for the primitives."""
    case = CASES[name]
    book = case.textbook()
    props = mass_properties(case.solid())
    assert props.volume == pytest.approx(book["volume"], rel=RTOL)
    assert props.area == pytest.approx(book["area"], rel=RTOL)
    if "principal_moments" in book:
        np.testing.assert_allclose(props.principal_moments, book["principal_moments"], rtol=RTOL)


def test_c_beam_reproduces_solidworks_table_3():
    props = mass_properties(extrude(c_beam_section(), 10.0))
    assert round(props.volume, 4) == 102.5106
    assert round(props.area, 4) == 431.6172
    assert round(props.centroid[0], 6) == -0.062315
    assert abs(props.centroid[1]) < 1e-14 and props.centroid[2] == pytest.approx(5.0, rel=1e-15)


def test_ipe200_matches_published_section_table():
    """ArcelorMittal/Eurocode table for IPE 200: A 28.48 cm², Iy 1943 cm⁴, Iz 142.4 cm⁴."""
    L = 500.0
    props = mass_properties(extrude(ipe200_section(), L))
    ii = props.inertia
    iy_section = (ii[0, 0] + ii[2, 2] - ii[1, 1]) / 2 / L  # ∫y² dA
    ix_section = (ii[1, 1] + ii[2, 2] - ii[0, 0]) / 2 / L  # ∫x² dA
    assert props.volume / L / 100 == pytest.approx(28.48, rel=5e-4)
    assert iy_section / 1e4 == pytest.approx(1943, rel=5e-4)
    assert ix_section / 1e4 == pytest.approx(142.4, rel=5e-4)


def test_error_falls_with_gauss_order_until_round_off():
    solid = extrude(c_beam_section(), 10.0)
    exact = 102.5106186954104
    errs = [abs(mass_properties(solid, gauss_points=n).volume - exact) / exact for n in (4, 6, 8, 10, 12, 16)]
    assert 1e-9 < errs[1] < 1e-6  # the paper's 6 points: error of order 1e-8
    assert all(b < a for a, b in zip(errs[:4], errs[1:5]))
    assert errs[-1] < 1e-15 and errs[-2] < 1e-15  # plateau at round-off


@pytest.mark.parametrize("n", [3, 4, 6, 8])
def test_forced_rule_error_estimate_bounds_true_error(n):
    for name in ("c_beam", "torus", "sphere", "wheel_sector"):
        case = CASES[name]
        solid = case.solid()
        cmp = compare(mass_properties(solid, gauss_points=n), case.exact(), _size(solid))
        assert cmp.estimate_holds(), f"{name} at {n} points: estimate {cmp.estimate} < true {cmp.diff}"


def test_density_scales_mass_and_inertia():
    solid = CASES["wheel"].solid()
    a, b = mass_properties(solid), mass_properties(solid, density=7.85)
    assert b.mass == pytest.approx(7.85 * a.volume, rel=1e-15)
    np.testing.assert_allclose(b.inertia, 7.85 * a.inertia, rtol=1e-14, atol=1e-14 * np.abs(b.inertia).max())
    np.testing.assert_allclose(b.radii_of_gyration, a.radii_of_gyration, rtol=1e-14)


def test_parallel_axis_identity_and_principal_frame():
    props = mass_properties(CASES["elbow"].solid())
    c = props.centroid
    shift = props.mass * (c @ c * np.eye(3) - np.outer(c, c))
    np.testing.assert_allclose(props.inertia_origin, props.inertia + shift, rtol=1e-13, atol=1e-13 * np.abs(props.inertia_origin).max())
    ax = props.principal_axes
    np.testing.assert_allclose(ax @ ax.T, np.eye(3), atol=1e-14)
    assert np.linalg.det(ax) == pytest.approx(1.0)
    np.testing.assert_allclose(ax @ props.inertia @ ax.T, np.diag(props.principal_moments), atol=1e-12 * props.principal_moments.max())


def test_inertia_convention_is_occt_minus_products():
    # An offset block x in [1, 3], y in [0, 1]: ∫xy dV about the centroid is 0, so use an L shape.
    L = filleted_polygons([[[0, 0], [3, 0], [3, 1], [1, 1], [1, 3], [0, 3]]])
    props = mass_properties(extrude(L, 1.0))
    ex = closed_form.extruded(L, 1.0)
    xy_product = closed_form.section_moment(L, 1, 1) - ex.volume * ex.centroid[0] * ex.centroid[1]
    assert xy_product < 0
    assert props.inertia[0, 1] == pytest.approx(-xy_product, rel=1e-13)


@given(st.floats(-180, 180), st.floats(-50, 50), st.floats(-50, 50), st.booleans())
def test_rigid_motion_of_the_section(angle, dx, dy, mirror):
    base = wheel_section()
    moved = base.moved(angle, (dx, dy), mirror=mirror)
    a, b = mass_properties(extrude(base, 3.0)), mass_properties(extrude(moved, 3.0))
    assert b.volume == pytest.approx(a.volume, rel=1e-13)
    assert b.area == pytest.approx(a.area, rel=1e-13)
    c, s = math.cos(math.radians(angle)), math.sin(math.radians(angle))
    r = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ (np.diag([1, -1, 1]) if mirror else np.eye(3))
    size = _size(extrude(moved, 3.0))
    np.testing.assert_allclose(b.centroid, r @ a.centroid + [dx, dy, 0], atol=1e-13 * size)
    np.testing.assert_allclose(b.inertia, r @ a.inertia @ r.T, atol=1e-13 * np.abs(a.inertia).max())


@given(st.floats(-180, 180), st.floats(-20, 20), st.floats(-20, 20))
def test_revolution_is_invariant_under_a_rigid_motion_of_section_and_axis(angle, dx, dy):
    sec = filleted_polygons([rectangle(2, 3, center=(4, 1))], [0.4])
    a = mass_properties(revolve(sec, (0, 0), (0, 1), 210))
    c, s = math.cos(math.radians(angle)), math.sin(math.radians(angle))
    rot = np.array([[c, -s], [s, c]])
    b = mass_properties(revolve(sec.moved(angle, (dx, dy)), (dx, dy), rot @ [0, 1], 210))
    assert b.volume == pytest.approx(a.volume, rel=1e-13)
    assert b.area == pytest.approx(a.area, rel=1e-13)
    np.testing.assert_allclose(np.sort(b.principal_moments), np.sort(a.principal_moments), rtol=1e-12)


def test_knot_insertion_leaves_properties_unchanged():
    solid = CASES["wheel_sector"].solid()
    refined = []
    for f in solid.faces:
        s = f.surface
        s = insert_knot_surface(s, 0.37, 0) if s.degree_u > 1 or len(s.breakpoints_u()) > 2 else s
        s = insert_knot_surface(s, 0.61, 1)
        refined.append(dataclasses.replace(f, surface=s))
    a = mass_properties(solid)
    b = mass_properties(Solid(tuple(refined)))
    assert b.volume == pytest.approx(a.volume, rel=1e-14)
    assert b.area == pytest.approx(a.area, rel=1e-14)
    np.testing.assert_allclose(b.inertia, a.inertia, atol=1e-13 * np.abs(a.inertia).max())


def test_trimmed_face_with_interior_knots_splits_radial_lines():
    """A cap whose planar patch has interior knots (and a curved trim) keeps its exact area."""
    sec = circle(1.0, center=(0.2, 0.1))
    solid = extrude(sec, 2.0)
    top = solid.faces[-1]
    s = top.surface
    for u in (0.3, 0.55, 0.8):
        s = insert_knot_surface(s, u, 0)
    for v in (0.25, 0.5):
        s = insert_knot_surface(s, v, 1)
    faces = solid.faces[:-1] + (dataclasses.replace(top, surface=s),)
    props = mass_properties(Solid(faces))
    assert props.volume == pytest.approx(2 * math.pi, rel=RTOL)
    assert props.area == pytest.approx(2 * math.pi + 4 * math.pi, rel=RTOL)


def test_integrate_polynomials_and_a_variable_density():
    sphere = CASES["sphere"].solid()  # radius 3 about the origin
    r = integrate(sphere, lambda x, y, z: x * x + y * y + z * z)
    assert r.value == pytest.approx(4 * math.pi * 3**5 / 5, rel=RTOL)
    assert r.error < 1e-12 * r.value
    one = integrate(sphere, lambda x, y, z: np.ones_like(x))
    assert one.value == pytest.approx(36 * math.pi, rel=RTOL)
    # cylinder r = 2 about (1, 0.5), z in [0, 5], density 1 + 0.1 z: mass = π r² (5 + 0.1·12.5)
    cyl = CASES["cylinder"].solid()
    m = integrate(cyl, lambda x, y, z: 1 + 0.1 * z)
    assert m.value == pytest.approx(math.pi * 4 * (5 + 1.25), rel=RTOL)
    # non-polynomial: exp(-z) on the cylinder: π r² (1 − e^−5)
    e = integrate(cyl, lambda x, y, z: np.exp(-z))
    assert e.value == pytest.approx(math.pi * 4 * (1 - math.exp(-5)), rel=1e-12)
    assert abs(e.value - math.pi * 4 * (1 - math.exp(-5))) <= e.error


def test_integrate_matches_moments_on_a_non_star_shaped_solid():
    solid = CASES["c_beam"].solid()
    props = mass_properties(solid)
    val = integrate(solid, lambda x, y, z: x).value
    assert val == pytest.approx(props.volume * props.centroid[0], rel=1e-12)


def test_sphere_pole_is_integrated_without_division_by_zero():
    with np.errstate(divide="raise", invalid="raise", over="raise"):
        props = mass_properties(CASES["sphere"].solid())
    assert props.volume == pytest.approx(36 * math.pi, rel=RTOL)


@pytest.mark.parametrize("call,pattern", [
    (lambda s: revolve(s, (4.5, 0), (0, 1)), "crosses the revolution axis"),
    (lambda s: revolve(s, (0, 0), (0, 0)), "direction is zero"),
    (lambda s: revolve(s, (0, 0), (0, 1), 0.0), r"angle must be in \(0, 360\]"),
    (lambda s: revolve(s, (0, 0), (0, 1), 400.0), r"angle must be in \(0, 360\]"),
    (lambda s: extrude(s, -1.0), "length must be positive"),
    (lambda s: extrude(s, float("nan")), "length must be positive"),
    (lambda s: mass_properties(extrude(s, 1.0), density=0.0), "density must be positive"),
])
def test_bad_solid_requests(call, pattern):
    sec = filleted_polygons([rectangle(2, 2, center=(4, 0))])
    with pytest.raises(GeometryError, match=pattern):
        call(sec)


def test_open_and_inverted_solids_are_rejected():
    solid = extrude(c_beam_section(), 10.0)
    with pytest.raises(GeometryError, match="is not closed"):
        mass_properties(Solid(solid.faces[1:], "open"))
    flipped = tuple(dataclasses.replace(f, reversed=not f.reversed) for f in solid.faces)
    inside_out = mass_properties(Solid(flipped, "inside-out"))  # reoriented, as ``propgeo props`` does
    assert inside_out.reoriented and inside_out.volume == pytest.approx(mass_properties(solid).volume, rel=1e-14)
    flat = Solid(solid.faces[:1] + tuple(dataclasses.replace(f, reversed=not f.reversed) for f in solid.faces[:1]))
    with pytest.raises(GeometryError, match="encloses no volume"):  # a face and its twin, back to back
        mass_properties(flat)


def test_core_imports_without_occ():
    code = "import sys, propgeo_occ, propgeo_occ.suite.run, propgeo_occ.cli; " \
           "bad=[m for m in sys.modules if m.split('.')[0] in ('OCP','build123d','cadquery')]; " \
           "assert not bad, bad"
    subprocess.run([sys.executable, "-c", code], check=True)


def test_closure_and_orientation_are_data_not_messages():
    import dataclasses

    from propgeo_occ.errors import NotClosedError
    from propgeo_occ.properties.mass import flipped

    solid = extrude(filleted_polygons([rectangle(2, 3)]), 4.0)
    open_box = Solid(solid.faces[:-1], "open box")
    with pytest.raises(NotClosedError) as exc:
        mass_properties(open_box)
    assert exc.value.area == pytest.approx(2 * 3 + 2 * (2 + 3) * 4, rel=1e-13)  # a cap is missing
    assert exc.value.gap == pytest.approx(6.0, rel=1e-13) and exc.value.relative_gap > 0.1
    assert "area only" in str(exc.value) and "round-off" in str(exc.value)
    inside_out = Solid(tuple(dataclasses.replace(f, reversed=not f.reversed) for f in solid.faces), "inside out")
    p = mass_properties(inside_out)
    assert p.reoriented and p.volume == pytest.approx(24.0, rel=1e-14)
    assert any("point inward (volume -24" in n for n in p.notes)
    # the flipped solid reuses the sums (no second integration)
    again = flipped(inside_out)
    assert again.cache.moments
    assert mass_properties(again).volume == pytest.approx(24.0, rel=1e-14) and not mass_properties(again).reoriented


def test_the_same_solid_asked_again_reuses_its_integrals():
    solid = extrude(filleted_polygons([rectangle(2, 3)]), 4.0)
    a = mass_properties(solid)
    (sums,) = solid.cache.moments.values()
    b = mass_properties(solid, density=7.85)
    assert list(solid.cache.moments.values()) == [sums]
    assert b.mass == pytest.approx(7.85 * a.volume, rel=1e-15) and b.volume == a.volume


def _box(x0, y0, z0, a, b, c):
    return extrude(filleted_polygons([rectangle(a, b, center=(x0 + a / 2, y0 + b / 2))]), c).transformed(np.eye(3), (0.0, 0.0, z0))


def _box_inertia(a, b, c, m):
    return m / 12 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])


def test_combined_inertia_is_the_textbook_parallel_axis_sum():
    """Two boxes off each other's axes in all three directions: the combined inertia about the
    common centroid against the textbook sum (a sign slip in the parallel-axis term fails)."""
    from propgeo_occ.properties.mass import combined

    dims = [(0.0, 0.0, 0.0, 1.0, 2.0, 3.0), (3.0, -1.0, 2.0, 2.0, 1.0, 0.5)]
    parts = [mass_properties(_box(*d)) for d in dims]
    got = combined(parts)
    masses = [a * b * c for *_, a, b, c in dims]
    centres = [np.array([x + a / 2, y + b / 2, z + c / 2]) for x, y, z, a, b, c in dims]
    M = sum(masses)
    C = sum(m * c for m, c in zip(masses, centres)) / M
    want = sum(_box_inertia(a, b, c, m) + m * ((k - C) @ (k - C) * np.eye(3) - np.outer(k - C, k - C))
               for (*_, a, b, c), m, k in zip(dims, masses, centres))
    assert got.volume == pytest.approx(M, rel=1e-14)
    np.testing.assert_allclose(got.centroid, C, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(got.inertia, want, rtol=1e-13, atol=1e-13 * np.abs(want).max())
    assert abs(want[0, 1]) > 1.0  # the off-diagonal parallel-axis terms matter here
    # and the same as one integral over both bodies' faces
    both = mass_properties(Solid(_box(*dims[0]).faces + _box(*dims[1]).faces, "both"))
    np.testing.assert_allclose(got.inertia, both.inertia, rtol=1e-13, atol=1e-13 * np.abs(want).max())
    np.testing.assert_allclose(got.inertia_origin, both.inertia_origin, rtol=1e-13, atol=1e-13 * np.abs(want).max())


def test_every_length_field_scales_with_its_dimension():
    """scaled (a change of unit) and the exact power-of-two rescaling move each field by its own
    dimension: volume 3, area 2, centroid 1, inertia and inertia about the origin 5."""
    from propgeo_occ.properties.mass import _ldexp_lengths, scaled

    p = mass_properties(_box(1.0, 2.0, 3.0, 1.0, 2.0, 3.0))
    for q, e in ((scaled(p, 2.0), 1), (_ldexp_lengths(p, 3), 3)):
        f = 2.0 ** e
        assert q.volume == p.volume * f**3 and q.area == p.area * f**2
        np.testing.assert_array_equal(q.centroid, p.centroid * f)
        np.testing.assert_array_equal(q.inertia, p.inertia * f**5)
        np.testing.assert_array_equal(q.inertia_origin, p.inertia_origin * f**5)
        assert q.error.volume == p.error.volume * f**3


def test_the_tight_box_of_curved_faces_is_their_exact_extent():
    """properties/bounds.tight_box: the six extremes of every face refined at once, against
    closed forms (a torus tilted out of its axes' alignment has interior extremes; a filleted
    box's extremes lie on its trimming curves)."""
    from build123d import Box, Rot, Torus, fillet

    from propgeo_occ import solids_of
    from propgeo_occ.properties.bounds import tight_box

    (box,) = solids_of(fillet(Box(40, 20, 10).edges(), 2.0))
    np.testing.assert_allclose(tight_box(box), [[-20, -10, -5], [20, 10, 5]], rtol=0, atol=1e-12)
    (torus,) = solids_of(Rot(30, 0, 0) * Torus(10, 2))
    c, s = np.cos(np.radians(30)), np.sin(np.radians(30))
    # a circle of radius R in a plane tilted by 30° about x, swept by a ball of radius r
    half = np.array([12.0, 10 * c + 2, 10 * s + 2])
    np.testing.assert_allclose(tight_box(torus), [-half, half], rtol=0, atol=1e-9)
