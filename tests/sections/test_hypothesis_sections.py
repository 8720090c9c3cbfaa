"""Generated sections through the CLI: valid ones agree with OCCT on the build123d twin, invalid
ones exit 2 with one line naming the problem."""

import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from propgeo_occ.cli import main
from propgeo_occ.sections.shapes import filleted_polygons


@st.composite
def star_sections(draw):
    """A star-shaped simple polygon about the origin with tangent fillets that fit."""
    n = draw(st.integers(3, 9))
    gaps = np.array(draw(st.lists(st.floats(0.3, 1.0), min_size=n, max_size=n)))
    ang = np.cumsum(gaps) / gaps.sum() * 2 * math.pi
    rad = np.array(draw(st.lists(st.floats(1.0, 3.0), min_size=n, max_size=n)))
    poly = np.column_stack([rad * np.cos(ang), rad * np.sin(ang)])
    prev, nxt = poly - np.roll(poly, 1, 0), np.roll(poly, -1, 0) - poly
    edge = np.minimum(np.linalg.norm(prev, axis=1), np.linalg.norm(nxt, axis=1))
    turn = np.abs(np.arctan2(prev[:, 0] * nxt[:, 1] - prev[:, 1] * nxt[:, 0], np.sum(prev * nxt, axis=1)))
    frac = np.array(draw(st.lists(st.sampled_from([0.0, 0.1, 0.25, 0.45]), min_size=n, max_size=n)))
    radii = np.where(turn > 1e-3, frac * edge / np.tan(np.maximum(turn, 1e-3) / 2), 0.0)
    return filleted_polygons([poly], [radii])


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(section=star_sections(), length=st.floats(0.5, 5.0))
def test_valid_sections_agree_with_occt(tmp_path, capsys, section, length):
    from propgeo_occ.occ.gprop import occ_mass_properties
    from propgeo_occ.occ.twin import build123d_solid

    p = tmp_path / "s.json"
    p.write_text(json.dumps(section.to_dict()))
    assert main(["extrude", str(p), "--length", repr(length), "--json"]) == 0
    ours = json.loads(capsys.readouterr().out)
    occ = occ_mass_properties(build123d_solid(section, ("extrude", length)))
    assert ours["volume"] == pytest.approx(occ.volume, rel=1e-11)
    assert ours["area"] == pytest.approx(occ.area, rel=1e-11)
    size = math.sqrt(occ.area)
    assert np.abs(np.array(ours["centroid"]) - occ.centroid).max() <= 1e-11 * size
    assert np.abs(np.array(ours["inertia"]) - occ.inertia).max() <= 1e-10 * np.abs(occ.inertia).max()


MUTATIONS = {
    "radius below half the chord": "half the chord",
    "segment removed": "open loop",
    "coordinate not finite": "not finite",
}


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(section=star_sections(), kind=st.sampled_from(list(MUTATIONS)), pick=st.integers(0, 1000))
def test_invalid_sections_exit_2_naming_the_problem(tmp_path, capsys, section, kind, pick):
    data = section.to_dict()
    segs, pts = data["segments"], data["points"]
    k = pick % len(segs)
    if kind == "radius below half the chord":
        i, j, _ = segs[k]
        chord = math.dist(pts[int(i) - 1], pts[int(j) - 1])
        segs[k][2] = 0.3 * chord
    elif kind == "segment removed":
        del segs[k]
    else:
        pts[pick % len(pts)][pick % 2] = float("nan")
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(data))  # NaN is written as NaN, which the JSON reader accepts
    assert main(["extrude", str(p), "--length", "2"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("propgeo: error:")
    assert MUTATIONS[kind] in err, err
