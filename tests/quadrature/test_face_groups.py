"""Validation properties attached to a group of faces (a SHAPE_ASPECT named through
GEOMETRIC_ITEM_SPECIFIC_USAGE), in files we write: integrated over those faces alone, never
compared with the whole solid; what cannot be resolved says so; a product area that counts a
group twice is explained instead of raising a false "file differs"."""

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from propgeo_occ.analysis.files import analyse_step
from propgeo_occ.analysis.reports import ValueVerdict
from propgeo_occ.batch.task import process_file
from propgeo_occ.stepfile import read_part21
from propgeo_occ.stepfile.aspects import face_ref

BOX = Path(__file__).resolve().parents[2] / "reference" / "box.step"  # 3 × 2 × 5, x 3..6, y -2..0, z 0..5
TOP = (6.0, np.array([4.5, -1.0, 5.0]))  # z = 5 face: area, centroid
SIDE = (15.0, np.array([4.5, 0.0, 2.5]))  # y = 0 face
GROUP_AREA = TOP[0] + SIDE[0]
GROUP_CENTROID = (TOP[0] * TOP[1] + SIDE[0] * SIDE[1]) / GROUP_AREA


def _faces_where(p21, test):
    out = []
    for i in p21.of_type("ADVANCED_FACE"):
        v = np.array(face_ref(p21, i, 1.0).vertices)
        if test(v):
            out.append(i)
    return out


class Writer:
    """Appends a face-group validation property to a copy of box.step (ids after the last)."""

    def __init__(self, tmp_path, text=None):
        self.text = text or BOX.read_text()
        self.p21 = read_part21(BOX)
        self.next = max(int(m) for m in re.findall(r"^#(\d+)\s*=", self.text, re.M)) + 1
        self.extra = []
        self.path = tmp_path / "box_groups.step"
        self.top = _faces_where(self.p21, lambda v: np.all(np.isclose(v[:, 2], 5.0)))
        self.side = _faces_where(self.p21, lambda v: np.all(np.isclose(v[:, 1], 0.0)))
        assert len(self.top) == len(self.side) == 1

    def add(self, line: str) -> int:
        i = self.next
        self.next += 1
        self.extra.append(f"#{i} = {line};")
        return i

    def aspect(self, items, name="group", kind="SHAPE_ASPECT") -> int:
        a = self.add(f"{kind}('{name}','face group',#4,.F.)")
        for item in items:
            self.add(f"GEOMETRIC_ITEM_SPECIFIC_USAGE('','',#{a},#10,#{item})")
        return a

    def prop(self, target: int, kind: str, value):
        pd = self.add(f"PROPERTY_DEFINITION('geometric validation property','{kind}',#{target})")
        rep = self.next + 1
        self.add(f"PROPERTY_DEFINITION_REPRESENTATION(#{pd},#{rep})")
        item = self.next + 1
        name = {"area": "surface area", "volume": "volume", "centroid": "centroid"}[kind]
        self.add(f"REPRESENTATION('{name}',(#{item}),#325)")
        if kind == "area":
            self.add(f"MEASURE_REPRESENTATION_ITEM('surface area measure',AREA_MEASURE({value:.17E}),#339)")
        elif kind == "volume":
            self.add(f"MEASURE_REPRESENTATION_ITEM('volume measure',VOLUME_MEASURE({value:.17E}),#346)")
        else:
            self.add("CARTESIAN_POINT('centre point',(" + ",".join(f"{c:.17E}" for c in value) + "))")

    def write(self) -> Path:
        self.path.write_text(self.text.replace("ENDSEC;\nEND-ISO-10303-21;", "\n".join(self.extra) + "\nENDSEC;\nEND-ISO-10303-21;"))
        return self.path


def _rows(path):
    return analyse_step(path).validation


def test_area_and_centroid_of_a_face_group_are_integrated_over_its_faces(tmp_path):
    w = Writer(tmp_path)
    a = w.aspect(w.top + w.side)
    w.prop(a, "area", GROUP_AREA)
    w.prop(a, "centroid", GROUP_CENTROID)
    rows = [r for r in _rows(w.write()) if r.attached_to == "face group"]
    area = next(r for r in rows if r.kind == "area")
    assert area.matched.startswith("2 of the 6 faces")
    assert area.rim == pytest.approx(GROUP_AREA, rel=1e-12) and area.rim_rel_diff <= 1e-12  # the file's digits
    assert area.occt_adaptive == pytest.approx(GROUP_AREA, rel=1e-9)  # OCCT's adaptive rule at eps 1e-9
    assert "shape aspect 'group' (2 faces)" in area.target
    cen = next(r for r in rows if r.kind == "centroid")
    np.testing.assert_allclose(cen.rim, GROUP_CENTROID, rtol=1e-12)
    np.testing.assert_allclose(cen.occt_adaptive, GROUP_CENTROID, rtol=1e-9)
    # the whole solid's own properties (OCCT's solid-level aspect) are still matched to the solid
    solid_area = next(r for r in _rows(w.path) if r.kind == "area" and r.attached_to != "face group")
    assert solid_area.rim == pytest.approx(62.0, rel=1e-12)


def test_a_composite_aspect_gathers_its_members_faces(tmp_path):
    w = Writer(tmp_path)
    top, side = w.aspect(w.top, "top"), w.aspect(w.side, "side")
    comp = w.add("COMPOSITE_SHAPE_ASPECT('both','',#4,.F.)")
    for member in (top, side):
        w.add(f"SHAPE_ASPECT_RELATIONSHIP('','',#{comp},#{member})")
    w.prop(comp, "area", GROUP_AREA)
    (row,) = [r for r in _rows(w.write()) if r.attached_to == "face group"]
    assert row.rim == pytest.approx(GROUP_AREA, rel=1e-12)


def test_a_volume_on_a_face_group_or_an_edge_aspect_is_not_compared_and_says_why(tmp_path):
    w = Writer(tmp_path)
    a = w.aspect(w.top + w.side)
    w.prop(a, "volume", 30.0)
    edge = int(re.search(r"^#(\d+) = EDGE_CURVE", w.text, re.M).group(1))
    e = w.aspect([edge], "an edge")
    w.prop(e, "area", 1.0)
    rows = _rows(w.write())
    vol = next(r for r in rows if r.kind == "volume" and r.attached_to == "face group")
    assert vol.rim is None and vol.verdict is ValueVerdict.NOT_COMPARED and "which bound no volume" in vol.note
    bad = next(r for r in rows if r.kind == "area" and r.file_value == 1.0)
    assert bad.rim is None and bad.verdict is ValueVerdict.NOT_COMPARED
    assert bad.attached_to == "free curves" and "not read as bodies" in bad.note


def test_a_whole_solid_named_through_its_brep_is_the_solid(tmp_path):
    w = Writer(tmp_path)
    a = w.aspect([15], "the solid")  # #15: the MANIFOLD_SOLID_BREP
    w.prop(a, "volume", 30.0)
    w.prop(a, "area", 62.0)
    rows = [r for r in _rows(w.write()) if r.attached_to == "solid item"]
    # ours, and the file's own (OCCT writes them on an aspect given the solid's shape)
    assert {r.kind for r in rows} >= {"volume", "area"}
    assert all(r.rim_rel_diff <= 1e-12 and r.occt_rel_diff <= 1e-9 for r in rows)  # the file's digits


def test_a_product_area_that_counts_a_group_twice_is_explained_not_a_file_error(tmp_path):
    text = BOX.read_text()
    assert "AREA_MEASURE(\n    62.)" in text
    # the writer's product-level area: the solid's plus the group's (1.9e-3 above, in the case we met)
    w = Writer(tmp_path, text.replace("AREA_MEASURE(\n    62.)", f"AREA_MEASURE({62.0 + GROUP_AREA:.17E})"))
    a = w.aspect(w.top + w.side)
    w.prop(a, "area", GROUP_AREA)
    path = w.write()
    row = next(r for r in _rows(path) if r.kind == "area" and r.attached_to != "face group")
    assert row.explained and "plus that of shape aspect 'group'" in row.note
    data = process_file(str(path), {"mesh": False, "thumbnails": False})
    verdicts = {e["verdict"] for e in data["report"]["validation_properties"]}
    assert str(ValueVerdict.EXPLAINED) in verdicts and str(ValueVerdict.DIFFERS) not in verdicts
    assert data["verdict"] == "pass"
    out = subprocess.run([sys.executable, "-m", "propgeo_occ.cli", "props", str(path), "--json"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    rows = json.loads(out.stdout)["validation_properties"]
    assert any(r["attached_to"] == "face group" and r["matched"].startswith("2 of the 6") for r in rows)
