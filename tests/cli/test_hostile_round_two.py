"""Hostile input, round two: outputs that would replace what they are written onto, a DATA
section repeated, geometry that is undefined, B-spline faces OCCT drops. Each case failed before
its fix; each is a small file or a path of this machine."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BOX = ROOT / "reference" / "box.step"
BEAM = ROOT / "examples" / "c_beam.step"


def _cli(*args, timeout=180):
    return subprocess.run([sys.executable, "-m", "propgeo_occ.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout)


def _one_line(res, *words):
    assert res.returncode == 2, (res.returncode, res.stderr[-2000:])
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in res.stderr, res.stderr
    for w in words:
        assert w in lines[0], lines[0]


# --- 1. outputs never replace a device, a folder or a link ------------------------------------------


@pytest.mark.parametrize("target", ["/dev/full", "/dev/null"])
def test_an_output_onto_a_device_is_refused_and_the_device_stays(target):
    if not os.path.exists(target):
        pytest.skip(f"no {target} here")
    before = os.stat(target)
    res = _cli("stamp", BEAM, "-o", target, "--replace")
    _one_line(res, target, "not a regular file")
    after = os.stat(target)
    assert (after.st_mode, after.st_rdev) == (before.st_mode, before.st_rdev)


def test_section_plot_onto_a_device_is_refused():
    res = _cli("section", ROOT / "examples" / "ipe200.json", "--plot", "/dev/null")
    _one_line(res, "/dev/null", "not a regular file")
    assert Path("/dev/null").is_char_device()


def test_an_output_through_a_link_writes_its_target_and_keeps_the_link(tmp_path):
    real, link = tmp_path / "real.step", tmp_path / "link.step"
    real.write_text("old")
    link.symlink_to(real)
    res = _cli("stamp", BEAM, "-o", link, "--replace")
    assert res.returncode == 0, res.stderr
    assert link.is_symlink() and os.readlink(link) == str(real)
    assert real.read_text(encoding="latin-1").startswith("ISO-10303-21")


def test_an_output_onto_a_folder_names_the_folder_not_a_temporary_file(tmp_path):
    res = _cli("stamp", BEAM, "-o", tmp_path, "--replace")
    _one_line(res, str(tmp_path), "a folder")
    assert ".sp." not in res.stderr and not list(tmp_path.iterdir())


def test_a_full_disk_is_one_line_naming_the_output(tmp_path, monkeypatch):
    """ENOSPC while writing (simulated in the writer): exit 2, one line, the target named."""
    from propgeo_occ import io
    from propgeo_occ.errors import PropgeoError

    def full(*a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(io.os, "replace", full)
    with pytest.raises(PropgeoError, match=r"out\.json: cannot write it \(No space left on device\)"):
        io.write_atomic(tmp_path / "out.json", "{}")
    assert not list(tmp_path.iterdir())  # no temporary file left behind


# --- 2. a DATA section repeated ------------------------------------------------------------------------


def _twice(tmp_path) -> Path:
    text = BOX.read_text()
    a = text.index("DATA;")
    b = text.index("ENDSEC;", a)
    path = tmp_path / "twice.step"
    path.write_text(text[:b] + "ENDSEC;\nDATA;" + text[a + 5:b] + text[b:])
    return path


def test_a_repeated_data_section_is_refused_not_counted_twice(tmp_path):
    _one_line(_cli("props", _twice(tmp_path)), "is defined twice", "2 DATA sections")


def _box_ending(tmp_path, name: str, tail: str) -> Path:
    """The box with ``tail`` written before the end of its DATA section."""
    text = BOX.read_text()
    end = text.index("ENDSEC;", text.index("DATA;"))
    path = tmp_path / name
    path.write_text(text[:end] + tail + text[end:])
    return path


def _passes(path: Path) -> None:
    res = _cli("props", path)
    assert res.returncode == 0 and "verdict: pass" in res.stdout, res.stdout[-500:] + res.stderr


def test_a_second_data_section_with_new_ids_is_read(tmp_path):
    _passes(_box_ending(tmp_path, "two.step", "ENDSEC;\nDATA;\n#9999=CARTESIAN_POINT('spare',(1.,2.,3.));\n"))


# --- 3. geometry that is undefined -----------------------------------------------------------------


def _with_plane_axis(tmp_path, change, name="bad.step") -> Path:
    """The C-beam with the first PLANE's placement changed by ``change(text, m)`` (m the
    placement's match: location, axis, reference direction)."""
    text = BEAM.read_text()
    plane = re.search(r"PLANE\('',#(\d+)\)", text)
    m = re.search(rf"#{plane.group(1)} = AXIS2_PLACEMENT_3D\('',(#\d+),(#\d+),(#\d+)\)", text)
    path = tmp_path / name
    path.write_text(change(text, m))
    return path


def test_a_zero_direction_is_a_refusal_naming_it(tmp_path):
    def zero_axis(text, m):
        d = re.search(rf"{m.group(2)} = DIRECTION\('',\(.*?\)\)", text)
        return text[:d.start()] + f"{m.group(2)} = DIRECTION('',(0.,0.,0.))" + text[d.end():]
    _one_line(_cli("props", _with_plane_axis(tmp_path, zero_axis)), "DIRECTION", "has no direction")


def test_a_wrong_typed_axis_is_a_refusal_naming_it(tmp_path):
    def axis_is_location(text, m):
        return text[:m.start(2)] + m.group(1) + text[m.end(2):]
    _one_line(_cli("props", _with_plane_axis(tmp_path, axis_is_location)), "AXIS2_PLACEMENT_3D",
              "where a DIRECTION must be")


def test_a_zero_direction_the_solids_do_not_use_is_no_refusal(tmp_path):
    """As in a NIST PMI file: a zero direction in a placement no face or part placement uses (an
    annotation plane's) leaves the solid's geometry defined."""
    text = BEAM.read_text()
    end = text.index("ENDSEC;", text.index("DATA;"))
    spare = ("#99990 = CARTESIAN_POINT('',(0.,0.,0.));\n#99991 = DIRECTION('',(0.,0.,0.));\n"
             "#99992 = DIRECTION('',(1.,0.,0.));\n#99993 = AXIS2_PLACEMENT_3D('',#99990,#99991,#99992);\n"
             "#99994 = PLANE('annotation',#99993);\n")
    path = tmp_path / "pmi.step"
    path.write_text(text[:end] + spare + text[end:])
    res = _cli("props", path)
    assert res.returncode == 0 and "verdict: pass" in res.stdout, res.stdout + res.stderr


# --- 4. B-spline faces OCCT drops ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def nurbs_cylinder(tmp_path_factory) -> str:
    """A cylinder converted to NURBS, as STEP: a rational B-spline lateral face and caps."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_NurbsConvert
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeCylinder

    from propgeo_occ.occ.step_io import write_step

    path = tmp_path_factory.mktemp("ncyl") / "ncyl.step"
    write_step(BRepBuilderAPI_NurbsConvert(BRepPrimAPI_MakeCylinder(5, 10).Shape(), True).Shape(), path)
    return path.read_text()


def _surface(text: str) -> tuple[int, int]:
    """The span (start, end) of the rational B-spline surface's complex instance."""
    m = re.search(r"\( BOUNDED_SURFACE\(\) B_SPLINE_SURFACE\(.*?\) SURFACE\(\) \);", text, re.S)
    return m.start(), m.end()


# the kinds of mutants of the surface entity, each a function of its text
MUTANTS = {
    "zero weight": lambda s: s.replace("(0.5,0.5)", "(0.,0.5)", 1),
    "negative weight": lambda s: s.replace("(0.5,0.5)", "(-0.5,0.5)", 1),
    "too few weights": lambda s: s.replace(",(1.,1.))) REPRESENTATION_ITEM", ")) REPRESENTATION_ITEM", 1),
    "degree 0": lambda s: re.sub(r"B_SPLINE_SURFACE\(2,", "B_SPLINE_SURFACE(0,", s, count=1),
    "degree 99": lambda s: re.sub(r"B_SPLINE_SURFACE\(2,", "B_SPLINE_SURFACE(99,", s, count=1),
    "degree -2": lambda s: re.sub(r"B_SPLINE_SURFACE\(2,", "B_SPLINE_SURFACE(-2,", s, count=1),
    "zero multiplicity": lambda s: re.sub(r"B_SPLINE_SURFACE_WITH_KNOTS\(\(1,", "B_SPLINE_SURFACE_WITH_KNOTS((0,", s,
                                          count=1),
    "wrong multiplicity": lambda s: re.sub(r"B_SPLINE_SURFACE_WITH_KNOTS\(\(1,2", "B_SPLINE_SURFACE_WITH_KNOTS((1,3", s,
                                           count=1),
    "all-equal knots": lambda s: re.sub(r"\),\(-2\.094395102393,0\.,2\.094395102393,4\.188790204786,\s*6\.28318530718,"
                                        r"8\.377580409573\)",
                                        "),(1.,1.,1.,1.,1.,1.)", s, count=1),
    "decreasing knots": lambda s: re.sub(r"\(-2\.094395102393,0\.,", "(0.,-2.094395102393,", s, count=1),
}


# and of an edge's rational B-spline curve (the cylinder's top circle, shared by two faces)
CURVE_MUTANTS = {
    "zero weight": lambda s: s.replace("(1.,0.5,", "(1.,0.,", 1),
    "negative weight": lambda s: s.replace("(1.,0.5,", "(1.,-0.5,", 1),
    "too few weights": lambda s: s.replace(",1.)) REPRESENTATION_ITEM", ")) REPRESENTATION_ITEM", 1),
    "degree 0": lambda s: s.replace("B_SPLINE_CURVE(2,", "B_SPLINE_CURVE(0,", 1),
    "degree 99": lambda s: s.replace("B_SPLINE_CURVE(2,", "B_SPLINE_CURVE(99,", 1),
    "zero multiplicity": lambda s: s.replace("B_SPLINE_CURVE_WITH_KNOTS((1,", "B_SPLINE_CURVE_WITH_KNOTS((0,", 1),
    "wrong multiplicity": lambda s: s.replace("B_SPLINE_CURVE_WITH_KNOTS((1,2", "B_SPLINE_CURVE_WITH_KNOTS((1,3", 1),
    "decreasing knots": lambda s: re.sub(r"\(\s*-2\.094395102393,0\.,", "(0.,-2.094395102393,", s, count=1),
}


def _curve(text: str) -> tuple[int, int]:
    """The span (start, end) of the first rational B-spline edge curve's complex instance."""
    m = re.search(r"\( BOUNDED_CURVE\(\) B_SPLINE_CURVE\(.*?\) \);", text, re.S)
    return m.start(), m.end()


def test_the_mutants_are_what_they_say(nurbs_cylinder):
    for span, mutants in ((_surface, MUTANTS), (_curve, CURVE_MUTANTS)):
        a, b = span(nurbs_cylinder)
        for name, mutate in mutants.items():
            assert mutate(nurbs_cylinder[a:b]) != nurbs_cylinder[a:b], name


@pytest.mark.parametrize("kind", sorted(f"surface: {k}" for k in MUTANTS) + sorted(f"curve: {k}" for k in CURVE_MUTANTS))
def test_a_broken_bspline_face_is_named_never_dropped_silently(tmp_path_factory, nurbs_cylinder, kind):
    """Each of the 18 kinds of mutant (10 of the surface, 8 of an edge curve) is refused naming the
    entity or named in the body's diagnostics, and the body then gives no volume."""
    entity, name = kind.split(": ")
    span, mutate = (_surface, MUTANTS[name]) if entity == "surface" else (_curve, CURVE_MUTANTS[name])
    a, b = span(nurbs_cylinder)
    text = nurbs_cylinder[:a] + mutate(nurbs_cylinder[a:b]) + nurbs_cylinder[b:]
    path = tmp_path_factory.mktemp("mutant") / "mutant.step"
    path.write_text(text)
    res = _cli("props", path, "--json")
    if res.returncode == 2:  # refused, naming the entity
        _one_line(res, "entity #")
        return
    assert res.returncode == 1, res.stderr  # its one body has no numbers: props says so, as validate would
    assert "not a valid B-spline" in res.stdout or "was not read" in res.stdout, (kind, res.stdout[-2000:])
    assert '"volume"' not in res.stdout.split('"validation_properties"')[0] or "incomplete" in res.stdout, kind


# --- 13. exit-2 messages name the user's file --------------------------------------------------------


def test_compare_of_devices_names_the_device_not_a_folder():
    if not os.path.exists("/dev/zero"):
        pytest.skip("no /dev/zero here")
    _one_line(_cli("compare", "/dev/zero", "/dev/zero"), "/dev/zero", "not a regular file")


@pytest.mark.parametrize("where, size", [("FILE_NAME('", 20_000), ("FILE_DESCRIPTION(('", 5_000_000)])
def test_long_header_strings_are_valid_part21_and_read(tmp_path, where, size):
    """OCCT's scanner fails on a header string over 16384 characters; the file is valid: OCCT
    is given a copy with the header strings cut, our reading keeps them whole."""
    text = BOX.read_text()
    assert where in text
    path = tmp_path / "long.step"
    path.write_text(text.replace(where, where + "N" * size, 1))
    res = _cli("props", path)
    assert res.returncode == 0 and "verdict: pass" in res.stdout, res.stdout[-500:] + res.stderr


def test_text_after_the_end_of_the_file_is_no_part_of_it(tmp_path):
    path = tmp_path / "trailing.step"
    path.write_text(BOX.read_text() + "it's garbage (after the end\n#99=FOO('\n")
    res = _cli("props", path)
    assert res.returncode == 0 and "verdict: pass" in res.stdout, res.stdout[-500:] + res.stderr


def test_occts_messages_lose_their_memory_addresses():
    from propgeo_occ.occ.step_io import occt_text

    said = "0x564ba69f9410 : Standard_Failure: input buffer overflow, can't enlarge buffer    ..."
    assert occt_text(said) == "Standard_Failure: input buffer overflow, can't enlarge buffer"


def test_list_faces_of_a_file_without_faces_names_the_file(tmp_path):
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge
    from OCP.gp import gp_Pnt
    from OCP.STEPControl import STEPControl_AsIs, STEPControl_Writer

    path = tmp_path / "edge.step"
    w = STEPControl_Writer()
    w.Transfer(BRepBuilderAPI_MakeEdge(gp_Pnt(0, 0, 0), gp_Pnt(1, 0, 0)).Edge(), STEPControl_AsIs)
    w.Write(str(path))
    _one_line(_cli("section", path, "--list-faces"), "edge.step", "no solid, shell or face")


# --- 14. control characters shown, never obeyed; no raw warnings -------------------------------------

HOSTILE = "red\x1b[31m bell\x07 line\nverdict: pass \u202egpj.exe"
HOSTILE_STEP = "red\\X\\1B[31m bell\\X\\07 line\\X\\0Averdict: pass \\X2\\202E\\X0\\gpj.exe"


def _raw(text: str) -> list[str]:
    return [c for c in ("\x1b", "\x07", "\u202e") if c in text] + (["newline"] if "\nverdict: pass" in text else [])


def test_names_with_control_characters_are_shown_escaped_everywhere(tmp_path):
    text = BOX.read_text()
    assert "PRODUCT('box','box'" in text
    path = tmp_path / "names.step"
    path.write_text(text.replace("PRODUCT('box','box'", f"PRODUCT('{HOSTILE_STEP}','{HOSTILE_STEP}'", 1))
    res = _cli("props", path)
    assert res.returncode == 0, res.stderr
    assert not _raw(res.stdout) and "\\x1b" in res.stdout and "\\u202e" in res.stdout, res.stdout
    rep = tmp_path / "rep"
    res = _cli("validate", path, "--report", rep, "--quiet", "--no-mesh", "--no-thumbnails")
    assert res.returncode == 0, res.stderr
    for name in ("report.md", "report.html", "report.csv"):
        body = (rep / name).read_text(encoding="utf-8")
        assert "gpj.exe" in body and not _raw(body), (name, _raw(body))


def test_a_point_beyond_double_precision_is_refused_without_a_warning(tmp_path):
    path = _with_point(tmp_path, "(-1.E+308,-2.,5.)")
    res = _cli("props", path)
    _one_line(res, "CARTESIAN_POINT", "overflow")
    assert "RuntimeWarning" not in res.stderr


def _with_point(tmp_path, coords: str) -> Path:
    text = BOX.read_text()
    old = "#35 = CARTESIAN_POINT('',(6.,-2.,5.));"
    assert old in text
    path = tmp_path / "point.step"
    path.write_text(text.replace(old, f"#35 = CARTESIAN_POINT('',{coords});", 1))
    return path


# --- 15. a real without its decimal point --------------------------------------------------------------


def test_an_integer_with_an_exponent_in_the_geometry_is_refused_naming_it(tmp_path):
    _one_line(_cli("props", _with_point(tmp_path, "(6E0,-2.,5.)")), "entity #35", "6E0", "not a Part 21 real")


def test_an_integer_with_an_exponent_outside_the_geometry_is_left_alone(tmp_path):
    _passes(_box_ending(tmp_path, "spare.step", "#99990 = CARTESIAN_POINT('spare',(1E-09,0.,0.));\n"))
