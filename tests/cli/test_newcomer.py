"""A newcomer's first hour, on the as1 assembly: every report names its units, no two rows of
any report share a name (instances of one part get their index and their placement), a folder
without STEP files is bad input, and the help of each command says what its exit codes mean."""

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "propgeo_occ.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=600, cwd=cwd)


@pytest.fixture(scope="module")
def as1_reports(tmp_path_factory, corpus):
    out = tmp_path_factory.mktemp("as1")
    r = _cli("validate", corpus / "as1-oc-214.stp", ROOT / "examples" / "c_beam.step", "--out", out, "--no-thumbnails",
             "--no-mesh", "--workers", "1")
    assert r.returncode in (0, 1), r.stderr[-2000:]
    return out


def test_every_report_file_names_its_units(as1_reports):
    md = (as1_reports / "report.md").read_text()
    assert "- units: lengths in mm, areas in mm², volumes in mm³" in md and "RIM volume [mm³]" in md
    html = (as1_reports / "report.html").read_text()
    assert "lengths in mm, areas in mm², volumes in mm³" in html and "volume: RIM · OCCT def. · ad. [mm³]" in html
    head = (as1_reports / "report.csv").read_text().splitlines()[0]
    assert "rim_volume [mm^3]" in head and "rim_area [mm^2]" in head and "position [mm]" in head and ",unit," in head
    report = json.loads((as1_reports / "report.json").read_text())
    assert report["units"]["length"] == "mm" and report["units"]["volume"] == "mm^3" and "mass" in report["units"]


def test_no_two_rows_share_a_name_and_instances_show_their_placement(as1_reports):
    rows = list(csv.DictReader((as1_reports / "report.csv").open()))
    names = [(r["file"], r["solid"]) for r in rows]
    assert len(rows) == 19 and len(set(names)) == len(names)
    bolts = [r for r in rows if r["solid"].startswith("nut-bolt-assembly_1/bolt_1/bolt solid 1")]
    assert sorted(r["solid"][-2:] for r in bolts) == ["#1", "#2"]
    assert len({r["position [mm]"] for r in bolts}) == 2  # told apart by where they are, too
    md_rows = [l for l in (as1_reports / "report.md").read_text().splitlines() if l.startswith("| as1")]
    assert len(md_rows) == 18 and len({l.split("|")[2] for l in md_rows}) == 18


def test_props_text_and_json_name_units_and_instances(corpus):
    r = _cli("props", corpus / "as1-oc-214.stp", "--engine", "rim")
    assert r.returncode == 0, r.stderr
    assert "(lengths in mm (file unit), areas in mm², volumes in mm³)" in r.stdout.splitlines()[0]
    assert "nut-bolt-assembly_1/bolt_1/bolt solid 1 #2  [solid, 7 faces, ok, placed at (" in r.stdout
    j = json.loads(_cli("props", corpus / "as1-oc-214.stp", "--engine", "rim", "--json").stdout)
    assert j["units"]["length"] == "mm" and j["units"]["file_length"] == "mm"
    names = [s["name"] for s in j["solids"]]
    assert len(names) == len(set(names)) == 18 and all("position" in s for s in j["solids"] if "#" in s["name"])


def test_compare_names_every_pair_apart(corpus, tmp_path):
    r = _cli("compare", corpus / "as1-oc-214.stp", corpus / "as1-tu-203.stp", "--json", "--budget", "5")
    assert r.returncode in (0, 1), r.stderr[-2000:]
    pairs = json.loads(r.stdout)["pairs"]
    assert len(pairs) == 18 and len({p["a"] for p in pairs}) == 18 and len({p["b"] for p in pairs}) == 18


def test_a_folder_without_step_files_is_bad_input(tmp_path):
    (tmp_path / "empty").mkdir()
    (tmp_path / "empty" / "notes.txt").write_text("no STEP here")
    r = _cli("validate", tmp_path / "empty", "--out", tmp_path / "report")
    assert r.returncode == 2 and r.stderr.strip().splitlines() == [
        f"propgeo: error: {tmp_path / 'empty'}: no STEP file (*.step, *.stp) under it"]
    assert not (tmp_path / "report").exists()  # nothing written for nothing to do


def test_every_command_explains_itself_and_its_exit_codes():
    for command in ("props", "validate", "compare", "section", "stamp", "extrude", "revolve", "quadrature"):
        r = _cli(command, "--help")
        flat = " ".join(r.stdout.split())
        assert r.returncode == 0 and "Exit codes: 0" in flat and " 2 bad input" in flat, command
        usage, description = r.stdout.split("\n\n")[:2]
        assert description.strip() and not description.lstrip().startswith(("positional", "options")), command


def test_messages_count_right(tmp_path):
    out = tmp_path / "stamped.step"
    r = _cli("stamp", ROOT / "examples" / "c_beam.step", "-o", out, "--replace")
    assert r.returncode == 0 and "1 product stamped" in r.stdout, r.stdout + r.stderr
    from propgeo_occ.text import count

    assert count(1, "body", "bodies") == "1 body" and count(2, "body", "bodies") == "2 bodies" and count(0, "file") == "0 files"
