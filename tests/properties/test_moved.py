"""moved(): a body's properties after a rigid motion, without integrating again (a repeated
instance of an assembly's part), against integrating the moved body."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from propgeo_occ import GeometryError, extrude, mass_properties
from propgeo_occ.properties.mass import moved, placement_between
from propgeo_occ.sections.shapes import channel_section


@pytest.fixture(scope="module")
def beam():
    return extrude(channel_section(d=10.0, b=4.0, t_f=1.0, t_w=0.6, r=0.5), 7.0)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_moved_properties_are_those_of_the_moved_body(beam, seed):
    R = Rotation.random(random_state=seed).as_matrix()
    t = np.random.default_rng(seed).uniform(-50, 50, 3)
    p = mass_properties(beam)
    got, want = moved(p, R, t), mass_properties(beam.transformed(R, t))
    assert got.volume == p.volume and got.area == p.area and np.array_equal(got.principal_moments, p.principal_moments)
    for name in ("centroid", "inertia", "inertia_origin"):
        np.testing.assert_allclose(getattr(got, name), getattr(want, name), rtol=0,
                                   atol=1e-12 * np.abs(getattr(want, name)).max(), err_msg=name)
    # the estimates cover what separates the two ways
    assert np.all(np.abs(got.centroid - want.centroid) <= got.error.centroid + want.error.centroid)
    assert np.all(np.abs(got.inertia - want.inertia) <= got.error.inertia + want.error.inertia)
    # the principal axes turn with the body: still the frame of the moved inertia
    d = got.principal_axes @ got.inertia @ got.principal_axes.T
    np.testing.assert_allclose(d, np.diag(got.principal_moments), rtol=0, atol=1e-12 * np.abs(got.inertia).max())
    assert np.linalg.det(got.principal_axes) == pytest.approx(1.0)


def test_moved_takes_only_rotations(beam):
    p = mass_properties(beam)
    with pytest.raises(GeometryError, match="rotation"):
        moved(p, np.diag([1.0, 1.0, -1.0]), np.zeros(3))  # a mirror
    with pytest.raises(GeometryError, match="rotation"):
        moved(p, 2 * np.eye(3), np.zeros(3))


def test_the_placement_between_two_placements():
    a, b = np.eye(4), np.eye(4)
    a[:3, :3], a[:3, 3] = Rotation.from_euler("xyz", [10, 20, 30], degrees=True).as_matrix(), [1.0, 2.0, 3.0]
    b[:3, :3], b[:3, 3] = Rotation.from_euler("zyx", [40, -5, 15], degrees=True).as_matrix(), [-4.0, 0.5, 9.0]
    m = placement_between(a, b)
    np.testing.assert_allclose(m @ a, b, atol=1e-14)
    np.testing.assert_allclose(placement_between(None, b), b, atol=1e-15)
    np.testing.assert_allclose(placement_between(a, None) @ a, np.eye(4), atol=1e-14)
