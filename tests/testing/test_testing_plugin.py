"""propgeo_occ.testing: the assertion helpers and the pytest snapshot plugin, run under pytester
on test files written as a user would write them."""

import json

import pytest

pytest_plugins = ["pytester"]

USER_TEST = '''
import os
from build123d import Box, fillet

RADIUS = float(os.environ.get("FILLET_RADIUS", "2.0"))


def bracket():
    return fillet(Box(20, 10, 5).edges().group_by()[-1], RADIUS)


def test_bracket(propgeo_snapshot):
    propgeo_snapshot.check(bracket())
'''


def test_snapshot_stores_then_catches_a_1e_6_fillet_change(pytester, monkeypatch):
    pytester.makepyfile(test_part=USER_TEST)
    first = pytester.runpytest_subprocess("-p", "no:cacheprovider")
    first.assert_outcomes(passed=1)
    (snap,) = (pytester.path / "__propgeo_snapshots__" / "test_part").glob("*.json")
    assert f"propgeo: snapshot created: {snap}" in first.stdout.str()  # never made in silence
    record = json.loads(snap.read_text())
    assert record["propgeo"] and record["occt"].startswith("7.") and record["values"]["volume"] > 0
    assert set(record["values"]["inertia"]) == {a + b for a in "xyz" for b in "xyz"}
    assert snap.read_text().count("\n") > 30  # one named number per line: readable in review
    same = pytester.runpytest_subprocess("-p", "no:cacheprovider")
    same.assert_outcomes(passed=1)  # unchanged: passes, and writes nothing
    assert "propgeo: snapshot" not in same.stdout.str()
    monkeypatch.setenv("FILLET_RADIUS", repr(2.0 + 1e-6))
    moved = pytester.runpytest_subprocess("-p", "no:cacheprovider")
    moved.assert_outcomes(failed=1)
    out = moved.stdout.str()
    assert "volume" in out and "moved" in out and "OCCT default off by" in out and "--propgeo-update" in out
    # one clean table: full numbers, relative difference and what was allowed; no plugin source
    assert "relative" in out and "allowed" in out and "centroid.x" in out and "inertia.zz" in out
    assert "def check(" not in out and "plugin.py" not in out
    table = [l for l in out.splitlines() if l.startswith("E ") and "<- moved" in l]
    assert table and all(len(c.strip()) >= 17 for c in table[0].split("|")[1:3])  # 17 digits, not cut
    updated = pytester.runpytest_subprocess("-p", "no:cacheprovider", "--propgeo-update")
    updated.assert_outcomes(passed=1)
    assert f"propgeo: snapshot updated: {snap}" in updated.stdout.str()
    pytester.runpytest_subprocess("-p", "no:cacheprovider").assert_outcomes(passed=1)


def test_assert_mass_properties_passes_and_fails_with_a_table():
    import math

    from build123d import Box, Cylinder

    from propgeo_occ.testing import PropertiesMismatch, assert_mass_properties, assert_same_properties

    assert_mass_properties(Box(10, 20, 30), volume=6000, area=2200, centroid=(0, 0, 0), rtol=1e-14)
    with pytest.raises(PropertiesMismatch) as info:
        assert_mass_properties(Cylinder(2, 10), volume=40 * math.pi * (1 + 1e-9), area=2 * math.pi * 2 * 12, rtol=1e-12)
    text = str(info.value)
    assert "volume" in text and "expected" in text and "estimate" in text and "OCCT default off by" in text
    assert [r.name for r in info.value.rows if not r.ok] == ["volume"]  # the area was right
    assert_same_properties(Cylinder(2, 10), Cylinder(2, 10))
    with pytest.raises(PropertiesMismatch, match="volume"):
        assert_same_properties(Cylinder(2, 10), Cylinder(2 + 1e-6, 10))


def test_shapes_straight_in():
    import math

    import cadquery as cq
    from build123d import Box, Circle, Compound, Cylinder, Pos, Rectangle

    import propgeo_occ as pg

    assert pg.mass_properties(Pos(5, 0, 0) * Cylinder(2, 10)).volume == pytest.approx(40 * math.pi, rel=1e-14)
    two = Compound(children=[Box(1, 1, 1), Pos(10, 0, 0) * Box(1, 1, 1)])
    assert len(pg.solids_of(two)) == 2 and pg.mass_properties(two).centroid[0] == pytest.approx(5.0, rel=1e-14)
    assert pg.section_properties(Rectangle(10, 4) - Circle(1)).area == pytest.approx(40 - math.pi, rel=1e-14)
    wp = cq.Workplane().box(1, 2, 3).faces(">Z").hole(0.5)
    assert pg.mass_properties(wp).volume == pytest.approx(6 - math.pi * 0.0625 * 3, rel=1e-14)
    assy = cq.Assembly().add(cq.Workplane().box(1, 1, 1), loc=cq.Location((10, 0, 0)), name="cube")
    assy = assy.add(cq.Workplane().sphere(1), name="ball")
    mp = pg.mass_properties(assy)  # placements honoured
    assert mp.volume == pytest.approx(1 + 4 / 3 * math.pi, rel=1e-13)
    assert mp.centroid[0] == pytest.approx(10 / (1 + 4 / 3 * math.pi), rel=1e-13)
    assert pg.mass_properties(Box(1, 2, 3).wrapped).volume == pytest.approx(6, rel=1e-15)  # an OCP TopoDS_Shape
    assert pg.integrate(Box(10, 20, 30), lambda x, y, z: x * x).value == pytest.approx(50000, rel=1e-13)
    with pytest.raises(pg.PropgeoError, match="is a path, not a shape .*pg.load_step"):
        pg.mass_properties("box.step")


def test_per_quantity_tolerances_and_a_choice_of_quantities(pytester, monkeypatch):
    """``quantities=`` snapshots only those; a per-quantity ``rtol`` lets a loose one pass while
    a tight one still catches the change."""
    pytester.makepyfile(test_q='''
import os
from build123d import Box

W = float(os.environ.get("W", "20"))


def test_vol(propgeo_snapshot):
    propgeo_snapshot.check(Box(W, 10, 5), quantities=("volume", "area"), rtol={"volume": 1e-3, "area": 1e-3})


def test_tight(propgeo_snapshot):
    propgeo_snapshot.check(Box(W, 10, 5), rtol={"volume": 1e-3, "centroid": 1e-3})
''')
    pytester.runpytest_subprocess("-p", "no:cacheprovider").assert_outcomes(passed=2)
    (snap,) = [p for p in (pytester.path / "__propgeo_snapshots__" / "test_q").glob("*.json") if "vol" in p.name]
    assert set(json.loads(snap.read_text())["values"]) == {"volume", "area"}
    monkeypatch.setenv("W", "20.00001")
    res = pytester.runpytest_subprocess("-p", "no:cacheprovider")
    res.assert_outcomes(passed=1, failed=1)  # volume within 1e-3; inertia (default 1e-9) moved
    out = res.stdout.str()
    assert "test_tight" in out and "inertia" in out and "<- moved" in out


def test_a_centroid_at_round_off_about_zero_shows_no_relative_difference():
    """A centred box: centroid x and y are zero to round-off. A change in z shows its relative
    difference (to the part's length), x and y none (a ratio of round-offs means nothing)."""
    from build123d import Box

    from propgeo_occ.testing import PropertiesMismatch, assert_mass_properties

    with pytest.raises(PropertiesMismatch) as info:
        assert_mass_properties(Box(2, 2, 2), centroid=(1e-17, -1e-17, 1e-6))
    lines = {l.split("|")[0].strip(): [c.strip() for c in l.split("|")] for l in str(info.value).splitlines() if "|" in l}
    assert lines["centroid.x"][4] == "— (≈ 0)" and lines["centroid.y"][4] == "— (≈ 0)"
    assert float(lines["centroid.z"][4]) == pytest.approx(1e-6 / 2, rel=1e-6)  # against the cube root of 8


def test_mass_with_a_density_is_asserted_and_snapshotted(pytester):
    """A density makes mass a checked quantity: asserted directly, and stored by the snapshot."""
    from build123d import Box

    from propgeo_occ.testing import PropertiesMismatch, assert_mass_properties

    assert_mass_properties(Box(10, 10, 10), mass=7.85e-3 * 1000, density=7.85e-3, rtol=1e-13)
    with pytest.raises(PropertiesMismatch, match="mass"):
        assert_mass_properties(Box(10, 10, 10), mass=7.86, density=7.85e-3)
    pytester.makepyfile(test_heavy="""
from build123d import Box

def test_heavy(propgeo_snapshot):
    propgeo_snapshot.check(Box(10, 10, 10), density=7.85e-3)
""")
    pytester.runpytest_subprocess("-p", "no:cacheprovider").assert_outcomes(passed=1)
    (snap,) = (pytester.path / "__propgeo_snapshots__" / "test_heavy").glob("*.json")
    record = json.loads(snap.read_text())
    assert record["values"]["mass"] == pytest.approx(7.85, rel=1e-13) and record["density"] == 7.85e-3
