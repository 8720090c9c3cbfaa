"""NURBS core: basis functions against scipy, exact arcs, derivatives, knot insertion."""

import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st
from scipy.interpolate import BSpline

from propgeo_occ.errors import NurbsError
from propgeo_occ.nurbs import (
    NurbsCurve, NurbsSurface, design_matrix, find_spans, insert_knot_curve, insert_knot_surface,
    make_arc, make_circle, make_line, validate_knots,
)


@st.composite
def knot_vectors(draw):
    p = draw(st.integers(1, 5))
    n_inner = draw(st.integers(0, 6))
    inner = sorted(draw(st.lists(st.floats(0.01, 0.99), min_size=n_inner, max_size=n_inner)))
    # cap multiplicity at p
    kept = []
    for x in inner:
        if kept.count(x) < p:
            kept.append(x)
    knots = np.array([0.0] * (p + 1) + kept + [1.0] * (p + 1))
    return p, knots


@given(knot_vectors(), st.lists(st.floats(0.0, 1.0), min_size=1, max_size=20))
def test_basis_matches_scipy_and_sums_to_one(kv, us):
    p, knots = kv
    u = np.array(us)
    d = design_matrix(knots, p, u, 1)
    ref = BSpline.design_matrix(np.clip(u, 0, np.nextafter(1.0, 0)), knots, p).toarray()
    np.testing.assert_allclose(d[0], ref, atol=1e-13)
    np.testing.assert_allclose(d[0].sum(axis=1), 1.0, rtol=1e-14)
    # derivatives against scipy on each basis function
    n = knots.size - p - 1
    for i in range(n):
        c = np.zeros(n)
        c[i] = 1.0
        ok = u < 1.0
        np.testing.assert_allclose(d[1][ok, i], BSpline(knots, c, p).derivative()(u[ok]), atol=1e-9 * max(1, np.abs(d[1]).max()))


def test_find_spans_right_end_and_repeated_knots():
    knots = np.array([0, 0, 0, 0.5, 0.5, 1, 1, 1.0])
    spans = find_spans(knots, 2, np.array([0.0, 0.25, 0.5, 0.75, 1.0]))
    assert spans.tolist() == [2, 2, 4, 4, 4]


@pytest.mark.parametrize("knots,p,n", [
    ([0, 0, 1, 0.5, 1, 1], 1, 4),        # decreasing
    ([0, 0, 0.5, 0.5, 1, 1], 1, 4),      # interior multiplicity 2 > degree 1
    ([0, 0, 1, 1], 1, 3),                # wrong count
    ([0, 0, np.nan, 1, 1], 1, 3),
])
def test_bad_knot_vectors_raise(knots, p, n):
    with pytest.raises(NurbsError):
        validate_knots(np.array(knots, float), p, n)


@pytest.mark.parametrize("sweep_deg", [1.0, 45.0, 89.9, 90.0, 135.0, 180.0, 270.0, 359.0, 360.0, -200.0])
def test_arc_is_exact_circle(sweep_deg):
    c = np.array([1.5, -2.0])
    arc = make_arc(c, 3.0, 0.7, math.radians(sweep_deg))
    assert len(arc.breakpoints()) - 1 == max(1, math.ceil(abs(sweep_deg) / 90 - 1e-9))
    t = np.linspace(0, 1, 201)
    pts, d1 = arc.derivatives(t)
    np.testing.assert_allclose(np.linalg.norm(pts - c, axis=1), 3.0, rtol=2e-15)
    # tangent orthogonal to the radius, pointing in the sweep direction
    assert np.abs(np.einsum("ij,ij->i", pts - c, d1)).max() < 1e-12 * np.abs(d1).max()
    ang = np.unwrap(np.arctan2(*(pts - c).T[::-1]))
    np.testing.assert_allclose(ang[-1] - ang[0], math.radians(sweep_deg), atol=1e-13)


def test_arc_derivative_matches_finite_difference():
    arc = make_arc(np.zeros(3), 2.0, 0.2, 2.5, x_axis=np.array([0, 1.0, 0]), y_axis=np.array([0, 0, 1.0]))
    t = np.linspace(0.03, 0.97, 12)  # avoids the knot at 0.5 (one-sided curvature there)
    h = 1e-6
    _, d1 = arc.derivatives(t)
    fd = (arc.points(t + h) - arc.points(t - h)) / (2 * h)
    np.testing.assert_allclose(d1, fd, rtol=1e-7, atol=1e-7)


def test_line_and_reversal():
    line = make_line(np.array([0.0, 1.0]), np.array([2.0, 3.0]))
    np.testing.assert_allclose(line.points(np.array([0.5])), [[1.0, 2.0]])
    rev = make_circle(np.zeros(2), 1.0).reversed()
    np.testing.assert_allclose(rev.points(np.array([0.0])), [[1.0, 0.0]], atol=1e-15)


@given(st.floats(0.01, 0.99), st.integers(1, 2))
def test_curve_knot_insertion_keeps_geometry(u, times):
    arc = make_arc(np.array([0.3, 0.1]), 1.7, 0.4, 4.0)
    assume(np.sum(arc.knots == u) + times <= arc.degree)  # Hypothesis draws another, never a silent pass
    refined = insert_knot_curve(arc, u, times)
    t = np.linspace(0, 1, 101)
    np.testing.assert_allclose(refined.points(t), arc.points(t), atol=1e-14)
    np.testing.assert_allclose(refined.derivatives(t)[1], arc.derivatives(t)[1], atol=1e-12)


def _revolved_test_surface() -> NurbsSurface:
    from propgeo_occ.solids.revolve import revolved_surface

    arc = make_arc(np.array([4.0, 0.0, 0.0]), 1.0, 0.0, 2 * math.pi)
    return revolved_surface(arc, np.zeros(3), np.array([0.0, 1.0, 0.0]), math.radians(300))


@given(st.floats(0.02, 0.98), st.sampled_from([0, 1]))
def test_surface_knot_insertion_keeps_geometry(u, direction):
    s = _revolved_test_surface()
    knots = s.knots_u if direction == 0 else s.knots_v
    assume(np.sum(knots == u) + 1 <= 2)
    r = insert_knot_surface(s, u, direction)
    uu, vv = np.meshgrid(np.linspace(0, 1, 9), np.linspace(0, 1, 7), indexing="ij")
    a = s.derivatives(uu.ravel(), vv.ravel())
    b = r.derivatives(uu.ravel(), vv.ravel())
    # insertion at a distance d from a knot divides by alphas of order d: round-off grows as eps/d
    near = max(float(np.min(np.abs(knots - u))), 1e-6)
    for x, y in zip(a, b):
        np.testing.assert_allclose(x, y, atol=1e-13 / near * np.abs(x).max())


def test_grid_and_scattered_surface_evaluation_agree():
    s = _revolved_test_surface()
    u, v = np.linspace(0, 1, 6), np.linspace(0, 1, 5)
    grid = s.grid_derivatives(u, v)
    uu, vv = np.meshgrid(u, v, indexing="ij")
    scat = s.derivatives(uu.ravel(), vv.ravel())
    for g, sc in zip(grid, scat):
        np.testing.assert_allclose(g.reshape(-1, 3), sc, atol=1e-13)
    # points on the torus: distance from the tube centre circle is 1
    p = scat[0]
    ring = np.hypot(p[:, 0], p[:, 2]) - 4.0
    np.testing.assert_allclose(np.hypot(ring, p[:, 1]), 1.0, rtol=1e-14)


def test_objects_are_immutable():
    c = make_line(np.zeros(2), np.ones(2))
    with pytest.raises(ValueError):
        c.ctrl[0, 0] = 5.0
    with pytest.raises(AttributeError):
        c.degree = 3


def test_bad_weights_raise():
    with pytest.raises(NurbsError):
        NurbsCurve(1, np.array([0, 0, 1, 1.0]), np.zeros((2, 2)), np.array([1.0, -1.0]))
