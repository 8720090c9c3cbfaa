"""CAx-IF validation properties read as the recommended practices define them, on files we
write for each attachment and each representation convention: a surface model reached through
a shape definition representation, a solid item, an unnamed representation with three items,
'independent' measures, bounding boxes, an assembly with its children, two products of one
name. Each property is compared with the right body or says why not; a true difference stays
one."""

import math
import re

import numpy as np
import pytest

pytest.importorskip("OCP")

from propgeo_occ.analysis.files import analyse_step  # noqa: E402
from propgeo_occ.analysis.reports import ValueVerdict  # noqa: E402
from stepfiles import BOX, SHEET, Properties, part_with_a_surface_body, point  # noqa: E402

SOLID_AREA = 2 * (BOX[0] * BOX[1] + BOX[0] * BOX[2] + BOX[1] * BOX[2])  # 62
SOLID_VOLUME = BOX[0] * BOX[1] * BOX[2]  # 30
SOLID_CENTROID = (BOX[0] / 2, BOX[1] / 2, BOX[2] / 2)
SHEET_AREA = SHEET[0] * SHEET[1]  # 4
SHEET_CENTROID = (SHEET[0] / 2, SHEET[1] / 2, SHEET[2])


def _mm(text: str) -> int:
    return int(re.search(r"^#(\d+) = \( LENGTH_UNIT\(\) NAMED_UNIT\(\*\) SI_UNIT\(\.MILLI\.,\.METRE\.\) \);", text,
                         re.M).group(1))


def volume(v, name="volume measure", unit=0):
    return ("volume", f"MEASURE_REPRESENTATION_ITEM('{name}',VOLUME_MEASURE({v:.17E}),#{unit})")


def area(v, name="surface area measure", unit=0):
    return ("area", f"MEASURE_REPRESENTATION_ITEM('{name}',AREA_MEASURE({v:.17E}),#{unit})")


def _rows(path):
    return analyse_step(path).validation


def _one(rows, kind, attached):
    (r,) = [r for r in rows if r.kind == kind and r.attached_to == attached]
    return r


@pytest.fixture
def mixed(tmp_path):
    text, ids = part_with_a_surface_body(tmp_path)
    ids["mm"] = _mm(text)
    return Properties(text), ids


def test_a_surface_model_reached_through_a_shape_definition_is_its_own_body(tmp_path, mixed):
    w, ids = mixed
    fill = w.aspect(ids["pds"], "Fill.1")
    w.with_shape(fill, [ids["surface_model"]], ids["context"])
    w.prop(fill, [area(SHEET_AREA, unit=ids["mm"]), point(SHEET_CENTROID)], ids["context"])
    # the product: the solid's volume; all bodies' area (the solid's plus the sheet's)
    w.prop(ids["pds"], [volume(SOLID_VOLUME, unit=ids["mm"]), area(SOLID_AREA + SHEET_AREA, unit=ids["mm"])],
           ids["context"])
    rows = _rows(w.write(tmp_path / "fill.step"))
    sheet_area = _one(rows, "area", "surface model")
    assert "Fill.1" in sheet_area.target and sheet_area.rim == pytest.approx(SHEET_AREA, rel=1e-12)
    assert sheet_area.verdict is ValueVerdict.AGREES and sheet_area.rim_rel_diff <= 1e-12
    cen = _one(rows, "centroid", "surface model")
    np.testing.assert_allclose(cen.rim, SHEET_CENTROID, rtol=1e-12)
    prod_area = _one(rows, "area", "product")
    assert prod_area.verdict is ValueVerdict.AGREES and prod_area.rim == pytest.approx(SOLID_AREA + SHEET_AREA, rel=1e-12)
    assert "plus that of 1 surface bodies" in prod_area.note
    assert _one(rows, "volume", "product").rim == pytest.approx(SOLID_VOLUME, rel=1e-12)


def test_a_property_on_the_solid_item_is_the_solids_value(tmp_path, mixed):
    w, ids = mixed
    body = w.aspect(ids["pds"], "PartBody")
    w.usage(body, ids["brep_rep"], ids["solid"])  # GEOMETRIC_ITEM_SPECIFIC_USAGE naming the MANIFOLD_SOLID_BREP
    w.prop(body, [volume(SOLID_VOLUME, unit=ids["mm"]), area(SOLID_AREA, unit=ids["mm"]), point(SOLID_CENTROID)],
           ids["context"])
    rows = _rows(w.write(tmp_path / "partbody.step"))
    for kind in ("volume", "area", "centroid"):
        r = _one(rows, kind, "solid item")
        assert r.verdict is ValueVerdict.AGREES and r.rim_rel_diff <= 1e-12, (kind, r)
        # the solid body, not the sheet (its label name is what the file's writer gave it: an earlier
        # cadquery export in the process leaves OCCT's writer naming it differently)
        assert r.matched.endswith(" solid 1") and "shell" not in r.matched


def test_an_unnamed_representation_with_three_items_is_read(tmp_path, mixed):
    w, ids = mixed
    w.prop(ids["pds"], [point(SOLID_CENTROID), volume(SOLID_VOLUME, unit=ids["mm"]),
                        area(SOLID_AREA + SHEET_AREA, name="wetted area measure", unit=ids["mm"])], ids["context"], rep_name="")
    w.prop(ids["pds"], [point((9, 9, 9), name="")], ids["context"], rep_name="")  # a point that says nothing
    rows = _rows(w.write(tmp_path / "unnamed.step"))
    assert {r.kind for r in rows if r.verdict is ValueVerdict.AGREES} >= {"volume", "area", "centroid"}
    (c,) = [r for r in rows if r.kind == "centroid"]
    np.testing.assert_allclose(c.rim, SOLID_CENTROID, rtol=1e-12)  # the solids' centroid (the sheet has no volume)
    (odd,) = [r for r in rows if r.kind == "unnamed point"]
    assert odd.verdict is ValueVerdict.NOT_COMPARED and "not read" in odd.note


def test_independent_measures_are_the_surfaces_never_the_solids(tmp_path, mixed):
    w, ids = mixed
    w.prop(ids["pds"], [area(SHEET_AREA, name="independent surface area measure", unit=ids["mm"]),
                        point(SHEET_CENTROID, name="surface centre point"),
                        area(SOLID_AREA + SHEET_AREA, unit=ids["mm"])], ids["context"])
    rows = _rows(w.write(tmp_path / "independent.step"))
    ind = _one(rows, "independent surface area", "product")
    assert ind.rim == pytest.approx(SHEET_AREA, rel=1e-12) and ind.verdict is ValueVerdict.AGREES
    cen = _one(rows, "independent surface centroid", "product")
    np.testing.assert_allclose(cen.rim, SHEET_CENTROID, rtol=1e-12)
    assert _one(rows, "area", "product").verdict is ValueVerdict.AGREES


def test_an_independent_area_on_a_part_without_surfaces_is_not_compared_with_its_solid(tmp_path):
    from stepfiles import _write
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox

    text = _write(BRepPrimAPI_MakeBox(*BOX).Shape(), tmp_path / "box.step")
    w = Properties(text)
    ctx = int(re.search(r"ADVANCED_BREP_SHAPE_REPRESENTATION\('',\(#\d+,#\d+\),#(\d+)\)", text).group(1))
    w.prop(_shapes(text)[0][0], [area(SOLID_AREA - 2, name="independent surface area measure", unit=_mm(text))], ctx)
    (r,) = [r for r in _rows(w.write(tmp_path / "ind.step")) if r.kind == "independent surface area"]
    assert r.verdict is ValueVerdict.NOT_COMPARED and r.rim is None and "no surface body" in r.note


def test_bounding_boxes_are_compared_with_the_tight_box_of_the_exact_geometry(tmp_path, mixed):
    w, ids = mixed
    lo, hi = (0.0, 0.0, 0.0), (SHEET[0], BOX[1], SHEET[2])  # the solid and the sheet together
    w.prop(ids["pds"], [point(lo, "bounding box corner point"), point(hi, "bounding box corner point")], ids["context"],
           rep_name="bounding box")
    w.prop(ids["pds"], [point(lo, "bounding box corner point"), point((SHEET[0] + 1, BOX[1], SHEET[2]),
                                                                      "bounding box corner point")], ids["context"])
    rows = [r for r in _rows(w.write(tmp_path / "box.step")) if r.kind == "bounding box"]
    good, bad = rows
    np.testing.assert_allclose(np.array(good.rim), np.array([lo, hi]), atol=1e-9)
    assert good.verdict is ValueVerdict.AGREES and good.rim_rel_diff <= 1e-9
    assert bad.verdict is ValueVerdict.DIFFERS and "outside the geometry" in bad.note


def _shapes(text: str) -> list[tuple[int, int]]:
    """(product definition shape, product definition) of a file, in file order."""
    return [(int(a), int(b)) for a, b in re.findall(r"^#(\d+) = PRODUCT_DEFINITION_SHAPE\('','',#(\d+)\)", text, re.M)]


def _assembly(tmp_path, rename=False):
    import cadquery as cq

    from propgeo_occ.occ.step_io import writer_settings

    assy = (cq.Assembly(name="top").add(cq.Workplane().box(2, 2, 2), name="bracket", loc=cq.Location((5, 0, 0)))
            .add(cq.Workplane().cylinder(4, 1), name="pin", loc=cq.Location((0, 7, 0))))
    path = tmp_path / "assy.step"
    with writer_settings():
        assy.export(str(path))
    text = path.read_text()
    if rename:  # two different products of one name
        text = text.replace("PRODUCT('pin','pin'", "PRODUCT('bracket','bracket'")
    return text


def test_an_assembly_and_its_children(tmp_path):
    text = _assembly(tmp_path)
    w = Properties(text)
    ctx = int(re.search(r"^#\d+ = SHAPE_REPRESENTATION\('',\([^)]*\),#(\d+)\);", text, re.M).group(1))
    root_pds, root_pd = _shapes(text)[0]  # cadquery writes the root first
    w.prop(root_pd, [("count", "VALUE_REPRESENTATION_ITEM('number of children',COUNT_MEASURE(2.))")], ctx,
           rep_name="number of children", family="assembly validation property")
    notional = np.mean([np.array([10.0, 10, 10]) + (5, 0, 0), np.array([10.0, 10, 10]) + (0, 7, 0)], axis=0)
    w.prop(root_pds, [point(notional)], ctx, rep_name="notional solids centroid", family="assembly validation property")
    total_v = 8 + math.pi * 4
    centroid = (8 * np.array([5.0, 0, 0]) + math.pi * 4 * np.array([0.0, 7, 0])) / total_v
    w.prop(root_pds, [volume(total_v, unit=_mm(text)), point(centroid)], ctx)
    rows = _rows(w.write(tmp_path / "assy_props.step"))
    n = _one(rows, "number of children", "product")
    assert n.rim == 2 and n.verdict is ValueVerdict.AGREES
    c = _one(rows, "notional solids centroid", "product")
    np.testing.assert_allclose(c.rim, notional, atol=1e-12)
    assert c.verdict is ValueVerdict.AGREES
    v = _one(rows, "volume", "product")
    assert v.rim == pytest.approx(total_v, rel=1e-12) and v.verdict is ValueVerdict.AGREES
    cen = _one(rows, "centroid", "product")
    np.testing.assert_allclose(cen.rim, centroid, atol=1e-12)


def test_two_products_of_one_name_are_told_apart_by_their_entities(tmp_path):
    text = _assembly(tmp_path, rename=True)
    w = Properties(text)
    ctx = int(re.search(r"^#\d+ = SHAPE_REPRESENTATION\('',\([^)]*\),#(\d+)\);", text, re.M).group(1))
    pdss = [int(m) for m in re.findall(r"^#(\d+) = PRODUCT_DEFINITION_SHAPE\('',''", text, re.M)]
    # the two parts' shapes (not the root's, not the placements'): their volumes, 8 and 4π
    parts = pdss[1:3]
    w.prop(parts[0], [volume(8.0, unit=_mm(text))], ctx)
    w.prop(parts[1], [volume(math.pi * 4, unit=_mm(text))], ctx)
    rows = [r for r in _rows(w.write(tmp_path / "same_name.step")) if r.kind == "volume"]
    assert [r.target for r in rows] == ["bracket", "bracket"]
    assert all(r.verdict is ValueVerdict.AGREES and r.rim_rel_diff <= 1e-12 for r in rows), rows


def test_a_true_difference_stays_one(tmp_path, mixed):
    from propgeo_occ.batch.task import process_file

    w, ids = mixed
    w.prop(ids["pds"], [volume(SOLID_VOLUME * (1 + 1.2e-4), unit=ids["mm"])], ids["context"])
    path = w.write(tmp_path / "off.step")
    (r,) = [r for r in _rows(path) if r.kind == "volume"]
    assert r.verdict is ValueVerdict.DIFFERS and r.rim_rel_diff == pytest.approx(1.2e-4, rel=1e-3)
    assert process_file(str(path), {"mesh": False, "thumbnails": False})["verdict"] == "file differs"


def test_pmi_counts_are_reported_as_read_and_never_judged(tmp_path, mixed):
    from propgeo_occ.batch.task import process_file

    w, ids = mixed
    w.prop(ids["pds"], [("count", "VALUE_REPRESENTATION_ITEM('number of annotations',COUNT_MEASURE(15.))"),
                        ("count", "VALUE_REPRESENTATION_ITEM('number of semantic text',COUNT_MEASURE(3.))")],
           ids["context"], family="pmi validation property")
    w.prop(ids["pds"], [volume(SOLID_VOLUME, unit=ids["mm"])], ids["context"])
    path = w.write(tmp_path / "pmi.step")
    rows = _rows(path)
    pmi = {r.kind: r for r in rows if r.verdict is ValueVerdict.REPORTED}
    assert pmi["number of annotations"].file_value == 15 and pmi["number of semantic text"].file_value == 3
    assert all(r.rim_rel_diff is None and r.occt_rel_diff is None for r in pmi.values())
    assert _one(rows, "volume", "product").verdict is ValueVerdict.AGREES
    assert process_file(str(path), {"mesh": False, "thumbnails": False})["verdict"] == "pass"
