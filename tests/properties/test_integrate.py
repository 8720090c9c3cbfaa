"""pg.integrate beyond the polynomial moments: integrands that single out one coordinate,
constants, the radial rule's bounds, and an estimate that covers a coarse rule's error."""

import math

import numpy as np
import pytest

from propgeo_occ import GeometryError, integrate
from propgeo_occ.suite.cases import builtin_cases

CASES = {c.name: c for c in builtin_cases()}
R, H, CX, CY = 2.0, 5.0, 1.0, 0.5  # the suite's cylinder: radius 2 about (1, 0.5), z in [0, 5]
V = math.pi * R * R * H


@pytest.fixture(scope="module")
def cylinder():
    return CASES["cylinder"].solid()


@pytest.mark.parametrize("f, exact", [
    (lambda x, y, z: x, V * CX), (lambda x, y, z: y, V * CY), (lambda x, y, z: z, V * H / 2),
    (lambda x, y, z: x * y, V * CX * CY), (lambda x, y, z: y * y, V * (CY * CY + R * R / 4)),
    (lambda x, y, z: y * z, V * CY * H / 2),
], ids=["x", "y", "z", "xy", "y2", "yz"])
def test_each_coordinate_reaches_the_integrand_as_itself(cylinder, f, exact):
    r = integrate(cylinder, f)
    assert r.value == pytest.approx(exact, rel=1e-13)
    assert r.error <= 1e-11 * abs(exact)


def test_an_integrand_that_returns_a_constant_is_broadcast(cylinder):
    assert integrate(cylinder, lambda x, y, z: 2.5).value == pytest.approx(2.5 * V, rel=1e-13)
    assert integrate(cylinder, lambda x, y, z: np.float64(-1.0)).value == pytest.approx(-V, rel=1e-13)


def test_the_radial_rule_accepts_1_to_200_points_and_its_estimate_covers_the_error(cylinder):
    exact = math.pi * R * R * (1 - math.exp(-H))
    for n in (1, 2, 3, 8, 200):
        r = integrate(cylinder, lambda x, y, z: np.exp(-z), radial_points=n)
        assert abs(r.value - exact) <= r.error, n
        if n >= 8:  # the value is the finer rule's; the estimate the difference to the coarser one
            assert r.error < 1e-10 * exact, n
    coarse = integrate(cylinder, lambda x, y, z: np.exp(-z), radial_points=1)
    assert coarse.error > 1e-6 * exact  # one radial point is not exact: the estimate says so


@pytest.mark.parametrize("n", [0, 201, 2.0, "4", -3])
def test_a_radial_rule_out_of_range_is_refused_by_name(cylinder, n):
    with pytest.raises(GeometryError, match=r"radial_points must be an integer in 1\.\.200, got"):
        integrate(cylinder, lambda x, y, z: x, radial_points=n)


def test_bad_integrands_are_refused_with_a_reason(cylinder):
    with pytest.raises(GeometryError, match=r"^integrate needs a callable f\(x, y, z\)$"):
        integrate(cylinder, 3.0)
    with pytest.raises(GeometryError, match=r"^the integrand returned NaN or inf inside the solid's box$"):
        with np.errstate(invalid="ignore", divide="ignore"):
            integrate(cylinder, lambda x, y, z: np.log(z - 1.0))
