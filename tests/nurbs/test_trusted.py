"""The trusted constructors (data valid by construction: OCCT's B-splines, affine images of a
valid curve) still refuse what would make a wrong number: NaN, inf, inconsistent sizes; and the
reversed curve keeps the full checks where rounding would merge knots."""

import numpy as np
import pytest

from propgeo_occ.errors import NurbsError
from propgeo_occ.nurbs import NurbsCurve, NurbsSurface


def test_a_trusted_curve_is_the_validated_one():
    args = (2, [0, 0, 0, 0.5, 1, 1, 1], np.array([[0, 0], [1, 2], [2, 0], [3, 1.0]]), [1, 0.5, 2, 1])
    a, b = NurbsCurve(*args), NurbsCurve.trusted(*args)
    t = np.linspace(0, 1, 9)
    np.testing.assert_array_equal(a.points(t), b.points(t))
    assert not b.ctrl.flags.writeable and not b.knots.flags.writeable


@pytest.mark.parametrize("bad", ["nan_ctrl", "inf_weight", "nan_knot", "short_knots", "weights_count", "3d_ctrl"])
def test_a_trusted_curve_refuses_non_finite_or_inconsistent_data(bad):
    knots, ctrl, w = np.array([0, 0, 1, 1.0]), np.array([[0, 0], [1, 1.0]]), np.ones(2)
    if bad == "nan_ctrl":
        ctrl[1, 0] = np.nan
    elif bad == "inf_weight":
        w[0] = np.inf
    elif bad == "nan_knot":
        knots[2] = np.nan
    elif bad == "short_knots":
        knots = knots[:3]
    elif bad == "weights_count":
        w = np.ones(3)
    else:
        ctrl = np.zeros((2, 2, 2))
    with pytest.raises(NurbsError):
        NurbsCurve.trusted(1, knots, ctrl, w)


def test_a_trusted_surface_refuses_non_finite_or_inconsistent_data():
    k = [0, 0, 1, 1]
    net = np.zeros((2, 2, 3))
    NurbsSurface.trusted(1, 1, k, k, net.copy(), np.ones((2, 2)))
    with pytest.raises(NurbsError):
        NurbsSurface.trusted(1, 1, k, k, net.copy(), np.ones((2, 3)))
    net[0, 0, 0] = np.inf
    with pytest.raises(NurbsError):
        NurbsSurface.trusted(1, 1, k, k, net, np.ones((2, 2)))


def test_reversing_keeps_the_checks_where_rounding_merges_knots():
    # interior knots 1e-17 and 2e-17 on [0, 1]: reversed, both round to 1 and merge with the
    # end (multiplicity 4 > degree 1 + 1): the full checks refuse it instead of trusting it
    c = NurbsCurve(1, [0, 0, 1e-17, 2e-17, 1, 1], np.arange(8.0).reshape(4, 2), np.ones(4))
    with pytest.raises(NurbsError, match="multiplicity"):
        c.reversed()
    d = NurbsCurve(2, [0, 0, 0, 0.25, 0.5, 1, 1, 1], np.arange(10.0).reshape(5, 2), np.ones(5))  # nothing merges
    np.testing.assert_allclose(d.reversed().points(np.array([0.0, 0.3, 1.0])), d.points(np.array([1.0, 0.7, 0.0])), rtol=1e-14)


def test_a_trusted_curve_refuses_too_few_control_points_for_its_degree():
    # OCCT accepts a non-periodic B-spline of degree 3 with two poles (knots 0, 1 of
    # multiplicity 3); our span search cannot evaluate it
    with pytest.raises(NurbsError):
        NurbsCurve.trusted(3, [0, 0, 0, 1, 1, 1], np.zeros((2, 2)), np.ones(2))
    with pytest.raises(NurbsError):
        NurbsSurface.trusted(3, 1, [0, 0, 0, 1, 1, 1], [0, 0, 1, 1], np.zeros((2, 2, 3)), np.ones((2, 2)))
