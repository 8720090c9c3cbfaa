"""properties/bounds: the tight box of trimmed faces, where the trim decides it (discs on a
tilted cylinder: the corners of a cap's parameter square lie outside the solid), and the
even-odd point-in-face test over several loops."""

import dataclasses

import numpy as np
import pytest

from propgeo_occ import extrude
from propgeo_occ.properties.bounds import _inside, face_box, tight_box
from propgeo_occ.sections.shapes import annulus


def _tilted_cylinder_half_extent(r, h, axis):
    a = np.abs(np.asarray(axis, float) / np.linalg.norm(axis))
    return h / 2 * a + r * np.sqrt(1 - a * a)


@pytest.mark.parametrize("angles", [(30, 0, 0), (20, 35, 0), (0, 0, 0)], ids=["tilt-x", "tilt-xy", "upright"])
def test_the_tight_box_of_a_tilted_cylinder_is_bounded_by_its_disc_caps(angles):
    from build123d import Cylinder, GeomType, Rot

    from propgeo_occ import solids_of

    r, h = 3.0, 10.0
    shape = Rot(*angles) * Cylinder(r, h)
    (solid,) = solids_of(shape)
    assert any(f.loops for f in solid.faces)  # the caps are trimmed: discs in their planes
    axis = np.asarray(tuple(shape.faces().filter_by(GeomType.PLANE)[0].normal_at()))
    want = _tilted_cylinder_half_extent(r, h, axis)
    centre = np.asarray(tuple(shape.center()))
    np.testing.assert_allclose(tight_box(solid), [centre - want, centre + want], rtol=0, atol=1e-9)


def _ring_face():
    """The top face of an extruded ring (outer radius 5, hole radius 2, about (1, -1)): a plane
    with two trimming loops."""
    solid = extrude(annulus(5.0, 2.0, center=(1.0, -1.0)), 4.0)
    (top,) = [f for f in solid.faces if len(f.loops) == 2 and f.evaluate(np.array([0.5]), np.array([0.5]))[0][0, 2] > 3]
    return top


def test_points_are_inside_a_face_by_the_even_odd_rule_over_its_loops():
    face = _ring_face()
    polys = [np.concatenate([c.points(np.linspace(*c.domain, 64)) for c in loop]) for loop in face.loops]
    centre = polys[0].mean(0)
    radii = sorted(float(np.linalg.norm(p - centre, axis=1).mean()) for p in polys)  # (hole, outer) in (u, v)
    ang = np.linspace(0, 2 * np.pi, 7, endpoint=False)
    ring = np.array([0.4, 0.6, 0.9])
    around = lambda rho: centre + rho[:, None, None] * np.stack([np.cos(ang), np.sin(ang)], -1)[None]  # noqa: E731
    r_in, r_out = radii
    hole = around(np.array([0.1, 0.5, 0.9]) * r_in).reshape(-1, 2)
    body = around(r_in + ring * (r_out - r_in)).reshape(-1, 2)
    outside = around(np.array([1.1, 1.5, 3.0]) * r_out).reshape(-1, 2)
    assert not _inside(face, hole).any()
    assert _inside(face, body).all()
    assert not _inside(face, outside).any()
    # the two loops in either order give the same region
    swapped = dataclasses.replace(face, loops=face.loops[::-1])
    pts = np.concatenate([hole, body, outside])
    np.testing.assert_array_equal(_inside(swapped, pts), _inside(face, pts))


def test_the_box_of_a_ring_face_is_its_outer_circle():
    box = face_box(_ring_face())
    np.testing.assert_allclose(box[:, :2], [[1 - 5, -1 - 5], [1 + 5, -1 + 5]], rtol=0, atol=1e-12)
    np.testing.assert_allclose(box[:, 2], [4.0, 4.0], rtol=0, atol=1e-12)
