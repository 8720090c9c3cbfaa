"""The propgeo command line: output forms, bad input (exit 2, one line, no traceback), validate."""

import json
import subprocess
import sys

import pytest

from propgeo_occ.cli import main
from propgeo_occ.suite.cases import c_beam_section

SQUARE = {"points": [[0, 0], [2, 0], [2, 2], [0, 2]], "segments": [[1, 2, 0], [2, 3, 0], [3, 4, 0], [4, 1, 0]]}


def _write(tmp_path, name, data):
    p = tmp_path / name
    p.write_text(data if isinstance(data, str) else json.dumps(data))
    return str(p)


def _run(*args):
    """Run the installed CLI in a subprocess, as a user would."""
    return subprocess.run([sys.executable, "-m", "propgeo_occ.cli", *args], capture_output=True, text=True)


def test_extrude_json(tmp_path, capsys):
    path = _write(tmp_path, "c.json", c_beam_section().to_dict())
    assert main(["extrude", path, "--length", "10", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"volume", "area", "centroid", "inertia", "principal_moments", "principal_axes", "error"}
    assert out["volume"] == pytest.approx(102.5106186954104, rel=1e-13)
    assert out["centroid"][0] == pytest.approx(-0.0623153007097526, rel=1e-12)
    assert out["error"]["volume"] < 1e-11


def test_revolve_table(tmp_path, capsys):
    path = _write(tmp_path, "sq.json", SQUARE)
    assert main(["revolve", path, "--axis", "-1", "0", "0", "1", "--angle", "90"]) == 0
    out = capsys.readouterr().out
    assert "volume" in out and "principal moments" in out


def _bad_inputs(tmp_path):
    typo = c_beam_section().to_dict()
    typo["points"][25] = [2.7, 1.7]
    open_loop = {"points": SQUARE["points"], "segments": SQUARE["segments"][:3]}
    crossing = {"points": [[0, 0], [2, 0], [0, 2], [2, 2]], "segments": SQUARE["segments"]}
    three = {"points": SQUARE["points"] + [[3, 1]], "segments": SQUARE["segments"] + [[2, 5, 0], [5, 2, 0.0]]}
    zero = {"points": [[0, 0], [0, 0], [2, 2], [0, 2]], "segments": SQUARE["segments"]}
    nan = '{"points": [[0, 0], [2, NaN], [2, 2], [0, 2]], "segments": [[1, 2, 0], [2, 3, 0], [3, 4, 0], [4, 1, 0]]}'
    overlap = {"points": SQUARE["points"] + [[1, 1], [3, 1], [3, 3], [1, 3]],
               "segments": SQUARE["segments"] + [[5, 6, 0], [6, 7, 0], [7, 8, 0], [8, 5, 0]]}
    return [
        (["extrude", _write(tmp_path, "typo.json", typo), "--length", "10"], "segment 26 (P26-P27)"),
        (["extrude", _write(tmp_path, "open.json", open_loop), "--length", "1"], "open loop"),
        (["extrude", _write(tmp_path, "cross.json", crossing), "--length", "1"], "self-intersection"),
        (["extrude", _write(tmp_path, "three.json", three), "--length", "1"], "used by 4 segments"),
        (["extrude", _write(tmp_path, "zero.json", zero), "--length", "1"], "zero length"),
        (["extrude", _write(tmp_path, "nan.json", nan), "--length", "1"], "not finite"),
        (["extrude", _write(tmp_path, "ovl.json", overlap), "--length", "1"], "overlapping loops"),
        (["extrude", _write(tmp_path, "garbage.json", "{oops"), "--length", "1"], "not valid JSON"),
        (["extrude", str(tmp_path / "missing.json"), "--length", "1"], "cannot read section file"),
        (["extrude", _write(tmp_path, "sq.json", SQUARE), "--length", "-2"], "'-2' must be positive"),
        (["revolve", _write(tmp_path, "sq2.json", SQUARE), "--axis", "1", "0", "0", "1"], "crosses the revolution axis"),
        (["extrude", _write(tmp_path, "sq3.json", SQUARE)], "--length"),
        (["extrude", _write(tmp_path, "sq4.json", SQUARE), "--length", "abc"], "'abc' is not a number"),
    ]


def test_bad_input_exits_2_with_one_line(tmp_path):
    for args, expected in _bad_inputs(tmp_path):
        res = _run(*args)
        assert res.returncode == 2, (args, res.stderr)
        lines = res.stderr.strip().splitlines()
        assert len(lines) == 1, res.stderr
        assert expected in lines[0], (expected, lines[0])
        assert "Traceback" not in res.stderr and res.stdout == ""


def test_validate_writes_report_and_passes(tmp_path, capsys):
    out = tmp_path / "rep"
    assert main(["validate", "--report", str(out), "--eps", "1e-9"]) == 0
    text = capsys.readouterr().out
    assert "13 of 13 cases pass: RIM within 1e-13 of the closed form" in text
    data = json.loads((out / "report.json").read_text())
    assert {c["name"] for c in data["cases"]} >= {"c_beam", "wheel", "sphere", "torus", "cone", "ipe200"}
    assert all(c["verdict"] == "pass" for c in data["cases"])
    for c in data["cases"]:
        assert set(c["engines"]) == {"rim", "occt_default", "occt_adaptive", "occt_nurbs_default", "occt_nurbs_adaptive"}
    cyl = next(c for c in data["cases"] if c["name"] == "cylinder")
    assert cyl["errors"]["occt_nurbs_default"]["volume"] > 1e-4  # shown, not hidden
    md = (out / "report.md").read_text()
    assert "| c_beam |" in md and "| volume | 102.51061869541 |" in md
    assert (out / "step" / "c_beam.step").exists() and (out / "step" / "c_beam_twin.step").exists()
    assert not [p.name for p in out.rglob(".*")]  # no temp files left


def test_validate_rejects_a_non_adaptive_eps(capsys):
    res = _run("validate", "--no-report", "--eps", "0.01")
    assert res.returncode == 2 and "--eps" in res.stderr and "Traceback" not in res.stderr


def test_extrude_writes_step(tmp_path):
    path = _write(tmp_path, "c.json", c_beam_section().to_dict())
    out = tmp_path / "beam.step"
    res = _run("extrude", path, "--length", "10", "--step", str(out), "--step-units", "in", "--json")
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["volume"] == pytest.approx(102.5106186954104, rel=1e-13)
    text = out.read_text()
    assert "geometric validation property" in text and "CONVERSION_BASED_UNIT('INCH'" in text


def test_occt_console_is_kept_off_the_terminal_and_shown_with_debug(tmp_path, capfd, monkeypatch):
    """OCCT's own console text (the STEP parser's coloured '**** ERR StepFile' lines) is
    captured, its reason read back for our one line, and shown only with --debug."""
    import os

    from propgeo_occ.occ.step_io import quiet_occt

    monkeypatch.delenv("PROPGEO_DEBUG", raising=False)
    with quiet_occt() as console:
        os.write(1, b"\x1b[31;1m**** ERR StepFile : Undefined Parsing: Line 7: Incorrect syntax ****\x1b[0m\n")
        os.write(2, b"more on stderr\n")
    out = capfd.readouterr()
    assert "StepFile" not in out.out + out.err
    assert console.reason() == "Undefined Parsing: Line 7: Incorrect syntax"
    monkeypatch.setenv("PROPGEO_DEBUG", "1")
    with quiet_occt():
        os.write(1, b"**** ERR StepFile : x ****\n")
    assert "OCCT said" in capfd.readouterr().err
    # a syntax error: one line naming the entity, no OCCT text, no colour codes
    bad = tmp_path / "bad.step"
    bad.write_text("ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION(('x'),'2;1');\nENDSEC;\nDATA;\n"
                   "#1=CARTESIAN_POINT('',(0.,0.,0.);\n#2=FOO(#1);\nENDSEC;\nEND-ISO-10303-21;\n")
    r = _run("props", str(bad))
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.count("\n") == 1 and "#1" in r.stderr and "\x1b" not in r.stderr and "****" not in r.stderr
