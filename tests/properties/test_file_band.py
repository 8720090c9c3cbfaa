"""The file's precision as a band (``MassProperties.file_precision``), apart from the error
estimate: how far the volume can move over the solids the file's tolerances admit.

Constructed tolerance-dominated boxes (a vertex moved d off its three planes, a face overshooting
its neighbours by d, faces short of each other by d, a face lifted d off its neighbours) for d
from 1e-6 to 1e-1 of the size: OCCT's value (its default and adaptive rules, which integrate the
faces open) and ours are both inside our band, and the band is at most 10x the largest spread
over the admissible closures we can construct (the other ruling of the ribbons, and the faces
closed by the cone from each corner of the box: the open integral there). Exact geometry keeps a
band of round-off; a gap wider than the file allows is a named defect."""

import itertools
import math

import numpy as np
import pytest

pytest.importorskip("OCP")

from OCP.BRepGProp import BRepGProp  # noqa: E402
from OCP.GProp import GProp_GProps  # noqa: E402

import propgeo_occ as pg  # noqa: E402
from occ_builders import box_with_a_moved_vertex, leaky_box  # noqa: E402
from propgeo_occ.properties.mass import open_faces_volume  # noqa: E402

A, B, H = 40.0, 20.0, 10.0
SIZE = math.sqrt(A * A + B * B + H * H)
KINDS = {
    "moved vertex": lambda d: box_with_a_moved_vertex(d, A, B, H),
    "overshoot": lambda d: leaky_box(0.0, "scaled", A, B, H, eps=2 * d / B, tol=1.5 * d),
    "short": lambda d: leaky_box(0.0, "scaled", A, B, H, eps=-2 * d / B, tol=1.5 * d),
    "lifted": lambda d: leaky_box(d, "top", A, B, H),
}


def _occt(shape, eps=None) -> float:
    p = GProp_GProps()
    (BRepGProp.VolumeProperties_s(shape, p, eps) if eps else BRepGProp.VolumeProperties_s(shape, p))
    return p.Mass()


def _spread(solid, volume: float) -> float:
    """The largest |V − V_ours| over the closures we can construct: the ribbons ruled at
    closest points, and the gaps closed by the cone from each corner of the box."""
    alternatives = [pg.mass_properties(solid, ruling="closest").volume]
    box = solid.box()
    alternatives += [open_faces_volume(solid, corner)[0] for corner in itertools.product(*zip(box[0], box[1]))]
    return max(abs(v - volume) for v in alternatives)


@pytest.mark.parametrize("rel", [1e-6, 1e-4, 1e-2, 1e-1])
@pytest.mark.parametrize("kind", list(KINDS))
def test_occt_and_ours_are_inside_a_band_that_the_admissible_closures_fill(kind, rel):
    shape = KINDS[kind](rel * SIZE)
    (solid,) = pg.solids_of(shape)
    p = pg.mass_properties(solid)
    band, err = p.file_precision.volume, p.error.volume
    assert err <= 1e-12 * p.volume  # the computation is exact; the file is not
    for occt in (_occt(shape), _occt(shape, 1e-9)):
        assert abs(occt - p.volume) <= band + err, (occt, p.volume, band)
    spread = _spread(solid, p.volume)
    assert spread <= band <= 10 * spread, (band / p.volume, spread / p.volume)


def test_exact_geometry_has_a_band_of_round_off():
    section = pg.Section.from_json("examples/c_beam.json")
    p = pg.mass_properties(pg.extrude(section, 10.0))
    assert p.file_precision.volume <= 1e-13 * p.volume and p.file_precision.area <= 1e-13 * p.area


def test_a_file_whose_faces_meet_within_its_tolerance_has_a_band_below_1e_9(tmp_path):
    """Our own STEP twins (tolerances 1e-7 of their size and below, faces meeting to round-off)
    read back: the band is <= 1e-9 relative, so a 1e-6 change of the part still shows."""
    for name in ("c_beam", "wheel", "torus", "rounded_tube"):
        model = pg.load_step(f"reference/{name}_twin.step")
        for solid in model.solids():
            assert solid.precision <= 1e-7 * solid.size
            p = pg.mass_properties(solid)
            assert p.file_precision.volume <= 1e-9 * p.volume, (name, p.file_precision.volume / p.volume)


def test_a_gap_wider_than_the_file_allows_is_a_named_defect():
    """A face short of its neighbours by far more than its edges' tolerance: the gap is named
    with its faces, and its worth is in the band (not in the error)."""
    d = 1e-4 * SIZE
    (solid,) = pg.solids_of(leaky_box(0.0, "scaled", A, B, H, eps=-2 * d / B, tol=1e-7))
    p = pg.mass_properties(solid)
    (note,) = [n for n in p.notes if "wider than the file's tolerances allow" in n]
    assert "meet only within" in note and "where the file allows 2e-07" in note and "face" in note
    assert p.error.volume <= 1e-12 * p.volume and p.file_precision.volume >= _spread(solid, p.volume)


def test_a_defect_that_makes_the_volume_meaningless_leaves_area_only():
    d = 1e-1 * SIZE
    (solid,) = pg.solids_of(leaky_box(0.0, "scaled", A, B, H, eps=-2 * d / B, tol=1e-7))
    with pytest.raises(pg.NotClosedError, match="wider than its tolerances allow .* so it has area only"):
        pg.mass_properties(solid)


def test_the_band_moves_with_the_body_and_adds_up_over_bodies():
    shape = KINDS["lifted"](1e-3 * SIZE)
    (solid,) = pg.solids_of(shape)
    p = pg.mass_properties(solid)
    from propgeo_occ.properties.mass import combined, moved

    c, s = math.cos(0.7), math.sin(0.7)
    turned = moved(p, np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]), np.array([5.0, -2.0, 1.0]))
    assert turned.file_precision.volume == p.file_precision.volume
    both = combined([p, turned])
    assert both.file_precision.volume == pytest.approx(2 * p.file_precision.volume, rel=1e-15)
