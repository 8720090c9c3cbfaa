"""The cadquery benchmark's plugin (scripts/cadquery_answered.py) on a small test file of our own:
``Shape.Volume``, ``Area`` and ``Center`` are answered by propgeo (a test asserting our closed form
passes, one asserting OCCT's default-rule error on a spline fails), every call is recorded with
OCCT's answer beside ours, and a call beyond our estimate gets the referee's ruling."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("cadquery")
pytestmark = pytest.mark.full  # the cadquery harness's smoke run: `python -m pytest -m full` (.ci/run)

SCRIPTS = Path(__file__).resolve().parents[2] / "scripts"

TESTS = '''
import math
import cadquery as cq


def test_box():
    box = cq.Workplane().box(1, 2, 3).val()
    assert box.Volume() == 6.0 and box.Area() == 22.0 and abs(box.Center().z) <= 1e-15


def test_face_volume_is_its_area_as_cadquery_defines_it():
    face = cq.Workplane().box(1, 2, 3).faces(">Z").val()
    assert abs(face.Volume() - 2.0) < 1e-14


def test_an_extruded_spline_is_its_cap_times_its_height():
    pts = [(0, 0), (2, 1), (3, 3), (1, 4), (-1, 2)]
    solid = cq.Workplane().spline(pts, periodic=True).close().extrude(2.0).val()
    cap = solid.faces("<Z")
    assert abs(solid.Volume() - 2.0 * cap.Area()) <= 1e-13 * solid.Volume()
'''


def _run(tmp_path, mode: str):
    record = tmp_path / f"calls-{mode}.jsonl"
    env = dict(os.environ, PYTHONPATH=str(SCRIPTS), PROPGEO_CQ_RECORD=str(record), PROPGEO_CQ_MODE=mode)
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-p", "cadquery_answered",
                        "-n", "0", "-o", "addopts=", "test_small.py"], cwd=tmp_path, env=env, capture_output=True,
                       text=True, timeout=600)
    return r, record


def test_the_plugin_answers_with_ours_and_records_both(tmp_path):
    (tmp_path / "test_small.py").write_text(TESTS)
    observed, _ = _run(tmp_path, "observe")  # OCCT's own answers: its default rule misses the exact relation
    assert observed.returncode == 1 and "FAILED test_small.py::test_an_extruded_spline_is_its_cap" in observed.stdout
    r, record = _run(tmp_path, "answer")
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
    rows = [json.loads(line) for line in record.read_text().splitlines()]
    methods = {(row["test"].split("::")[-1], row["method"]) for row in rows}
    assert ("test_box", "Volume") in methods and ("test_box", "Area") in methods and ("test_box", "Center") in methods
    for row in rows:
        assert row["refused"] is None and row["occt_s"] >= 0 and row["ours_s"] > 0
        assert "estimate" in row and "size" in row
    spline = [row for row in rows if row["test"].endswith("test_an_extruded_spline_is_its_cap_times_its_height")]
    assert spline and all(isinstance(row["ours"], float) for row in spline)
    for row in rows:
        if "referee" in row:  # beyond our estimate: a ruling with its opinions
            assert row["referee"]["side"] in ("ours", "theirs", "neither", "undecided")
