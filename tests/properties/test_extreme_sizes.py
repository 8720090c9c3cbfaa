"""Solids and faces far from unit size: integrated at unit size and scaled back exactly (powers
of two), or refused by name when float64 cannot hold a result."""

import numpy as np
import pytest

from propgeo_occ import GeometryError, extrude, mass_properties, surface_properties
from propgeo_occ.sections.shapes import filleted_polygons, rectangle


def _box(k: int):
    """The box [0, 1] × [0, 2] × [0, 3] scaled by 2^k."""
    box = extrude(filleted_polygons([rectangle(1.0, 2.0, center=(0.5, 1.0))]), 3.0)
    return box.transformed(np.ldexp(np.eye(3), k))


@pytest.mark.parametrize("k", [-150, -60, 60, 150])
def test_far_from_unit_size_the_results_are_the_unit_results_scaled_exactly(k):
    one, big = mass_properties(_box(0)), mass_properties(_box(k))
    assert big.volume == np.ldexp(one.volume, 3 * k) and big.area == np.ldexp(one.area, 2 * k)
    np.testing.assert_array_equal(big.centroid, np.ldexp(one.centroid, k))
    np.testing.assert_array_equal(big.inertia, np.ldexp(one.inertia, 5 * k))
    np.testing.assert_array_equal(big.inertia_origin, np.ldexp(one.inertia_origin, 5 * k))
    assert big.error.volume == np.ldexp(one.error.volume, 3 * k)
    s1, sk = surface_properties(_box(0)), surface_properties(_box(k))
    assert sk.area == np.ldexp(s1.area, 2 * k) and sk.area_error == np.ldexp(s1.area_error, 2 * k)
    np.testing.assert_array_equal(sk.centroid, np.ldexp(s1.centroid, k))
    np.testing.assert_array_equal(sk.centroid_error, np.ldexp(s1.centroid_error, k))
    s_faces = surface_properties(_box(k).faces)  # a tuple of faces as well as a solid
    assert s_faces.area == sk.area


@pytest.mark.parametrize("k, what", [(400, r"too large for float64: its volume overflows; give it in larger units"),
                                     (-400, r"too small for float64: its volume \(0\) underflows; give it in smaller units"),
                                     (300, r"too large for float64: its inertia overflows"),
                                     (-300, r"too small for float64: its inertia \(0\) underflows")])
def test_a_solid_whose_properties_float64_cannot_hold_is_refused_by_name(k, what):
    with pytest.raises(GeometryError, match=what):
        mass_properties(_box(k))


@pytest.mark.parametrize("k, what", [(520, r"\) are too large for float64: their area overflows$"),
                                     (-520, r"\) are too small for float64: their area \(.*\) underflows$")])
def test_faces_whose_area_float64_cannot_hold_are_refused_by_name(k, what):
    with pytest.raises(GeometryError, match=r"^the faces \(size .*" + what):
        surface_properties(_box(k))
