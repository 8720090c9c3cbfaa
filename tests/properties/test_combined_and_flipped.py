"""Results combined from parts carry every field (and estimates that cover a coarse rule's error
without swelling an exact one); a solid with inward faces reuses its integrals negated; the
volume that open faces give about a point."""

import dataclasses
import math

import numpy as np
import pytest

from propgeo_occ import GeometryError, Solid, extrude, mass_properties
from propgeo_occ.properties.mass import combined, flipped, moment_sums, open_faces_volume
from propgeo_occ.sections.shapes import circle, filleted_polygons, rectangle


def _box(x0, y0, z0, a, b, c):
    return extrude(filleted_polygons([rectangle(a, b, center=(x0 + a / 2, y0 + b / 2))]), c).transformed(np.eye(3), (0.0, 0.0, z0))


def _cylinder(cx, cy, r, h, z0=0.0):
    return extrude(circle(r, (cx, cy)), h).transformed(np.eye(3), (0.0, 0.0, z0))


@pytest.fixture(scope="module")
def boxes():
    return [mass_properties(_box(0.0, 0.0, 0.0, 1.0, 2.0, 3.0)), mass_properties(_box(3.0, -1.0, 2.0, 2.0, 1.0, 0.5))]


def test_combined_carries_every_field(boxes):
    a, b = boxes
    c = combined([a, b])
    assert c.area == math.fsum([a.area, b.area]) and c.mass == a.mass + b.mass and c.volume == a.volume + b.volume
    assert c.density == a.density and c.n_points == a.n_points + b.n_points
    assert c.notes == a.notes + b.notes and c.reoriented is (a.reoriented or b.reoriented)
    assert c.closing_area == a.closing_area + b.closing_area
    np.testing.assert_allclose(c.radii_of_gyration, np.sqrt(c.principal_moments / c.mass), rtol=1e-15)
    # the principal frame diagonalises the combined inertia, moments ascending
    d = c.principal_axes @ c.inertia @ c.principal_axes.T
    np.testing.assert_allclose(d, np.diag(c.principal_moments), rtol=0, atol=1e-13 * np.abs(c.inertia).max())
    assert np.all(np.diff(c.principal_moments) >= 0)
    # inertia about the origin: the parts' own sums
    np.testing.assert_allclose(c.inertia_origin, a.inertia_origin + b.inertia_origin, rtol=1e-14)
    with pytest.raises(GeometryError, match="^nothing to combine$"):
        combined([])


def test_combined_estimates_stay_at_round_off_for_exact_parts(boxes):
    """Boxes are integrated exactly: their combination's estimates stay at round-off (no
    constant, no shift term that does not vanish), and no estimate is below a part's."""
    c = combined(boxes)
    size = 10.0
    assert c.error.volume <= 1e-14 * c.volume and c.error.area <= 1e-14 * c.area
    assert np.all(c.error.centroid <= 1e-14 * size)
    assert np.all(c.error.inertia <= 1e-13 * np.abs(c.inertia).max())
    assert np.all(c.error.principal_moments <= 1e-13 * np.abs(c.inertia).max())
    for p in boxes:
        assert c.error.volume >= p.error.volume and np.all(c.error.inertia >= p.error.inertia)


def test_combined_estimates_cover_a_coarse_rule(boxes):
    """Curved parts on a fixed low rule (errors ~1e-4): the combined estimates cover the
    difference to the combination of the converged parts."""
    solids = [_cylinder(0.0, 0.0, 1.0, 2.0), _cylinder(4.0, 1.0, 0.5, 3.0, z0=1.0), _cylinder(-2.0, 3.0, 2.0, 0.5)]
    coarse = combined([mass_properties(s, gauss_points=3) for s in solids])
    fine = combined([mass_properties(s) for s in solids])
    assert abs(coarse.volume - fine.volume) <= coarse.error.volume
    assert abs(coarse.area - fine.area) <= coarse.error.area
    assert np.all(np.abs(coarse.centroid - fine.centroid) <= coarse.error.centroid)
    assert np.all(np.abs(coarse.inertia - fine.inertia) <= coarse.error.inertia)
    assert np.all(np.abs(coarse.principal_moments - fine.principal_moments) <= coarse.error.principal_moments)
    assert coarse.error.volume > 1e-9 * coarse.volume  # the coarse rule is really coarse


def test_a_flipped_solid_reuses_its_integrals_negated():
    """flipped() copies the moment sums negated instead of integrating again: they are what a
    fresh integration of the reversed faces gives, face by face and for the closing pieces."""
    solid = _cylinder(1.0, -0.5, 1.5, 2.0)
    moment_sums(solid)
    out = flipped(solid)
    assert all(f.reversed != g.reversed for f, g in zip(out.faces, solid.faces))
    cached, fresh = moment_sums(out), moment_sums(Solid(out.faces, "fresh"))
    scale = np.abs(fresh.value).max()
    np.testing.assert_allclose(cached.value, fresh.value, rtol=0, atol=1e-14 * scale)
    np.testing.assert_allclose(cached.per_face, fresh.per_face, rtol=0, atol=1e-14 * scale)
    np.testing.assert_allclose(cached.closing, fresh.closing, rtol=0, atol=1e-14 * scale)
    assert cached.value[1] < 0  # the volume row: the faces point in
    inward = mass_properties(Solid(out.faces, "inward"))
    outward = mass_properties(solid)
    assert inward.reoriented and not outward.reoriented
    assert inward.volume == pytest.approx(outward.volume, rel=1e-15)
    np.testing.assert_allclose(inward.inertia, outward.inertia, rtol=1e-14, atol=1e-14 * np.abs(outward.inertia).max())


@pytest.mark.parametrize("p", [(0.0, 0.0, 0.0), (0.3, -2.0, 5.0), (7.0, 1.0, -3.0)])
def test_the_volume_open_faces_give_about_a_point(p):
    """A closed unit box gives its volume about any point; without its top face the five faces
    give (1/3)∮(x − p)·n dA = (2 + p_z)/3, whichever way they point."""
    box = _box(0.0, 0.0, 0.0, 1.0, 1.0, 1.0)
    v, allowance = open_faces_volume(box, p)
    assert v == pytest.approx(1.0, rel=1e-14) and allowance == 0.0
    (top,) = [f for f in box.faces if f.name.startswith("top")]
    open_box = Solid(tuple(f for f in box.faces if f is not top), "open")
    v, _ = open_faces_volume(open_box, p)
    assert v == pytest.approx((2 + p[2]) / 3, rel=1e-14)
    inward = Solid(tuple(dataclasses.replace(f, reversed=not f.reversed) for f in open_box.faces), "inward")
    assert open_faces_volume(inward, p)[0] == pytest.approx((2 + p[2]) / 3, rel=1e-14)
