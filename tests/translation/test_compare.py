"""propgeo compare: pairs whose true difference is known (moved, scaled, a fillet removed,
faces converted to B-splines, an assembly missing an instance), a file against itself, the
corpus's three writers of as1, bad input, and folders through the batch machinery."""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from propgeo_occ.cli import main
from propgeo_occ.translation.pairs import PairVerdict, compare
from propgeo_occ.settings import CompareSettings

FAST = CompareSettings(budget=30)


@pytest.fixture(scope="module")
def parts(tmp_path_factory):
    """A filleted box and its variants, written as STEP by build123d."""
    from build123d import Box, Compound, Pos, Shape, export_step, fillet, scale
    from OCP.BRepBuilderAPI import BRepBuilderAPI_NurbsConvert

    d = tmp_path_factory.mktemp("parts")
    full = fillet(Box(10, 20, 30).edges(), 2)
    out = {"a": full, "moved": Pos(1e-3, 0, 0) * full, "scaled": scale(full, 1 + 1e-6),
           "less": fillet(Box(10, 20, 30).edges()[1:], 2),
           "nurbs": Shape(BRepBuilderAPI_NurbsConvert(full.wrapped, True).Shape()),
           "three": Compound(children=[Pos(40 * k, 0, 0) * full for k in range(3)]),
           "two": Compound(children=[Pos(40 * k, 0, 0) * full for k in (0, 2)])}
    paths = {}
    for name, shape in out.items():
        paths[name] = d / f"{name}.step"
        export_step(shape, str(paths[name]))
    return paths


def _diff(pair, q):
    return next(d for d in pair.differences if d.quantity == q)


def test_a_file_against_itself_is_an_exact_match(parts):
    c = compare(parts["a"], parts["a"], FAST)
    (p,) = c.pairs
    assert c.verdict is PairVerdict.EQUAL and not c.unmatched and c.matched_by == "name"
    assert all(d.relative == 0.0 for d in p.differences)
    assert p.hausdorff == 0.0 and p.deviation_ab.rms == 0.0 and p.deviation_ba.rms == 0.0
    assert p.faces.types_a == p.faces.types_b and not (p.faces.changed or p.faces.missing_in_b or p.faces.missing_in_a)
    import propgeo_occ as pg

    model = pg.load_step(parts["a"])  # a StepModel works as well as a path
    assert pg.compare(model, parts["a"], FAST).verdict is PairVerdict.EQUAL
    with pytest.raises(pg.PropgeoError, match="paths or StepModels"):
        pg.compare(42, parts["a"])


def test_moved_by_1e_3(parts):
    (p,) = compare(parts["a"], parts["moved"], FAST).pairs
    assert p.hausdorff == pytest.approx(1e-3, rel=1e-9)  # the faces across x moved by exactly that
    assert p.hausdorff <= 1e-3 + 1e-13  # and never more (but by the round-off of coordinates ~30)
    assert _diff(p, "volume").relative < 1e-13 and _diff(p, "area").relative < 1e-13
    size = math.dist((0, 0, 0), (10, 20, 30))
    assert _diff(p, "centroid").relative * size == pytest.approx(1e-3, rel=1e-3)
    assert p.verdict is PairVerdict.DIFFERS
    # RMS as a surface integral: only the two x faces (and part of the blends) are off by 1e-3
    assert 0 < p.deviation_ab.rms < 1e-3


def test_scaled_by_1_plus_1e_6(parts):
    (p,) = compare(parts["a"], parts["scaled"], FAST).pairs
    assert _diff(p, "volume").relative == pytest.approx(3e-6, rel=1e-3)
    assert _diff(p, "area").relative == pytest.approx(2e-6, rel=1e-3)
    far = math.dist((0, 0, 0), (5, 10, 15))  # the box is centred on the origin: its corners move most
    assert 0.5e-6 * far < p.hausdorff <= 1e-6 * far * (1 + 1e-6)
    assert p.verdict is PairVerdict.DIFFERS
    loose = compare(parts["a"], parts["scaled"], CompareSettings(properties=1e-5, deviation=1e-5, budget=30)).pairs[0]
    assert loose.verdict is PairVerdict.WITHIN


def test_one_fillet_removed(parts):
    (p,) = compare(parts["a"], parts["less"], FAST).pairs
    r, length = 2.0, 10 - 2 * 2.0  # the removed fillet's radius and straight length (plus its corners)
    dv = _diff(p, "volume").relative * p.props_a.volume
    assert dv > (1 - math.pi / 4) * r * r * length  # at least the straight part of the fillet
    true = r * (math.sqrt(2) - 1)  # the sharp edge's distance to the round
    assert true - (1e-9 + 1e-6 * true) <= p.hausdorff <= true + 1e-13
    assert len(p.faces.missing_in_b) >= 1  # the fillet face has no counterpart
    assert p.faces.types_a["cylinder"] == p.faces.types_b["cylinder"] + 1
    assert p.verdict is PairVerdict.DIFFERS


def test_faces_converted_to_bsplines(parts):
    (p,) = compare(parts["a"], parts["nurbs"], FAST).pairs
    assert p.verdict is not PairVerdict.DIFFERS
    assert p.hausdorff < 1e-10 and max(d.relative for d in p.differences) < 1e-12
    assert len(p.faces.changed) == 26 and {t for _, t, _, _ in p.faces.changed} >= {"plane", "cylinder"}
    assert p.faces.types_b == {"bspline": 26}


def test_assembly_with_an_instance_missing(parts):
    c = compare(parts["three"], parts["two"], FAST)
    assert len(c.pairs) == 2 and all(p.verdict is PairVerdict.EQUAL for p in c.pairs)
    (gone,) = c.unmatched
    assert gone.side == "A" and c.verdict is PairVerdict.DIFFERS
    # the one missing is the middle instance (x = 40): matched by placement, not by order
    kept = sorted(round(float(p.props_a.centroid[0])) for p in c.pairs)
    assert kept == [0, 80]


def test_cli_text_json_report_and_exit_codes(parts, tmp_path, capsys):
    assert main(["compare", str(parts["a"]), str(parts["nurbs"]), "--json", "--report", str(tmp_path / "r")]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["pairs"][0]["faces"]["changed"] and data["verdict"] != "differs"
    for name in ("compare.html", "compare.json", "compare.txt"):
        assert (tmp_path / "r" / name).stat().st_size > 0
    page = (tmp_path / "r" / "compare.html").read_text()
    assert page.count("class='where'") == 1  # where: both parts, three views
    assert main(["compare", str(parts["a"]), str(parts["moved"]), "--report", str(tmp_path / "m")]) == 1
    out = capsys.readouterr().out
    assert "deviation: max 0.001 mm" in out and "differs" in out
    # the reasons: the same words in the text, the JSON and the page
    data = json.loads((tmp_path / "m" / "compare.json").read_text())
    reasons = data["pairs"][0]["reasons"]
    assert reasons and {r["what"] for r in reasons} >= {"deviation"} and all(r["verdict"] == "differs" for r in reasons)
    text, page = (tmp_path / "m" / "compare.txt").read_text(), (tmp_path / "m" / "compare.html").read_text()
    import html as _html

    for r in reasons:
        assert f"why: {r['text']}" in text and _html.escape(r["text"]) in page and r["value"] > r["limit"]


@pytest.mark.parametrize("args, names", [
    (["missing.step", "other.step"], "missing.step"),
    (["{a}", "{garbage}"], "garbage.step"),
    (["{a}"], "two STEP files"),
    (["{a}", "{a}", "--tolerance", "nan"], "--tolerance"),
])
def test_bad_input_is_one_line_exit_2(parts, tmp_path, args, names):
    garbage = tmp_path / "garbage.step"
    garbage.write_text("not a step file\n")
    argv = [x.format(a=parts["a"], garbage=garbage) for x in args]
    r = subprocess.run([sys.executable, "-m", "propgeo_occ.cli", "compare", *argv], capture_output=True, text=True,
                       timeout=120, cwd=tmp_path)
    err = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(err) == 1 and "error" in err[0] and names in err[0], r.stderr


def test_folders_pair_by_relative_path_through_the_batch(parts, tmp_path, capsys):
    da, db = tmp_path / "A", tmp_path / "B"
    for d, names in ((da, ("a", "less")), (db, ("nurbs", "less", "moved"))):
        (d / "sub").mkdir(parents=True)
    (da / "part.step").write_bytes(parts["a"].read_bytes())
    (db / "part.step").write_bytes(parts["nurbs"].read_bytes())
    (da / "sub" / "x.stp").write_bytes(parts["a"].read_bytes())
    (db / "sub" / "X.STP").write_bytes(parts["less"].read_bytes())
    (db / "only_b.step").write_bytes(parts["moved"].read_bytes())
    rep = tmp_path / "rep"
    argv = ["compare", str(da), str(db), "--report", str(rep), "--json", "--quiet", "--workers", "2", "--budget", "30"]
    assert main(argv) == 1  # one pair differs, one file has no partner
    out = json.loads(capsys.readouterr().out)
    assert out["pairs"] == 2 and out["computed"] == 2 and out["verdicts"] == {"pass": 1, "differs": 1}
    assert [Path(u).name for u in out["unpaired"]] == ["only_b.step"]
    data = json.loads((rep / "compare.json").read_text())
    assert {Path(p["pair"].split(" ↔ ")[0]).name: p["verdict"] for p in data["pairs"]} == {"part.step": "pass", "x.stp": "differs"}
    assert main(argv) == 1
    again = json.loads(capsys.readouterr().out)
    assert again["computed"] == 0 and again["reused"] == 2  # from the store
    manifest = tmp_path / "pairs.csv"
    manifest.write_text(f"a,b\n{da / 'part.step'},B/part.step\n")
    assert main(["compare", "--manifest", str(manifest), "x", "--report", str(tmp_path / "rep2"), "--json", "--quiet"]) == 0
    assert json.loads(capsys.readouterr().out)["verdicts"] == {"pass": 1}


def test_as1_oc_and_tu_every_body_matched_and_equal(corpus):
    c = compare(corpus / "as1-oc-214.stp", corpus / "as1-tu-203.stp", CompareSettings(budget=20))
    assert len(c.pairs) == 18 and not c.unmatched and c.scale == 1.0 and not c.notes
    for p in c.pairs:
        assert p.a.split("/")[-1].split()[0] == p.b.split("/")[-1].split()[0]  # nut ↔ nut, rod ↔ rod, ...
        assert max(d.relative for d in p.differences) < 1e-6
        assert p.hausdorff < 1e-4 and p.verdict is not PairVerdict.DIFFERS


def test_as1_pe_matched_through_its_unit_and_placement(corpus):
    """as1_pe_203 declares inches but writes millimetres, and places the assembly elsewhere:
    both are found and reported; the bodies that kept their shape then agree as with tu."""
    c = compare(corpus / "as1-oc-214.stp", corpus / "as1_pe_203.stp", CompareSettings(budget=20))
    assert len(c.pairs) == 18 and not c.unmatched and c.scale == 25.4
    assert any("placed differently" in n for n in c.notes) and any("scaled by 25.4" in n for n in c.notes)
    kinds = {}
    for p in c.pairs:
        kinds.setdefault(p.a.split("/")[-1].split()[0], []).append(p)
    assert sorted(kinds) == ["bolt", "l-bracket", "nut", "plate", "rod"]
    for name in ("rod", "plate", "l-bracket"):
        for p in kinds[name]:
            assert max(d.relative for d in p.differences) < 1e-6 and p.hausdorff < 1e-4
    for p in kinds["bolt"]:  # pe's bolt is another bolt
        assert _diff(p, "volume").relative > 0.05 and p.verdict is PairVerdict.DIFFERS
    for p in kinds["nut"]:  # the same nut, placed otherwise in its assembly
        assert _diff(p, "volume").relative < 1e-6 and _diff(p, "inertia").relative > 0.1


def test_split_faces_counted_by_type(tmp_path):
    """A box against the same box fused from two halves (OCCT keeps the four side faces split):
    four faces of A are split in B, and the other way round four faces of B merge two of A's."""
    from build123d import Box, Pos, Shape, export_step
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Fuse

    fuse = BRepAlgoAPI_Fuse((Pos(-2.5, 0, 0) * Box(5, 10, 10)).wrapped, (Pos(2.5, 0, 0) * Box(5, 10, 10)).wrapped)
    fuse.Build()
    whole, halves = tmp_path / "whole.step", tmp_path / "halves.step"
    export_step(Box(10, 10, 10), str(whole))
    export_step(Shape(fuse.Shape()), str(halves))
    (p,) = compare(whole, halves, FAST).pairs
    assert p.verdict is PairVerdict.EQUAL and p.hausdorff < 1e-12
    assert p.faces.types_a == {"plane": 6} and p.faces.types_b == {"plane": 10}
    assert len(p.faces.split) == 4 and all(len(js) == 2 for _, js in p.faces.split) and not p.faces.merged
    (q,) = compare(halves, whole, FAST).pairs
    assert len(q.faces.merged) == 4 and not q.faces.split


# --- constructed pairs whose true deviation is known; every worst point checked by OCCT --------


@pytest.fixture(scope="module")
def constructed(tmp_path_factory):
    """A box; the box with its top face moved up by δ; the box with its four sides split in two
    (two boxes fused, nothing unified); a box with a hole and its B-spline conversion."""
    from build123d import Box, Cylinder, Pos, Shape, export_step
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Fuse
    from OCP.BRepBuilderAPI import BRepBuilderAPI_NurbsConvert

    d = tmp_path_factory.mktemp("constructed")
    box = Box(10, 20, 30)
    lower, upper = Pos(0, 0, -7.5) * Box(10, 20, 15), Pos(0, 0, 7.5) * Box(10, 20, 15)
    fuse = BRepAlgoAPI_Fuse(lower.wrapped, upper.wrapped)
    holed = Box(10, 20, 30) - Cylinder(3, 30)
    shapes = {"box": box, "moved_top": Pos(0, 0, DELTA / 2) * Box(10, 20, 30 + DELTA),
              "split": Shape(fuse.Shape()), "holed": holed,
              "holed_nurbs": Shape(BRepBuilderAPI_NurbsConvert(holed.wrapped, True).Shape())}
    out = {}
    for name, shape in shapes.items():
        out[name] = d / f"{name}.step"
        export_step(shape, str(out[name]))
    return out


DELTA = 1e-3


def _check_worst_points_with_occt(path_a, path_b, pair):
    """Every reported worst point (five per direction) against OCCT's BRepExtrema: ours is a
    distance actually reached (never above OCCT's beyond its own precision) and close to it."""
    from propgeo_occ.occ.distance import ExactDistance
    from propgeo_occ.occ.load import load_step

    shape = {s: next(b.shape for b in load_step(p).bodies if b.has_volume) for s, p in (("A", path_a), ("B", path_b))}
    for dv, other in ((pair.deviation_ab, "B"), (pair.deviation_ba, "A")):
        worst = [w for w in dv.worst(5) if np.all(np.isfinite(w.where))]
        occt = ExactDistance(shape[other], np.eye(3), np.zeros(3), 1.0)(np.array([w.where for w in worst]))
        for w, o in zip(worst, occt):
            assert w.max <= o + 1e-9 + 1e-6 * o, (w, o)  # never overstated
            assert w.max >= o - 1e-7, (w, o)  # BRepExtrema's own precision


def test_a_face_moved_by_delta(constructed):
    (p,) = compare(constructed["box"], constructed["moved_top"], FAST).pairs
    assert DELTA - (1e-9 + 1e-6 * DELTA) <= p.hausdorff <= DELTA + 1e-13
    assert p.verdict is PairVerdict.DIFFERS and p.reasons[0].what in ("deviation", "volume", "area", "centroid", "inertia")
    _check_worst_points_with_occt(constructed["box"], constructed["moved_top"], p)


def test_split_and_merged_faces(constructed):
    (p,) = compare(constructed["box"], constructed["split"], FAST).pairs
    assert p.hausdorff <= 1e-12 and p.verdict is PairVerdict.EQUAL
    assert len(p.faces.split) == 4 and all(len(js) == 2 for _, js in p.faces.split)
    (q,) = compare(constructed["split"], constructed["box"], FAST).pairs
    assert q.hausdorff <= 1e-12 and len(q.faces.merged) == 4
    _check_worst_points_with_occt(constructed["box"], constructed["split"], p)


def test_nurbs_convert_of_a_holed_box(constructed):
    (p,) = compare(constructed["holed"], constructed["holed_nurbs"], FAST).pairs
    assert p.hausdorff <= 1e-9 and p.verdict is not PairVerdict.DIFFERS
    _check_worst_points_with_occt(constructed["holed"], constructed["holed_nurbs"], p)


def test_fillet_removed_worst_points_checked_by_occt(parts):
    (p,) = compare(parts["a"], parts["less"], FAST).pairs
    _check_worst_points_with_occt(parts["a"], parts["less"], p)


def test_an_incomplete_deviation_never_supports_equal(constructed, capsys):
    c = compare(constructed["box"], constructed["split"], CompareSettings(budget=0.0))
    (p,) = c.pairs
    assert not p.complete and p.verdict is PairVerdict.UNDECIDED and c.verdict.is_failure
    assert [r.what for r in p.reasons] == ["sampling"] and "cannot support equal" in p.reasons[0].text
    assert main(["compare", str(constructed["box"]), str(constructed["split"]), "--budget", "1e-9"]) == 1
    assert "not decided" in capsys.readouterr().out


def test_within_the_files_precision_is_never_differs(parts):
    import dataclasses

    (p,) = compare(parts["a"], parts["moved"], FAST).pairs
    # a tolerance tighter than the files' own precision: the deviation within that precision
    q = dataclasses.replace(p, deviation_tolerance=1e-9, deviation_allowed=2 * p.hausdorff)
    assert q.deviation_verdict is PairVerdict.EQUAL
    r = dataclasses.replace(p, deviation_tolerance=1e-9, deviation_allowed=0.5 * p.hausdorff)
    assert r.deviation_verdict is PairVerdict.DIFFERS


def test_text_never_cuts_a_list_silently(parts):
    import dataclasses

    from propgeo_occ.render.comparison import comparison_text

    c = compare(parts["a"], parts["a"], FAST)
    (p,) = c.pairs
    faces = dataclasses.replace(p.faces, missing_in_b=tuple(range(34)), split=tuple((i, (i, i + 1)) for i in range(12)))
    text = comparison_text(dataclasses.replace(c, pairs=(dataclasses.replace(p, faces=faces),)))
    assert "34 faces of A with no counterpart" in text and "and 14 more" in text
    assert text.count("is split in B") == 12  # twelve: none cut


def test_instances_placed_alike_to_a_sliver_share_one_deviation_with_honest_bounds(tmp_path, monkeypatch):
    """Two instances of one part in A; in B the same part, moved by 1e-3, its second instance by
    a further 1e-5. Reused from the first pair (the sliver allowed wide here), the second pair's
    max stays at or below its true deviation and its bound at or above it; computed afresh, it
    is the true one."""
    from build123d import Box, Compound, Pos, export_step, fillet

    import propgeo_occ.translation.pairs as pairs

    part = fillet(Box(10, 20, 30).edges(), 2)
    a, b = tmp_path / "a.step", tmp_path / "b.step"
    export_step(Compound(children=[part, Pos(40, 0, 0) * part]), str(a))
    export_step(Compound(children=[Pos(1e-3, 0, 0) * part, Pos(40 + 1e-3 + 1e-5, 0, 0) * part]), str(b))
    computed = []  # the deviations really computed (a reused one is moved, not computed)
    inner = pairs.deviation
    monkeypatch.setattr(pairs, "deviation", lambda *args, **kw: computed.append(1) or inner(*args, **kw))
    fresh = compare(a, b, FAST)
    assert len(computed) == 4  # two pairs, both directions
    monkeypatch.setattr(pairs, "REUSE_SHIFT", 1e3)
    computed.clear()
    reused = compare(a, b, FAST)
    assert len(computed) == 2  # the first pair only
    (f0, f1), (r0, r1) = (sorted(c.pairs, key=lambda p: p.props_a.centroid[0]) for c in (fresh, reused))
    assert f0.hausdorff == pytest.approx(1e-3, rel=1e-6) and f1.hausdorff == pytest.approx(1e-3 + 1e-5, rel=1e-6)
    assert r1.hausdorff <= f1.hausdorff and r1.hausdorff == pytest.approx(1e-3 - 1e-5, rel=1e-6)
    assert min(r1.deviation_ab.bound, r1.deviation_ba.bound) >= f1.hausdorff
    # the worst point moved with the instance: A's second part is the first one 40 along x
    np.testing.assert_allclose(r1.deviation_ab.where, np.add(r0.deviation_ab.where, (40, 0, 0)), rtol=0, atol=1e-9)
