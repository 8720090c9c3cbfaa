"""The OCCT side: twins, mass properties, native NURBS in OCCT, STEP export with validation
properties (mm and inch), regression against reference/."""

import copy
import re
from pathlib import Path

import numpy as np
import pytest

import propgeo_occ as pg
from propgeo_occ.occ.export import export_solid
from propgeo_occ.occ.gprop import occ_mass_properties
from propgeo_occ.occ.step_io import StepReadError, read_step
from propgeo_occ.occ.to_occ import solid_to_occ
from propgeo_occ.occ.twin import build123d_solid, cadquery_solid
from propgeo_occ.sections.shapes import rectangle
from propgeo_occ.suite.cases import builtin_cases
from propgeo_occ.properties.compare import relative_differences
from propgeo_occ.suite.reference import check_against_reference, load_reference
from propgeo_occ.suite.run import run_case

CASES = {c.name: c for c in builtin_cases()}
REFERENCE = Path(__file__).resolve().parents[2] / "reference"


def _size(case):
    return case.solid().size


def _plain_reimport(path):
    """Read with plain OCP (no XCAF): the solids and whether each is closed and valid."""
    from OCP.BRep import BRep_Tool
    from OCP.BRepCheck import BRepCheck_Analyzer
    from OCP.IFSelect import IFSelect_RetDone
    from OCP.STEPControl import STEPControl_Reader
    from OCP.TopAbs import TopAbs_SHELL, TopAbs_SOLID
    from OCP.TopExp import TopExp_Explorer

    reader = STEPControl_Reader()
    assert reader.ReadFile(str(path)) == IFSelect_RetDone
    reader.TransferRoots()
    shape = reader.OneShape()
    solids, closed = 0, True
    exp = TopExp_Explorer(shape, TopAbs_SOLID)
    while exp.More():
        solids += 1
        sh = TopExp_Explorer(exp.Current(), TopAbs_SHELL)
        while sh.More():
            closed &= BRep_Tool.IsClosed_s(sh.Current())
            sh.Next()
        exp.Next()
    return shape, solids, closed and BRepCheck_Analyzer(shape).IsValid()


@pytest.mark.parametrize("name", list(CASES))
def test_build123d_and_cadquery_twins_agree(name):
    case = CASES[name]
    a = occ_mass_properties(build123d_solid(case.section, case.operation))
    b = occ_mass_properties(cadquery_solid(case.section, case.operation))
    diff = relative_differences(b, a, _size(case))
    assert max(diff.values()) <= 1e-12, diff


@pytest.mark.parametrize("name", list(CASES))
def test_native_solid_in_occt_is_valid_and_matches_rim(name):
    from OCP.BRepCheck import BRepCheck_Analyzer

    case = CASES[name]
    solid = case.solid()
    shape = solid_to_occ(solid)
    assert BRepCheck_Analyzer(shape).IsValid()
    occ = occ_mass_properties(shape, eps=1e-12)
    rim = pg.mass_properties(solid)
    assert occ.volume == pytest.approx(rim.volume, rel=1e-9)
    assert occ.area == pytest.approx(rim.area, rel=1e-9)


def test_occt_default_is_visibly_off_on_nurbs_geometry():
    """OCCT's default rule on rational faces: the validator must show the error, not hide it."""
    case = CASES["cylinder"]
    occ = occ_mass_properties(solid_to_occ(case.solid()))
    exact = case.exact()
    assert abs(occ.volume - exact.volume) / exact.volume > 1e-4
    assert np.isnan(occ.error.volume)  # default mode: no estimate, and we do not invent one


@pytest.mark.parametrize("unit,factor", [("mm", 1.0), ("in", 25.4), ("m", 1000.0)])
@pytest.mark.parametrize("name", ["c_beam", "sphere", "pipe", "wheel_sector"])
def test_step_export_round_trip_with_validation_properties(tmp_path, name, unit, factor):
    case = CASES[name]
    solid = case.solid()
    rim = pg.mass_properties(solid)
    path = export_solid(solid, rim, tmp_path / f"{name}.step", file_unit=unit, name=name)
    shape, n_solids, ok = _plain_reimport(path)
    assert n_solids == 1 and ok
    occ = occ_mass_properties(shape, eps=1e-12)  # OCCT reads lengths back in mm
    assert occ.volume == pytest.approx(rim.volume, rel=1e-9)
    # validation properties as OCCT reads them back (mm-based)
    props = read_step(path).properties[0]
    assert props.volume == pytest.approx(rim.volume, rel=1e-12)
    assert props.area == pytest.approx(rim.area, rel=1e-12)
    np.testing.assert_allclose(props.centroid, rim.centroid, atol=1e-11 * _size(case))
    # and as the file states them: the centroid in the file's own unit
    text = path.read_text()
    pt = re.search(r"CARTESIAN_POINT\('centre point',\(([^)]*)\)\)", text).group(1)
    stated = np.array([float(x) for x in pt.replace("\n", "").split(",")])
    np.testing.assert_allclose(stated * factor, rim.centroid, atol=1e-11 * _size(case))


def test_export_of_a_section_in_inches_scales_to_mm(tmp_path):
    sec = pg.Section.from_table(rectangle(2, 1, center=(3, 1)), [[1, 2, 0], [2, 3, 0], [3, 4, 0], [4, 1, 0]], units="in")
    solid = pg.extrude(sec, 4.0)
    rim = pg.mass_properties(solid)
    path = export_solid(solid, rim, tmp_path / "block.step", model_unit="in", file_unit="in")
    props = read_step(path).properties[0]
    assert props.volume == pytest.approx(8.0 * 25.4**3, rel=1e-12)
    np.testing.assert_allclose(props.centroid, np.array([3, 1, 2]) * 25.4, rtol=1e-12)
    assert "CONVERSION_BASED_UNIT('INCH'" in path.read_text()


def test_twin_step_round_trip(tmp_path):
    case = CASES["c_beam"]
    entry = run_case(case, step_dir=tmp_path)
    assert entry["step_files"] == ["c_beam.step", "c_beam_twin.step"]
    _, n, ok = _plain_reimport(tmp_path / "c_beam_twin.step")
    assert n == 1 and ok
    assert read_step(tmp_path / "c_beam_twin.step").properties[0].volume == pytest.approx(entry["engines"]["rim"]["values"]["volume"], rel=1e-12)


def test_export_is_atomic_when_the_writer_fails(tmp_path, monkeypatch):
    import propgeo_occ.occ.step_io as step_io

    target = tmp_path / "out.step"
    target.write_text("previous contents")
    solid = CASES["box"].solid()
    rim = pg.mass_properties(solid)

    def broken(self, *a):
        raise step_io.StepWriteError("simulated failure")

    monkeypatch.setattr("OCP.STEPCAFControl.STEPCAFControl_Writer.Transfer", broken, raising=False)
    with pytest.raises(step_io.StepWriteError):
        export_solid(solid, rim, target)
    assert target.read_text() == "previous contents"
    assert [p.name for p in tmp_path.iterdir()] == ["out.step"]


def test_reading_a_missing_or_garbage_step_file_is_a_clear_error(tmp_path):
    with pytest.raises(StepReadError, match="no such file"):
        read_step(tmp_path / "nope.step")
    bad = tmp_path / "bad.step"
    bad.write_text("ISO-10303-21;\nHEADER;\nthis is not STEP\n")
    with pytest.raises(StepReadError):
        read_step(bad)


@pytest.mark.parametrize("name", list(CASES))
def test_regression_against_reference(name):
    ref = load_reference(REFERENCE, name)
    fresh = run_case(CASES[name])
    assert fresh["verdict"] == "pass"
    problems = check_against_reference(ref, fresh)
    assert not problems, "\n".join(problems)


def test_perturbed_reference_fails_naming_case_and_quantity():
    ref = load_reference(REFERENCE, "wheel")
    fresh = run_case(CASES["wheel"])
    bad = copy.deepcopy(ref)
    bad["engines"]["rim"]["volume"] *= 1 + 1e-10
    bad["engines"]["occt_nurbs_default"]["Izz"] *= 1 + 1e-6
    problems = check_against_reference(bad, fresh)
    assert len(problems) == 2
    assert problems[0].startswith("wheel: rim volume") and "differs from the reference" in problems[0]
    assert problems[1].startswith("wheel: occt_nurbs_default Izz")


def test_reference_records_provenance():
    ref = load_reference(REFERENCE, "c_beam")
    v = ref["provenance"]["versions"]
    assert {"cadquery-ocp", "build123d", "cadquery", "OCCT"} <= set(v)
    assert ref["section"]["points"][25] == [2.0, 1.7]
    assert (REFERENCE / "c_beam.step").exists() and (REFERENCE / "c_beam_twin.step").exists()
