"""Faces back to their file entities in one pass (hostile input, round two, item 12): loading a
many-faced polyhedron asked OCCT's EntityFromShapeResult once per face, each call a walk over
every transferred entity, so loading grew with the square of the face count. The map agrees with
OCCT's own lookup, and OCCT is asked once per body, not per face."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from occ_builders import grid_cube  # noqa: E402

from propgeo_occ.occ.step_io import write_step  # noqa: E402



@pytest.fixture(scope="module")
def polyhedron(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("poly") / "grid_cube_6.step"
    write_step(grid_cube(6), path)  # 216 faces
    return path


def _occt_reader(path):
    from OCP.STEPCAFControl import STEPCAFControl_Reader
    from OCP.TCollection import TCollection_ExtendedString
    from OCP.TDocStd import TDocStd_Document
    from OCP.XCAFApp import XCAFApp_Application

    r = STEPCAFControl_Reader()
    assert r.ReadFile(str(path)) == 1
    doc = TDocStd_Document(TCollection_ExtendedString("MDTV-XCAF"))
    XCAFApp_Application.GetApplication_s().InitDocument(doc)
    r.Transfer(doc)
    return r.Reader()


@pytest.mark.parametrize("name", ["polyhedron", "occt_caxif_b2-oc-214.stp", "occt_cornetta.stp", "nist_mbe_pmi_3.stp"])
def test_the_map_agrees_with_occts_lookup_on_every_face(name, polyhedron, corpus):
    from OCP.TopAbs import TopAbs_FACE, TopAbs_SOLID
    from OCP.TopExp import TopExp_Explorer

    from propgeo_occ.occ.step_read import EntityIndex

    path = polyhedron if name == "polyhedron" else corpus / name
    reader = _occt_reader(path)
    model = reader.StepModel()
    number = {model.Value(i): i for i in range(1, model.NbEntities() + 1)}
    index = EntityIndex(reader, list(range(1, model.NbEntities() + 1)))
    tr = reader.WS().TransferReader()
    checked = found = 0
    for k in range(1, reader.NbShapes() + 1):
        for kind in (TopAbs_FACE, TopAbs_SOLID):
            exp = TopExp_Explorer(reader.Shape(k), kind)
            while exp.More():
                shape = exp.Current()
                ent = tr.EntityFromShapeResult(shape, 1)
                expected = number.get(ent, 0) if ent is not None else 0
                assert (index.of(shape) or 0) == expected, (name, checked)
                checked += 1
                found += expected != 0
                exp.Next()
    assert found >= 0.9 * checked > 0  # most shapes have an entity: the agreement says something


def test_occt_is_asked_once_per_body_not_per_face(polyhedron, monkeypatch):
    from OCP.XSControl import XSControl_TransferReader

    from propgeo_occ.occ.load import load_step

    calls = []
    original = XSControl_TransferReader.EntityFromShapeResult

    def counted(self, *args):
        calls.append(args)
        return original(self, *args)

    monkeypatch.setattr(XSControl_TransferReader, "EntityFromShapeResult", counted)
    model = load_step(polyhedron)
    faces = sum(len(b.faces) for b in model.bodies)
    assert faces == 216 and all(f is not None for b in model.bodies for f in b.face_entities)
    assert len(calls) <= 2 * len(model.bodies), len(calls)  # before: one per face, 217
