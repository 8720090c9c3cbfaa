"""Bad input gets one named line and exit 2, quickly: numbers OCCT would loop on, duplicate ids,
files that are not regular, JSON with strings for numbers or in the wrong encoding, bad option
values, loops touching at a vertex, and inputs large enough to have needed n² memory."""

import json
import os
import resource
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from propgeo_occ import Section, SectionError
from propgeo_occ.sections.figure import chain_curves
from propgeo_occ.nurbs import make_line

STEP = Path(__file__).resolve().parents[2] / "reference" / "box_twin.step"  # a valid file to mutate
SQUARE = {"points": [[0, 0], [1, 0], [1, 1], [0, 1]], "segments": [[1, 2, 0], [2, 3, 0], [3, 4, 0], [4, 1, 0]]}


def _run(*args, timeout=60):
    return subprocess.run([sys.executable, "-m", "propgeo_occ.cli", *args], capture_output=True, text=True, timeout=timeout)


def _one_line(res, *words):
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in res.stderr, res.stderr
    for w in words:
        assert w in lines[0], lines[0]


def _mutated(tmp_path, name, old, new):
    text = STEP.read_text(encoding="latin-1")
    assert old in text
    p = tmp_path / name
    p.write_text(text.replace(old, new, 1), encoding="latin-1")
    return p


@pytest.mark.parametrize("bad", ["NAN", "1.E999", "-INF", "1" * 5000 + ".0"], ids=["nan", "overflow", "inf", "5000 digits"])
def test_bad_reals_are_refused_before_occt(tmp_path, bad):
    text = STEP.read_text(encoding="latin-1")
    line = next(line for line in text.splitlines() if "CARTESIAN_POINT(" in line and "(3.," in line)
    ident = line.split("=")[0].strip()
    path = _mutated(tmp_path, "bad.step", line, line.replace("(3.,", f"({bad},", 1))
    for args in (["props", str(path)], ["section", str(path), "--face", "1"]):
        # the hang check: a generous bound (OCCT alone spun > 300 s on these); speed is bench.py's
        res = _run(*args, timeout=240)
        _one_line(res, f"entity {ident}", "not a finite")


def test_a_duplicate_entity_id_is_named(tmp_path):
    text = STEP.read_text(encoding="latin-1")
    line = next(line for line in text.splitlines() if line.startswith("#") and "CARTESIAN_POINT(" in line)
    path = _mutated(tmp_path, "dup.step", line, line + "\n" + line)
    _one_line(_run("props", str(path)), line.split("=")[0].strip(), "defined twice")


def test_files_that_are_not_regular_are_refused(tmp_path):
    fifo = tmp_path / "pipe.step"
    os.mkfifo(fifo)
    _one_line(_run("props", str(fifo), timeout=20), "not a regular file")
    json_fifo = tmp_path / "pipe.json"
    os.mkfifo(json_fifo)
    _one_line(_run("extrude", str(json_fifo), "--length", "1", timeout=20), "not a regular file")
    _one_line(_run("section", str(tmp_path), timeout=20))


@pytest.mark.parametrize("content, word", [
    (json.dumps({**SQUARE, "points": [["0", 0], [1, 0], [1, 1], [0, 1]]}), "is not a number"),
    (json.dumps({**SQUARE, "points": [[True, 0], [1, 0], [1, 1], [0, 1]]}), "is not a number"),
    (json.dumps({**SQUARE, "segments": [[1, 2.5, 0], [2, 3, 0], [3, 4, 0], [4, 1, 0]]}), "integer point number"),
    (json.dumps({**SQUARE, "units": "furlong"}), '"units" must be one of'),
    ("[" * 100000 + "]" * 100000, "nested too deeply"),
], ids=["string", "bool", "float index", "units", "deep"])
def test_section_json_is_strict(tmp_path, content, word):
    p = tmp_path / "s.json"
    p.write_text(content)
    _one_line(_run("extrude", str(p), "--length", "1"), word)


@pytest.mark.parametrize("data", [json.dumps(SQUARE).encode("utf-16"), bytes(range(256)) * 8], ids=["utf-16", "binary"])
def test_section_json_in_another_encoding_is_bad_input(tmp_path, data):
    p = tmp_path / "s.json"
    p.write_bytes(data)
    _one_line(_run("section", str(p)), "not UTF-8")


@pytest.mark.parametrize("args, word", [
    (["props", "x.step", "--eps", "0"], "(0, 1e-3)"), (["props", "x.step", "--eps", "nan"], "not finite"),
    (["section", "x.dxf", "--tol", "-1"], "must be positive"), (["section", "x.dxf", "--tol", "inf"], "not finite"),
    (["section", "x.dxf", "--tol", "nan"], "not finite"), (["props", "x.step", "--units", "furlong"], "invalid choice"),
    (["validate", "--timeout", "inf"], "not finite"), (["validate", "--max-memory", "0"], "must be positive"),
    (["validate", "--max-memory", "-1"], "must be positive"), (["extrude", "a.json", "--length", "0"], "must be positive"),
    (["revolve", "a.json", "--axis", "0", "0", "1", "0", "--angle", "400"], "(0, 360]"),
])
def test_option_values_are_checked(args, word):
    _one_line(_run(*args), word)


def test_loops_touching_at_one_vertex_are_rejected():
    pts = [[0, 0], [1, 0], [1, 1], [0, 1], [1, 1.0], [2, 1], [2, 2], [1, 2]]
    segs = [[1, 2, 0], [2, 3, 0], [3, 4, 0], [4, 1, 0], [5, 6, 0], [6, 7, 0], [7, 8, 0], [8, 5, 0]]
    with pytest.raises(SectionError, match=r"meet at \(1, 1\)"):
        Section.from_table(pts, segs)
    # one loop touching itself at a vertex (a figure eight through one point)
    pts = [[0, 0], [1, 0], [1, 1], [2, 1], [2, 2], [1, 2], [1, 1.0], [0, 1]]
    segs = [[k, k % 8 + 1, 0] for k in range(1, 9)]
    with pytest.raises(SectionError, match="self-intersection"):
        Section.from_table(pts, segs)


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def test_a_hundred_thousand_segments_need_no_quadratic_memory():
    n = 100_000
    ang = np.linspace(0, 2 * np.pi, n, endpoint=False)
    r = 10 + 0.5 * np.sin(37 * ang)
    pts = np.column_stack([r * np.cos(ang), r * np.sin(ang)])
    segs = [[i + 1, (i + 1) % n + 1, 0] for i in range(n)]
    before = _peak_mb()
    sec = Section.from_table(pts, segs)
    assert len(sec.loops) == 1
    assert _peak_mb() - before < 500  # a dense n² contact matrix would need 10^10 booleans


def test_twenty_thousand_drawing_curves_chain_without_quadratic_memory():
    n = 20_000
    ang = np.linspace(0, 2 * np.pi, n + 1)
    pts = np.column_stack([np.cos(ang), np.sin(ang)]) * 100
    curves = [make_line(pts[i], pts[i + 1]) for i in range(n)]
    before = _peak_mb()
    loops, names = chain_curves(curves, [f"LINE #{i}" for i in range(n)], 1e-9)
    assert len(loops) == 1 and len(loops[0]) == n
    assert _peak_mb() - before < 500


def test_json_output_stays_clean_when_occt_complains(tmp_path):
    text = STEP.read_text(encoding="latin-1")
    i = text.rindex("ENDSEC;")
    p = tmp_path / "noendsec.step"
    p.write_text(text[:i] + text[i + 7:], encoding="latin-1")  # OCCT's parser would print a syntax error
    res = _run("props", str(p), "--json")
    assert res.returncode == 2
    data = json.loads(res.stdout)  # nothing but the JSON on stdout
    assert data["file"] == str(p) and "no ENDSEC" in data["error"]


def test_props_with_the_occt_engine_reports_occt_values(tmp_path):
    res = _run("props", str(STEP), "--engine", "occt", "--json")
    assert res.returncode == 0, res.stderr
    rep = json.loads(res.stdout)
    assert rep["total"]["volume"] == pytest.approx(30.0, rel=1e-12)  # the box twin: 3 × 2 × 5
    assert all(v["occt_rel_diff"] < 1e-10 for v in rep["validation_properties"] if v["kind"] != "centroid")
    text = _run("props", str(STEP), "--engine", "occt").stdout
    assert "(open)" not in text and "not matched" not in text and "OCCT adaptive" in text
