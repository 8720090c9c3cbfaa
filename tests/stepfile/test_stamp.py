"""propgeo stamp: RIM validation properties appended to a user's STEP file; read back by our
reader and by OCCT's XCAF reader, to 1e-12, in mm and inch files and assemblies; additions only."""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from propgeo_occ.analysis.stamp import stamp_step
from propgeo_occ.cli import main

REF = Path(__file__).resolve().parents[2] / "reference"


def occt_props(path: Path) -> list[tuple[float, float]]:
    """(volume, area) OCCT's XCAF reader attaches to the labels of a file (file's unit → mm)."""
    from OCP.IFSelect import IFSelect_RetDone
    from OCP.STEPCAFControl import STEPCAFControl_Reader
    from OCP.TCollection import TCollection_ExtendedString
    from OCP.TDF import TDF_LabelSequence
    from OCP.TDocStd import TDocStd_Document
    from OCP.XCAFApp import XCAFApp_Application
    from OCP.XCAFDoc import XCAFDoc_Area, XCAFDoc_DocumentTool, XCAFDoc_Volume

    doc = TDocStd_Document(TCollection_ExtendedString("MDTV-XCAF"))
    XCAFApp_Application.GetApplication_s().InitDocument(doc)
    reader = STEPCAFControl_Reader()
    reader.SetPropsMode(True)
    assert reader.ReadFile(str(path)) == IFSelect_RetDone and reader.Transfer(doc)
    tool = XCAFDoc_DocumentTool.ShapeTool_s(doc.Main())
    labels = TDF_LabelSequence()
    tool.GetShapes(labels)
    out = []
    for i in range(1, labels.Length() + 1):
        vol, area = XCAFDoc_Volume(), XCAFDoc_Area()
        lab = labels.Value(i)
        if lab.FindAttribute(XCAFDoc_Volume.GetID_s(), vol) and lab.FindAttribute(XCAFDoc_Area.GetID_s(), area):
            out.append((vol.Get(), area.Get()))
    return out


def _parts(tmp_path):
    from build123d import Box, Compound, Pos, export_step, fillet

    from propgeo_occ.occ.step_io import write_step

    part = fillet(Box(10, 20, 30).edges(), 2)
    mm = tmp_path / "part_mm.step"
    export_step(part, str(mm))
    inch = tmp_path / "part_in.step"
    write_step(part.wrapped, inch, unit="in")
    a, b = Pos(0, 0, 0) * part, Pos(50, 0, 0) * Box(5, 5, 5)
    a.label, b.label = "filleted", "cube"
    assy = Compound(children=[a, b], label="assy")
    asm = tmp_path / "assembly.step"
    export_step(assy, str(asm))
    return {"mm": mm, "in": inch, "assembly": asm}


@pytest.mark.parametrize("kind", ["mm", "in", "assembly"])
def test_stamped_files_read_back_by_us_and_by_occt(tmp_path, kind):
    import propgeo_occ as pg

    src = _parts(tmp_path)[kind]
    dst = tmp_path / f"stamped_{kind}.step"
    rep = stamp_step(src, dst)
    assert rep.stamped and not rep.skipped
    before, after = src.read_bytes(), dst.read_bytes()
    end = before.rindex(b"ENDSEC;")  # the DATA section's end: everything before it unchanged
    assert after.startswith(before[:end]) and after.endswith(before[end:]) and len(after) > len(before)
    model = pg.load_step(dst)
    mm_per_unit = model.unit[1]
    values = {(v.kind, v.target): v.value for v in model.validation}
    for s in rep.stamped:  # our reader returns the stamped values (read in mm)
        assert values[("volume", s.product)] == pytest.approx(s.volume * mm_per_unit ** 3, rel=1e-12)
        assert values[("area", s.product)] == pytest.approx(s.area * mm_per_unit ** 2, rel=1e-12)
        assert values[("centroid", s.product)] == pytest.approx([c * mm_per_unit for c in s.centroid], rel=1e-12, abs=1e-12)
    occt = occt_props(dst)
    assert len(occt) >= len(rep.stamped)
    for s in rep.stamped:
        assert any(abs(v - s.volume * mm_per_unit ** 3) <= 1e-12 * v and abs(a - s.area * mm_per_unit ** 2) <= 1e-12 * a
                   for v, a in occt), (s, occt)
    assert [b.name for b in pg.load_step(src).bodies] == [b.name for b in model.bodies]  # structure kept
    if kind == "assembly":
        kinds = sorted(s.kind for s in rep.stamped)
        assert kinds == ["assembly", "part", "part"]
        cube = next(s for s in rep.stamped if s.product == "cube")
        assert cube.centroid == pytest.approx((0, 0, 0), abs=1e-12)  # a part in its own frame
        assert cube.volume == pytest.approx(125, rel=1e-14) and cube.area == pytest.approx(150, rel=1e-14)
        assy = next(s for s in rep.stamped if s.kind == "assembly")
        assert assy.volume == pytest.approx(sum(s.volume for s in rep.stamped if s.kind == "part"), rel=1e-13)


def test_stamp_counts_property_definitions_not_their_values(tmp_path, capsys):
    """One property definition holding three items is one property (three values)."""
    src = _parts(tmp_path)["mm"]
    text = src.read_text()
    ctx = int(re.search(r"ADVANCED_BREP_SHAPE_REPRESENTATION\('[^']*',\([^)]*\),#(\d+)\)", text).group(1))
    n = max(int(m) for m in re.findall(r"^#(\d+)\s*=", text, re.M)) + 1
    block = (f"#{n}=PROPERTY_DEFINITION('geometric validation property','',#{_pds(text)});\n"
             f"#{n + 1}=CARTESIAN_POINT('centre point',(0.,0.,0.));\n"
             f"#{n + 2}=MEASURE_REPRESENTATION_ITEM('volume measure',VOLUME_MEASURE(1.),#{ctx});\n"
             f"#{n + 3}=MEASURE_REPRESENTATION_ITEM('surface area measure',AREA_MEASURE(1.),#{ctx});\n"
             f"#{n + 4}=REPRESENTATION('',(#{n + 1},#{n + 2},#{n + 3}),#{ctx});\n"
             f"#{n + 5}=PROPERTY_DEFINITION_REPRESENTATION(#{n},#{n + 4});\n")
    one = tmp_path / "one.step"
    one.write_text(text.replace("ENDSEC;\nEND-ISO-10303-21;", block + "ENDSEC;\nEND-ISO-10303-21;"))
    assert main(["stamp", str(one), "-o", str(tmp_path / "x.step")]) == 2
    assert "already carries 1 geometric validation property (3 values)" in capsys.readouterr().err


def _pds(text: str) -> int:
    return int(re.search(r"^#(\d+)\s*=\s*PRODUCT_DEFINITION_SHAPE\(", text, re.M).group(1))


def test_props_agrees_and_stamp_refuses_twice_without_replace(tmp_path, capsys):
    src = _parts(tmp_path)["mm"]
    out = tmp_path / "out.step"
    assert main(["stamp", str(src), "-o", str(out)]) == 0
    capsys.readouterr()
    assert main(["props", str(out), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["validation_properties"] and all(v["rim_rel_diff"] < 1e-12 for v in data["validation_properties"])
    again = tmp_path / "again.step"
    assert main(["stamp", str(out), "-o", str(again)]) == 2
    assert "already carries 3 geometric validation properties (3 values)" in capsys.readouterr().err
    assert main(["stamp", str(out), "-o", str(again), "--replace", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["replaced"] == 3 * 4 and len(rep["stamped"]) == 1  # 3 properties × (definition, link, rep, item)
    import propgeo_occ as pg

    assert len(pg.load_step(again).validation) == 3  # replaced, not added to


def test_bad_input_is_one_line(tmp_path):
    bad = tmp_path / "bad.step"
    bad.write_text("not a step file\n")
    for argv in (["missing.step", "-o", "x.step"], [str(bad), "-o", str(tmp_path / "x.step")]):
        r = subprocess.run([sys.executable, "-m", "propgeo_occ.cli", "stamp", *argv], capture_output=True, text=True,
                           timeout=120, cwd=tmp_path)
        assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr


WRITERS = ["as1-oc-214.stp", "as1-tu-203.stp", "as1_pe_203.stp", "dm1-id-214.stp", "cq_red_cube_blue_cylinder.step",
           "b123d_m6_countersunk_screw.step", "kicad_sot-23.step", "s1-tu-203_headfront.stp", "occt_screw.step"]


@pytest.mark.parametrize("name", WRITERS)
def test_round_trip_on_corpus_writers(tmp_path, name, corpus):
    import propgeo_occ as pg

    src = corpus / name
    dst = tmp_path / name
    rep = stamp_step(src, dst, replace=True)
    assert rep.stamped
    model = pg.load_step(dst)
    mm = model.unit[1]
    values = {(v.kind, v.target): v.value for v in model.validation}
    for s in rep.stamped:
        assert values[("volume", s.product)] == pytest.approx(s.volume * mm ** 3, rel=1e-12)
    assert len(model.bodies) == len(pg.load_step(src).bodies)


def test_stamp_writes_the_assembly_validation_properties(tmp_path, corpus):
    """as1: the root gets its number of children and its notional solids centroid, which props
    reads back and agrees with."""
    from propgeo_occ.analysis.files import analyse_step

    out = tmp_path / "as1.step"
    stamp_step(corpus / "as1-oc-214.stp", out, replace=True)
    rep = analyse_step(out, engine="rim")
    got = {v.kind: v for v in rep.validation if v.kind in ("number of children", "notional solids centroid")}
    assert got["number of children"].file_value == 4 and str(got["number of children"].verdict) == "agrees"
    assert str(got["notional solids centroid"].verdict) == "agrees"
    assert "-0." not in out.read_text().split("propgeo")[-1]  # no negative zero in what we wrote
