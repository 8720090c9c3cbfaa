"""Sections: parsing, loops, nesting, orientation, and every SectionError case."""

import json
import math

import numpy as np
import pytest

from propgeo_occ import Section, SectionError
from propgeo_occ.sections.shapes import annulus, circle, filleted_polygons, rectangle
from propgeo_occ.suite.cases import c_beam_section
from propgeo_occ.suite.closed_form import perimeter, section_moment

SQUARE = [[0, 0], [2, 0], [2, 2], [0, 2]]
SQUARE_SEGS = [[1, 2, 0], [2, 3, 0], [3, 4, 0], [4, 1, 0]]


def c_beam_dict():
    return c_beam_section().to_dict()


def test_c_beam_area_and_perimeter_match_the_paper_closed_form():
    # Closed form of the corrected table (P26 = (2.0, 1.7)), shared/NOTES.md; SolidWorks 102.5106 / 10.
    s = c_beam_section()
    assert len(s.loops) == 1 and not s.loops[0].is_hole
    assert s.loops[0].signed_area == pytest.approx(10.25106186954104, rel=1e-14)
    assert perimeter(s) == pytest.approx(41.11150383789755, rel=1e-14)


def test_paper_typo_p26_is_rejected_naming_segment_26():
    d = c_beam_dict()
    d["points"][25] = [2.7, 1.7]
    with pytest.raises(SectionError, match=r"segment 26 \(P26-P27\).*smaller than half the chord"):
        Section.from_dict(d)


def test_segments_may_run_either_way_and_orientation_is_normalised():
    # clockwise square with one segment given backwards
    cw = Section.from_table([[0, 0], [0, 2], [2, 2], [2, 0]], [[1, 2, 0], [3, 2, 0], [3, 4, 0], [4, 1, 0]])
    assert cw.loops[0].signed_area == pytest.approx(4.0)


def test_reversed_arc_segment_means_the_same_curve():
    a = Section.from_table([[1, 0], [-1, 0]], [[1, 2, 1.0], [2, 1, 1.0]])
    b = Section.from_table([[1, 0], [-1, 0]], [[1, 2, 1.0], [1, 2, -1.0]])  # second half given backwards
    assert a.loops[0].signed_area == pytest.approx(math.pi, rel=1e-15)
    assert b.loops[0].signed_area == pytest.approx(math.pi, rel=1e-15)


def test_holes_are_found_by_nesting_and_oriented_clockwise():
    s = annulus(2.0, 1.0)
    areas = sorted(l.signed_area for l in s.loops)
    assert areas == pytest.approx([-math.pi, 4 * math.pi], rel=1e-15)
    assert [l.is_hole for l in s.loops].count(True) == 1
    # an island inside a hole is material again
    island = filleted_polygons([rectangle(10, 10), rectangle(6, 6), rectangle(2, 2)])
    assert sorted(l.depth for l in island.loops) == [0, 1, 2]
    assert section_moment(island, 0, 0) == pytest.approx(100 - 36 + 4, rel=1e-15)


def test_half_circle_radius_equal_to_half_chord():
    s = circle(1.0)
    assert s.loops[0].signed_area == pytest.approx(math.pi, rel=1e-15)


@pytest.mark.parametrize("points,segments,pattern", [
    (SQUARE, [[1, 2, 0], [2, 3, 0], [3, 4, 0]], r"open loop: point P(1|4) ends only segment"),
    (SQUARE + [[5, 5]], SQUARE_SEGS, r"point P5 is used by no segment"),
    (SQUARE + [[3, 1]], SQUARE_SEGS + [[2, 5, 0], [5, 2, 0.0]], r"point P2 is used by 4 segments"),
    ([[0, 0], [0, 0], [2, 2], [0, 2]], SQUARE_SEGS, r"segment 1 \(P1-P2\) has zero length"),
    ([[0, 0], [2, np.nan], [2, 2], [0, 2]], SQUARE_SEGS, r"point P2 is not finite"),
    (SQUARE, [[1, 2, 0], [2, 3, 0], [3, 4, 0], [4, 9, 0]], r"segment 4: point number 9 is not one of P1..P4"),
    (SQUARE, [[1, 2, 0], [2, 3, 0], [3, 4, np.inf], [4, 1, 0]], r"segment 3: radius is not finite"),
    (SQUARE, [[1, 1, 0], [2, 3, 0], [3, 4, 0], [4, 1, 0]], r"segment 1 \(P1-P1\) starts and ends at the same point"),
    # bow tie: segments 1 and 3 cross
    ([[0, 0], [2, 0], [0, 2], [2, 2]], SQUARE_SEGS, r"self-intersection: segment 2 \(P2-P3\) and segment 4 \(P4-P1\) meet"),
    # an arc bulging through an opposite edge
    ([[0, 0], [2, 0], [2, 0.5], [0, 0.5]], [[1, 2, 0], [2, 3, 0], [3, 4, -1.0], [4, 1, 0]], r"self-intersection"),
])
def test_section_errors_name_the_problem(points, segments, pattern):
    with pytest.raises(SectionError, match=pattern):
        Section.from_table(points, segments)


def test_overlapping_loops_are_rejected():
    pts = SQUARE + [[1, 1], [3, 1], [3, 3], [1, 3]]
    segs = SQUARE_SEGS + [[5, 6, 0], [6, 7, 0], [7, 8, 0], [8, 5, 0]]
    with pytest.raises(SectionError, match=r"overlapping loops: segment \d+ \(P\d+-P\d+\) and segment \d+"):
        Section.from_table(pts, segs)


def test_identical_loops_are_rejected_as_overlap():
    pts = SQUARE + SQUARE
    segs = SQUARE_SEGS + [[5, 6, 0], [6, 7, 0], [7, 8, 0], [8, 5, 0]]
    with pytest.raises(SectionError, match=r"overlapping loops: .* overlap along a common piece"):
        Section.from_table(pts, segs)


def test_touching_loops_are_rejected():
    pts = SQUARE + [[2, 0.5], [3, 0.5], [3, 1.5], [2, 1.5]]
    segs = SQUARE_SEGS + [[5, 6, 0], [6, 7, 0], [7, 8, 0], [8, 5, 0]]
    with pytest.raises(SectionError, match="overlapping loops"):
        Section.from_table(pts, segs)


def test_concentric_arcs_overlapping_are_rejected():
    pts = [[1, 0], [-1, 0], [0, 1], [0, -1]]
    segs = [[1, 2, 1.0], [2, 1, 1.0], [3, 4, 1.0], [4, 3, 1.0]]
    with pytest.raises(SectionError, match="overlapping loops"):
        Section.from_table(pts, segs)


def test_json_file_errors(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(SectionError, match=r"bad.json: not valid JSON \(line 1"):
        Section.from_json(bad)
    with pytest.raises(SectionError, match="cannot read section file"):
        Section.from_json(tmp_path / "missing.json")
    nokeys = tmp_path / "nokeys.json"
    nokeys.write_text(json.dumps({"points": []}))
    with pytest.raises(SectionError, match='"points" and "segments"'):
        Section.from_json(nokeys)


def test_json_round_trip(tmp_path):
    p = tmp_path / "c.json"
    d = c_beam_dict()
    d["units"] = "mm"
    p.write_text(json.dumps(d))
    s = Section.from_json(p)
    assert s.units == "mm"
    assert s.loops[0].signed_area == pytest.approx(10.25106186954104, rel=1e-14)


def test_exact_extent_includes_arc_bulges():
    s = circle(2.0, center=(1.0, -1.0))
    np.testing.assert_allclose(s.bounding_box(), [[-1, -3], [3, 1]], atol=1e-15)
    lo, hi = s.extent(np.array([1.0, 1.0]) / math.sqrt(2))
    assert hi - lo == pytest.approx(4.0, rel=1e-15)
