"""Importing STEP files as trimmed NURBS: exactness on files whose closed form we know, units,
assemblies with placements, orientation, open shells, and bad input."""

import json
import subprocess
import sys

import numpy as np
import pytest

import propgeo_occ as pg
from propgeo_occ.occ.export import export_solid
from propgeo_occ.occ.step_io import StepReadError, write_step
from propgeo_occ.occ.twin import build123d_solid
from propgeo_occ.suite.cases import builtin_cases
from propgeo_occ.analysis.files import analyse_step

CASES = {c.name: c for c in builtin_cases()}
IMPORT_RTOL = 1e-12  # STEP text carries 13-15 significant digits


def _size(case):
    return case.solid().size


def _check(props, exact, size, rtol=IMPORT_RTOL):
    assert props.volume == pytest.approx(exact.volume, rel=rtol)
    assert props.area == pytest.approx(exact.area, rel=rtol)
    np.testing.assert_allclose(props.centroid, exact.centroid, atol=rtol * size)
    np.testing.assert_allclose(props.inertia, exact.inertia, atol=1e3 * rtol * np.abs(exact.inertia).max())


@pytest.mark.parametrize("name", list(CASES))
def test_twin_with_analytic_faces_imports_exactly(tmp_path, name):
    """build123d's twin has planes, cylinders, cones, spheres, tori and surfaces of revolution:
    converted exactly with their angle maps, they reproduce the closed form."""
    from propgeo_occ.occ.gprop import occ_mass_properties

    case = CASES[name]
    path = write_step(build123d_solid(case.section, case.operation), tmp_path / f"{name}.step")
    model = pg.load_step(path)
    solids = model.solids()
    assert len(solids) == 1
    props = pg.mass_properties(solids[0])
    # the file's 12-15 digits move the geometry by ~1e-12 (a cone's apex, a torus's seam); OCCT's default rule is
    # exact on these analytic faces, so on the same imported shape we must agree far closer
    _check(props, case.exact(), _size(case), rtol=1e-11)
    _check(props, occ_mass_properties(model.bodies[0].shape), _size(case), rtol=1e-12)
    assert props.error.volume <= 1e-10 * props.volume


@pytest.mark.parametrize("name", ["c_beam", "sphere", "torus", "wheel_sector"])
def test_our_nurbs_export_imports_exactly(tmp_path, name):
    case = CASES[name]
    solid = case.solid()
    path = export_solid(solid, pg.mass_properties(solid), tmp_path / f"{name}.step")
    props = pg.mass_properties(pg.load_step(path).solids()[0])
    _check(props, case.exact(), _size(case))


def test_units_follow_the_file_and_convert_on_request(tmp_path):
    case = CASES["c_beam"]
    solid = case.solid()
    path = export_solid(solid, pg.mass_properties(solid), tmp_path / "beam_in.step", file_unit="in")
    model = pg.load_step(path)
    assert model.file_unit == ("in", 25.4) and model.unit == ("in", 25.4)
    exact = case.exact()
    rtol = 1e-10  # lengths divided by 25.4 keep ~12 significant digits in the file
    assert pg.mass_properties(model.solids()[0]).volume == pytest.approx(exact.volume / 25.4**3, rel=rtol)
    mm = pg.load_step(path, units="mm")
    assert pg.mass_properties(mm.solids()[0]).volume == pytest.approx(exact.volume, rel=rtol)
    report = analyse_step(path, units="cm")
    assert report.unit == "cm" and report.file_unit == "in"
    assert report.total.volume == pytest.approx(exact.volume / 1000, rel=rtol)
    # the validation property we wrote is read back by our own reader and matched
    vp = {v.kind: v for v in report.validation}
    assert vp["volume"].file_value == pytest.approx(exact.volume / 1000, rel=1e-12)
    assert vp["volume"].rim_rel_diff < rtol and vp["centroid"].rim_rel_diff < rtol


def test_assembly_placements_are_applied(tmp_path):
    import cadquery as cq

    part = cq.Workplane("XY").box(2, 3, 4)
    asm = cq.Assembly(name="top")
    asm.add(part, name="a", loc=cq.Location(cq.Vector(10, 0, 0)))
    asm.add(part, name="b", loc=cq.Location(cq.Vector(0, 20, 0), cq.Vector(0, 0, 1), 90))
    path = tmp_path / "asm.step"
    asm.save(str(path))
    report = analyse_step(path)
    ok = [b for b in report.bodies if b.status == "ok"]
    assert len(ok) == 2
    cents = sorted(tuple(np.round(b.rim.centroid, 9)) for b in ok)
    assert cents == [(0.0, 20.0, 0.0), (10.0, 0.0, 0.0)]
    assert report.total.volume == pytest.approx(48.0, rel=1e-14)
    np.testing.assert_allclose(report.total.centroid, [5, 10, 0], atol=1e-12)
    # the rotated instance's inertia is rotated: Ixx and Iyy swap
    rot = next(b for b in ok if abs(b.rim.centroid[1] - 20) < 1e-9)
    m = 24.0
    assert rot.rim.inertia[0][0] == pytest.approx(m * (2**2 + 4**2) / 12, rel=1e-13)


def test_open_shell_gets_area_only(tmp_path):
    from build123d import Box, Shell

    box = Box(2, 2, 2)
    shell = Shell(box.faces()[:5])
    path = write_step(shell, tmp_path / "open.step")
    report = analyse_step(path)
    (body,) = report.bodies
    assert body.kind == "open shell" and body.rim is None
    assert body.rim_surface.area == pytest.approx(20.0, rel=1e-14)
    assert "no volume" in body.note
    assert report.total is None


def test_reversed_solid_in_a_file_gives_a_positive_volume(tmp_path):
    from build123d import Box

    path = write_step(Box(1, 2, 3).wrapped.Reversed(), tmp_path / "rev.step")
    (body,) = analyse_step(path).bodies
    # whether OCCT keeps the reversal through STEP or not, we never report -6
    assert body.rim.volume == pytest.approx(6.0, rel=1e-14)


def test_reversed_faces_are_flipped_not_summed():
    import dataclasses

    solid = CASES["box"].solid()
    inside_out = pg.Solid(tuple(dataclasses.replace(f, reversed=not f.reversed) for f in solid.faces), "inside-out box")
    props = pg.mass_properties(inside_out)  # the API and the CLI share one orientation policy
    assert props.volume == pytest.approx(30.0, rel=1e-14) and props.reoriented
    assert any("point inward" in n for n in props.notes)
    np.testing.assert_allclose(props.inertia, pg.mass_properties(solid).inertia, rtol=1e-14, atol=1e-14)


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "propgeo_occ.cli", *args], capture_output=True, text=True)


def test_props_cli_json_and_bad_files(tmp_path):
    good = write_step(build123d_solid(CASES["cylinder"].section, CASES["cylinder"].operation), tmp_path / "cyl.step")
    empty = tmp_path / "empty.step"
    empty.write_text("")
    text = good.read_text()
    truncated = tmp_path / "truncated.step"
    truncated.write_text(text[: len(text) // 2])
    garbage = tmp_path / "garbage.step"
    garbage.write_text("solid ascii\nendsolid\n")
    nogeo = tmp_path / "nogeo.step"
    nogeo.write_text("ISO-10303-21;\nHEADER;\nENDSEC;\nDATA;\n#1=PRODUCT('a','a','',());\nENDSEC;\nEND-ISO-10303-21;\n")
    res = _cli("props", str(good), "--json")
    assert res.returncode == 0, res.stderr
    rep = json.loads(res.stdout)
    assert set(rep) >= {"file", "unit", "solids", "total", "validation_properties", "comparison"}
    assert rep["total"]["volume"] == pytest.approx(CASES["cylinder"].exact().volume, rel=IMPORT_RTOL)
    res = _cli("props", str(empty), str(truncated), str(good), str(garbage), str(nogeo), str(tmp_path / "missing.step"))
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 5 and "Traceback" not in res.stderr
    for name, word in (("empty", "empty"), ("truncated", "truncated"), ("garbage", "not a STEP file"),
                       ("nogeo", "no geometry"), ("missing", "cannot read")):
        assert any(name in l and word in l for l in lines), (name, lines)
    assert "cyl.step" in res.stdout  # the good file still completed


def test_load_step_errors():
    with pytest.raises(StepReadError, match="cannot read"):
        pg.load_step("/nonexistent/file.step")


def test_dangling_reference_is_named_before_occt_sees_it(tmp_path):
    """A reference to an entity the file does not define made OCCT's reader segfault on a
    mutated file; it is caught first, with the instance that uses it."""
    from pathlib import Path

    from propgeo_occ.occ.load import load_step
    from propgeo_occ.occ.step_io import StepReadError

    text = (Path(__file__).parents[2] / "reference" / "box_twin.step").read_text()
    lines = text.splitlines(keepends=True)
    i = next(k for k, l in enumerate(lines) if l.startswith("#") and l.count("#") > 2)
    ident = lines[i].split("=")[0]
    lines[i] = lines[i].replace("#", "#9999", 2).replace("#9999" + ident[1:], ident, 1)
    p = tmp_path / "dangling.step"
    p.write_text("".join(lines))
    with pytest.raises(StepReadError, match=r"refers to #9999\d+, which the file does not define"):
        load_step(p)


def test_our_writer_is_not_changed_by_what_build123d_left_in_occts_settings(tmp_path):
    """build123d's exporter turns p-curves off for the whole process and leaves them off; the
    files we write (twins, exports, stamps' sources) pin every setting they depend on."""
    from build123d import Box, export_step
    from OCP.Interface import Interface_Static

    export_step(Box(1, 2, 3), str(tmp_path / "b123d.step"), write_pcurves=False)
    assert Interface_Static.IVal_s("write.surfacecurve.mode") == 0  # what it left behind
    try:
        text = write_step(Box(1, 2, 3).wrapped, tmp_path / "ours.step").read_text()
        assert "PCURVE" in text and "FILE_SCHEMA(('AUTOMOTIVE_DESIGN" in text
        assert Interface_Static.IVal_s("write.surfacecurve.mode") == 0  # and restored as found
    finally:
        Interface_Static.SetIVal_s("write.surfacecurve.mode", 1)


def test_repeated_instances_are_converted_and_integrated_once(tmp_path):
    """One part (curved faces, a hole) placed four times, three of them rotated: the four bodies
    share one definition; each one's faces, RIM result and OCCT numbers are the part's moved, and
    agree with integrating that instance directly (RIM) and with OCCT run on it."""
    import cadquery as cq

    from propgeo_occ import Solid, mass_properties
    from propgeo_occ.occ.gprop import occ_mass_properties
    from propgeo_occ.occ.load import load_step

    part = cq.Workplane("XY").box(6, 4, 3).edges("|Z").fillet(0.8).faces(">Z").workplane().hole(1.5)
    asm = cq.Assembly(name="top")
    for k, (pos, axis, angle) in enumerate([((0, 0, 0), (0, 0, 1), 0), ((20, 0, 0), (0, 0, 1), 90),
                                            ((0, 30, 5), (1, 1, 0), 37), ((-8, 2, 40), (0.3, -0.5, 0.8), 121)]):
        asm.add(part, name=f"p{k}", loc=cq.Location(cq.Vector(*pos), cq.Vector(*axis), angle))
    path = tmp_path / "instances.step"
    asm.save(str(path))
    bodies = [b for b in load_step(path).bodies if b.kind == "solid"]
    assert len(bodies) == 4 and len({b.definition for b in bodies}) == 1 and bodies[0].definition
    report = analyse_step(path, engine="all")  # OCCT's adaptive rule on every body, as the checks below read it
    for b, rep in zip(bodies, [r for r in report.bodies if r.kind == "solid"]):
        direct = mass_properties(Solid(b.faces, "direct"))
        assert rep.rim.volume == pytest.approx(direct.volume, rel=1e-13)
        assert np.all(np.abs(rep.rim.centroid - direct.centroid) <= rep.rim.error.centroid + direct.error.centroid)
        assert np.all(np.abs(rep.rim.inertia - direct.inertia) <= rep.rim.error.inertia + direct.error.inertia)
        occ = occ_mass_properties(b.shape, eps=1e-9)
        assert rep.occt_adaptive.volume == pytest.approx(occ.volume, rel=1e-12)
        np.testing.assert_allclose(rep.occt_adaptive.centroid, occ.centroid, rtol=0, atol=1e-10)
        np.testing.assert_allclose(rep.occt_adaptive.inertia, occ.inertia, rtol=0, atol=1e-9 * np.abs(occ.inertia).max())
        assert rep.verdict is not None and not rep.verdict.is_failure
    # the faces of an instance are the part's own, not shared: edge keys apart from the others'
    keys = [{c.edge for f in b.faces for c in f.coedges} for b in bodies]
    assert all(not (keys[i] & keys[j]) for i in range(4) for j in range(i + 1, 4))
