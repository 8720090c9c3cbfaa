"""Hostile input on every command (issue 23): each defect found by mutating files becomes a case
here, and a fuzz run mutates STEP files the same ways. The promise: exit 0/1 with a right result,
or exit 2 with one typed line naming the problem and where it is; never a segfault, a raw
exception text, a wrong result with exit 0, or a batch stopped by one file."""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import propgeo_occ as pg
from propgeo_occ.cli import main
from propgeo_occ.errors import PropgeoError

ROOT = Path(__file__).resolve().parents[2]
BOX = ROOT / "reference" / "box_twin.step"  # a small valid part
BEAM = ROOT / "examples" / "c_beam.step"  # a part with validation properties


def _cli(*args, env=None, timeout=120):
    import os

    full = dict(os.environ, **(env or {}))
    return subprocess.run([sys.executable, "-m", "propgeo_occ.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, env=full)


def _one_line(res, *words):
    assert res.returncode == 2, (res.returncode, res.stderr)
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in res.stderr, res.stderr
    for w in words:
        assert w in lines[0], lines[0]


def _mutate(src: Path, dst: Path, pattern: str, repl, count: int = 1) -> Path:
    text = src.read_text(encoding="latin-1")
    new, n = re.subn(pattern, repl, text, count=count)
    assert n, pattern
    dst.write_text(new, encoding="latin-1")
    return dst


@pytest.fixture(scope="module")
def assembly(tmp_path_factory):
    """Two boxes in an assembly, written by build123d (product structure with usages)."""
    from build123d import Box, Compound, Pos, export_step

    d = tmp_path_factory.mktemp("asm")
    a, b = Box(1, 2, 3), Pos(5, 0, 0) * Box(1, 2, 3)
    a.label, b.label = "left", "right"
    path = d / "asm.step"
    export_step(Compound(children=[a, b], label="pair"), str(path))
    assert "NEXT_ASSEMBLY_USAGE_OCCURRENCE" in path.read_text(encoding="latin-1")
    return path


# --- 1. one file never stops a validate -------------------------------------------------------

def test_a_file_value_of_zero_volume_is_a_difference_not_a_crash(tmp_path):
    bad = _mutate(BEAM, tmp_path / "vol0.step", r"VOLUME_MEASURE\(\s*[-+0-9.Ee]+\s*\)", "VOLUME_MEASURE(0.)")
    for _ in range(2):  # and again from the store
        assert main(["validate", str(bad), "--report", str(tmp_path / "r"), "--quiet"]) == 1
        data = json.loads((tmp_path / "r" / "report.json").read_text())
        assert [f["verdict"] for f in data["files"]] == ["file differs"]
    assert (tmp_path / "r" / "report.html").stat().st_size > 0


# --- 3. what crashed OCCT is refused first, and what still crashes it is one line ---------------

def test_an_assembly_that_contains_itself_is_refused(assembly, tmp_path):
    bad = _mutate(assembly, tmp_path / "self.step",
                  r"(NEXT_ASSEMBLY_USAGE_OCCURRENCE\('[^']*','[^']*','[^']*',)(#\d+),(#\d+)", r"\1\2,\2")
    for cmd in (["props", bad], ["stamp", bad, "-o", tmp_path / "o.step"], ["compare", bad, bad]):
        _one_line(_cli(*cmd), "self.step", "contains itself")


def test_parameters_nested_100000_deep_are_refused(tmp_path):
    bad = _mutate(BOX, tmp_path / "deep.step", r"CARTESIAN_POINT\('[^']*',\(",
                  lambda m: m.group(0) + "(" * 100000 + "1." + ")" * 100000 + ",")
    _one_line(_cli("props", bad), "deep.step", "nests its parameters more than 64 deep")


def test_a_reference_cycle_is_refused(tmp_path):
    text = BOX.read_text(encoding="latin-1")
    m = re.search(r"#(\d+)\s*=\s*AXIS2_PLACEMENT_3D\('[^']*',#(\d+),", text)
    point = m.group(2)
    bad = tmp_path / "cycle.step"  # the placement's point refers back to the placement
    bad.write_text(re.sub(rf"#{point}\s*=\s*CARTESIAN_POINT\('([^']*)',", rf"#{point}=CARTESIAN_POINT(#{m.group(1)},",
                          text, count=1), encoding="latin-1")
    _one_line(_cli("props", bad), "cycle.step", "cycle")


@pytest.mark.parametrize("command", ["props", "section", "compare", "stamp"])
def test_a_crash_inside_occt_is_one_line_and_exit_2(tmp_path, command):
    target = tmp_path / "victim.step"
    target.write_bytes(BOX.read_bytes())
    args = {"props": ["props", target], "section": ["section", target, "--face", "1"],
            "compare": ["compare", target, target], "stamp": ["stamp", target, "-o", tmp_path / "o.step"]}[command]
    res = _cli(*args, env={"PROPGEO_FAULT": "crash:victim"})
    _one_line(res, "victim.step", "OCCT crashed")
    assert not (tmp_path / "o.step").exists()


# --- 4. stamp writes Part 21 that reads back ---------------------------------------------------

def test_stamp_ignores_endsec_inside_strings_and_comments(tmp_path):
    text = BEAM.read_text(encoding="latin-1")
    text = re.sub(r"PRODUCT\('", "PRODUCT('ENDSEC; #99=X(); ", text, count=1)
    text = text.replace("DATA;", "DATA;\n/* ENDSEC; */", 1)
    src = tmp_path / "tricky.step"
    src.write_text(text, encoding="latin-1")
    out = tmp_path / "out.step"
    assert main(["stamp", str(src), "-o", str(out), "--replace"]) == 0
    back = pg.load_step(out)
    written = out.read_text(encoding="latin-1")
    assert "PRODUCT('ENDSEC; #99=X(); c_beam" in written and "/* ENDSEC; */" in written  # both kept as they were
    assert written.index("geometric validation properties computed by propgeo") > written.index("/* ENDSEC; */")
    kinds = sorted(v.kind for v in back.validation if v.family == "geometric")
    assert kinds == ["area", "centroid", "volume"]


def test_stamp_keeps_ids_below_2_to_the_31(tmp_path):
    text = BEAM.read_text(encoding="latin-1")
    end = text.rindex("ENDSEC;")
    src = tmp_path / "bigid.step"
    src.write_text(text[:end] + "#2147483640=CARTESIAN_POINT('',(0.,0.,0.));\n" + text[end:], encoding="latin-1")
    out = tmp_path / "out.step"
    assert main(["stamp", str(src), "-o", str(out), "--replace"]) == 0
    ids = [int(x) for x in re.findall(r"(?m)^#(\d+)\s*=", out.read_text(encoding="latin-1"))]
    assert max(ids) == 2147483640 and len(ids) == len(set(ids))
    assert len([v for v in pg.load_step(out).validation if v.family == "geometric"]) == 3


def test_stamp_replace_removes_a_centroid_point_named_centroid(tmp_path):
    first = tmp_path / "first.step"
    assert main(["stamp", str(BEAM), "-o", str(first), "--replace"]) == 0
    catia = _mutate(first, tmp_path / "catia.step", r"CARTESIAN_POINT\('centre point'", "CARTESIAN_POINT('centroid'")
    out = tmp_path / "out.step"
    assert main(["stamp", str(catia), "-o", str(out), "--replace"]) == 0
    text = out.read_text(encoding="latin-1")
    assert len(re.findall(r"CARTESIAN_POINT\('(?:centroid|centre point)'", text)) == 1


# --- 5, 6. sections: many loops, far from the origin ------------------------------------------

def _squares(origins, size=1.0):
    pts, segs = [], []
    for x, y in origins:
        b = len(pts)
        pts += [[x, y], [x + size, y], [x + size, y + size], [x, y + size]]
        segs += [[b + k + 1, b + (k + 1) % 4 + 1, 0.0] for k in range(4)]
    return {"points": pts, "segments": segs}


def test_a_thousand_loops_nest_without_quadratic_cost():
    from propgeo_occ.sections.properties import section_properties

    fig = pg.PlaneFigure.from_section(pg.Section.from_dict(_squares([(3 * i, 3 * j) for i in range(40) for j in range(25)])))
    assert len(fig.loops) == 1000 and not any(l.is_hole for l in fig.loops)
    assert section_properties(fig).area == pytest.approx(1000.0, rel=1e-13)


def test_a_square_far_from_the_origin():
    from propgeo_occ.sections.properties import section_properties

    p = section_properties(pg.PlaneFigure.from_section(pg.Section.from_dict(_squares([(1e8, 1e8)]))))
    assert p.area == pytest.approx(1.0, rel=1e-13)
    assert p.cx == pytest.approx(1e8 + 0.5, rel=1e-15) and p.ixx_c == pytest.approx(1 / 12, rel=1e-6)


def test_section_errors_name_the_file(tmp_path):
    path = tmp_path / "flat.json"
    path.write_text(json.dumps({"points": [[0, 0], [1, 0], [2, 0]], "segments": [[1, 2, 0], [2, 3, 0], [3, 1, 0]]}))
    res = _cli("section", path)
    assert res.returncode == 2 and "flat.json" in res.stderr


# --- 8. units --------------------------------------------------------------------------------

@pytest.mark.parametrize("old, new, words", [
    (r"SI_UNIT\(\.MILLI\.,\.METRE\.\)", "SI_UNIT(.FEMTO.,.METRE.)", "outside"),
    (r"SI_UNIT\(\.MILLI\.,\.METRE\.\)", "SI_UNIT(.MILLI.,.METER.)", "not an SI unit name"),
    (r"SI_UNIT\(\.MILLI\.,\.METRE\.\)", "SI_UNIT(.ZEPTO.,.METRE.)", "not an SI prefix"),
], ids=["femto", "unknown name", "unknown prefix"])
def test_bad_units_are_refused_naming_the_entity(tmp_path, old, new, words):
    bad = _mutate(BOX, tmp_path / "unit.step", old, new)
    res = _cli("props", bad)
    _one_line(res, "unit.step", "entity #", words)


def _inch_file(tmp_path) -> str:
    """The box with its length unit made an inch (a CONVERSION_BASED_UNIT of 25.4 mm)."""
    text = BOX.read_text(encoding="latin-1")
    m = re.search(r"#(\d+)\s*=\s*\(\s*LENGTH_UNIT\(\)\s*NAMED_UNIT\(\*\)\s*SI_UNIT\(\.MILLI\.,\.METRE\.\)\s*\)\s*;", text)
    top = max(int(x) for x in re.findall(r"#(\d+)", text))
    a, b, c = top + 1, top + 2, top + 3
    text = text.replace(m.group(0), f"#{m.group(1)}=(CONVERSION_BASED_UNIT('INCH',#{a})LENGTH_UNIT()NAMED_UNIT(#{c}));"
                        f"\n#{a}=LENGTH_MEASURE_WITH_UNIT(LENGTH_MEASURE(25.4),#{b});"
                        f"\n#{b}=(LENGTH_UNIT()NAMED_UNIT(*)SI_UNIT(.MILLI.,.METRE.));"
                        f"\n#{c}=DIMENSIONAL_EXPONENTS(1.,0.,0.,0.,0.,0.,0.);", 1)
    return text


def test_a_negative_or_tiny_conversion_factor_is_refused(tmp_path):
    text = _inch_file(tmp_path)
    good = tmp_path / "inch.step"
    good.write_text(text, encoding="latin-1")
    assert pg.load_step(good).file_unit == ("in", 25.4)
    for value, words in (("-25.4", "must be a positive finite number"), ("1.E-300", "outside"), ("0.", "positive")):
        bad = tmp_path / "factor.step"
        bad.write_text(text.replace("LENGTH_MEASURE(25.4)", f"LENGTH_MEASURE({value})", 1), encoding="latin-1")
        _one_line(_cli("props", bad), "factor.step", "entity #", words)


# --- 9, 10, 13. limits count only the work; a limit that cannot work is refused up front --------

def test_a_slow_worker_start_is_not_counted_in_the_timeout(tmp_path):
    """Workers that take 6 s to get ready (injected) and a 4 s limit: the small file (well under
    a second of work) passes; before, start-up counted and every file timed out."""
    res = _cli("validate", BOX, "--timeout", "4", "--report", tmp_path / "r", "--quiet", "--no-mesh",
               "--no-thumbnails", "--json", env={"PROPGEO_FAULT": "slowstart:6"})
    data = json.loads(res.stdout)
    assert data["statuses"] == {"ok": 1}, res.stdout


def test_a_memory_limit_too_small_to_start_is_refused_with_the_measured_minimum(tmp_path):
    res = _cli("validate", BOX, "--max-memory", "300", "--report", tmp_path / "r", "--quiet")
    _one_line(res, "--max-memory 300 MB is below what a worker needs", "measured")


def test_a_report_file_that_is_a_folder_is_refused_before_any_work(tmp_path):
    (tmp_path / "r" / "report.html").mkdir(parents=True)
    res = _cli("validate", BOX, "--report", tmp_path / "r", "--quiet")
    _one_line(res, "report.html there is a folder")
    assert not (tmp_path / "r" / "results.sqlite").exists()


# --- 12, 14. the API's errors are typed; printed names are one line ----------------------------

def test_the_api_raises_typed_errors(tmp_path):
    from build123d import Compound

    empty = pg.mass_properties(Compound())  # nothing has zeros, as OCCT gives it (not a refusal)
    assert empty.volume == 0.0 and "empty" in empty.notes[0]
    with pytest.raises(pg.StepReadError, match="path of a STEP file"):
        pg.load_step(None)
    with pytest.raises(PropgeoError, match="load_step"):
        pg.mass_properties(str(tmp_path / "missing.step"))


def test_a_newline_in_a_file_name_cannot_forge_a_line(tmp_path):
    odd = tmp_path / "a\npropgeo: error: forged.step"
    odd.write_text("not a step file\n")
    res = _cli("props", odd)
    _one_line(res, "\\n")


# --- fuzz: our Part 21 pass never lets a raw exception out, and the CLI never dies --------------

_TEXT = BOX.read_text(encoding="latin-1")
_REFS = sorted({int(x) for x in re.findall(r"#(\d+)", _TEXT)})


@st.composite
def mutated(draw):
    text = _TEXT
    kind = draw(st.sampled_from(["truncate", "flip", "swap", "real", "unit", "nest", "cycle", "drop"]))
    if kind == "truncate":
        text = text[:draw(st.integers(0, len(text)))]
    elif kind == "flip":
        i = draw(st.integers(0, len(text) - 1))
        text = text[:i] + chr(draw(st.integers(32, 126))) + text[i + 1:]
    elif kind == "swap":  # a reference replaced by another instance's id
        a, b = draw(st.sampled_from(_REFS)), draw(st.sampled_from(_REFS))
        text = re.sub(rf"#{a}(?!\d)(?!\s*=)", f"#{b}", text, count=1)
    elif kind == "real":
        text = re.sub(r"\d+\.\d*", draw(st.sampled_from(["0.", "-0.", "1.E308", "1.E-320", "''", "$", "*", ".T."])),
                      text, count=draw(st.integers(1, 20)))
    elif kind == "unit":
        text = text.replace(".MILLI.", draw(st.sampled_from([".FEMTO.", ".NONE.", "$", "''", ".KILO."])), 1)
    elif kind == "nest":
        n = draw(st.integers(10, 5000))
        text = text.replace("CARTESIAN_POINT('',(", "CARTESIAN_POINT('',(" + "(" * n + "0." + ")" * n + ",", 1)
    elif kind == "cycle":
        a = draw(st.sampled_from(_REFS))
        text = re.sub(rf"(#{a}\s*=\s*[A-Z_0-9]+\()", rf"\1#{a},", text, count=1)
    else:  # an instance removed: dangling references
        a = draw(st.sampled_from(_REFS))
        text = re.sub(rf"(?m)^#{a}\s*=.*?;\s*$", "", text, count=1)
    return kind, text


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(case=mutated())
def test_fuzz_our_part21_pass_raises_only_typed_errors(tmp_path, case):
    from propgeo_occ.stepfile.part21 import MALFORMED, check_assembly, check_references, read_part21
    from propgeo_occ.stepfile.validation import length_unit, validation_properties

    kind, text = case
    path = tmp_path / "fuzz.step"
    path.write_text(text, encoding="latin-1")
    try:
        p21 = read_part21(path)
        check_references(p21)
        check_assembly(p21)
        try:
            length_unit(p21)
            validation_properties(p21)
        except MALFORMED:
            return  # load_step turns these into a typed refusal naming the entity (tested below)
    except PropgeoError:
        return


@pytest.mark.parametrize("seed", range(6))
def test_fuzz_the_cli_never_dies(tmp_path, seed):
    """A few mutated files through the whole CLI: exit 0/1 or one typed line, never a crash."""
    import random

    rng = random.Random(seed)
    text = _TEXT
    for _ in range(3):
        i = rng.randrange(len(text))
        text = text[:i] + rng.choice("#(),;'.$*0123456789E") + text[i + 1:]
    path = tmp_path / f"fuzz{seed}.step"
    path.write_text(text, encoding="latin-1")
    res = _cli("props", path, "--json")
    assert res.returncode in (0, 1, 2), res.stderr
    if res.returncode == 2:
        _one_line(res)
    else:
        json.loads(res.stdout)
    assert "Traceback" not in res.stderr and "internal error" not in res.stderr


def test_part21_strings_are_decoded_per_iso_10303_21():
    from propgeo_occ.stepfile.part21 import decode_string, parse_record

    assert decode_string(r"Bo\X2\00EE\X0\te") == "Boîte"
    assert decode_string(r"caf\S\i") == "café" and decode_string(r"\X\E9t\X\E9") == "été"
    assert decode_string(r"a\\b") == "a\\b" and decode_string(r"\X4\0001F600\X0\!") == "😀!"
    assert decode_string(r"\PA\x") == "x" and decode_string("plain") == "plain"
    assert parse_record(r"PRODUCT('Ger\X2\00E4\X0\t','it''s','',(#1))")["PRODUCT"][:2] == ("Gerät", "it's")


def test_product_names_read_as_the_file_encodes_them_not_as_occt_decodes_them(tmp_path):
    """Raw Latin-1 bytes in a name (OCCT reads them as UTF-8 and garbles them) and the
    \\X\\, \\S\\ and \\X2\\ escapes: the bodies' names and the CLI's lines carry the decoded text."""
    data = BOX.read_bytes().replace(b"PRODUCT('box (build123d twin)','box (build123d twin)'",
                                    b"PRODUCT('bo\\X\\EEte','caf\\S\\i \xe9t\xe9 \\X2\\03A9\\X0\\'")
    path = tmp_path / "names.step"
    path.write_bytes(data)
    model = pg.load_step(path)
    assert {b.product for b in model.bodies} == {"café été Ω"}
    res = _cli("props", str(path), "--json")
    assert res.returncode in (0, 1), res.stderr
    assert "café été Ω" in json.dumps(json.loads(res.stdout), ensure_ascii=False)


def test_a_malformed_property_entity_is_a_typed_refusal_naming_it(tmp_path):
    bad = _mutate(BEAM, tmp_path / "mal.step", r"PROPERTY_DEFINITION_REPRESENTATION\(#(\d+),#(\d+)\)",
                  r"PROPERTY_DEFINITION_REPRESENTATION(#\1)")
    _one_line(_cli("props", bad), "mal.step", "PROPERTY_DEFINITION_REPRESENTATION", "entity #")


def test_the_area_estimate_holds_on_a_polygon_of_fifty_thousand_segments():
    """The exact area of the points (rational shoelace) against ours and our estimate: the sum
    over many pieces is taken exactly, so only each piece's own rounding is left (the estimate
    understated 3× at 100,000 segments with plain summation)."""
    from fractions import Fraction

    import numpy as np

    from propgeo_occ.sections.properties import section_properties

    n = 50000
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    r = 1 + 0.01 * np.random.default_rng(1).random(n)
    pts = np.c_[37.3 * r * np.cos(t) + 5, 37.3 * r * np.sin(t) - 2]
    sec = pg.Section.from_dict({"points": pts.tolist(), "segments": [[k + 1, (k + 1) % n + 1, 0.0] for k in range(n)]})
    p = section_properties(pg.PlaneFigure.from_section(sec))
    q = [(Fraction(x), Fraction(y)) for x, y in pts]
    exact = float(sum(q[k][0] * q[(k + 1) % n][1] - q[(k + 1) % n][0] * q[k][1] for k in range(n)) / 2)
    assert abs(p.area - exact) <= p.errors["area"]
    assert p.errors["area"] <= 1e-13 * exact  # and not so wide that it hides anything


def test_a_syntax_error_in_the_data_section_is_refused(tmp_path):
    """A ';' inside an instance cuts it, with its parameter list still open. OCCT's parser
    recovers and reads on; we refuse the file, naming where (a number printed is a number
    computed)."""
    text = BOX.read_text(encoding="latin-1")
    i = text.index("CARTESIAN_POINT(")
    bad = tmp_path / "syntax.step"
    bad.write_text(text[:i] + "CARTESIAN_POINT((( ,,;" + text[i + 16:], encoding="latin-1")
    _one_line(_cli("props", bad), "syntax.step", "ends with a parameter list still open")


def test_the_validate_summary_names_the_files_behind_each_failing_verdict(tmp_path, capsys):
    bad = _mutate(BEAM, tmp_path / "vol0.step", r"VOLUME_MEASURE\(\s*[-+0-9.Ee]+\s*\)", "VOLUME_MEASURE(0.)")
    junk = tmp_path / "junk.step"
    junk.write_text("not a step file\n")
    assert main(["validate", str(bad), str(BOX), str(junk), "--report", str(tmp_path / "r"), "--quiet"]) == 2
    out = capsys.readouterr().out
    assert "  file differs: vol0.step" in out and "  bad input: junk.step" in out and "box_twin" not in out.split("\n", 2)[2]
    assert "vol0.step (its volume of 'c_beam (build123d twin)' differs" in out  # what differs, not only where
    copies = [bad.parent / f"v{k}.step" for k in range(7)]
    for c in copies:
        c.write_bytes(bad.read_bytes() + f"/* copy {c.name} */\n".encode())
    main(["validate", *map(str, copies), "--report", str(tmp_path / "r2"), "--quiet", "--no-mesh", "--no-thumbnails"])
    line = next(l for l in capsys.readouterr().out.splitlines() if l.startswith("  file differs:"))
    assert line.count("(its volume") == 5 and line.endswith("and 2 more (all in the report)")
