"""The per-face cross-check (``props --faces``): each face's RIM area and estimate against OCCT's
at eps 1e-12 and at its default, with the cause of a disagreement named from measured facts."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("OCP")

from propgeo_occ.analysis.faces import face_checks  # noqa: E402
from propgeo_occ.occ.step_read import _bodies_of  # noqa: E402

from occ_builders import square_with_a_pcurve_gap  # noqa: E402

REF = Path(__file__).resolve().parents[2] / "reference"


def _body(shape, name="part"):
    out = []
    _bodies_of(shape, name, out)
    return out[0]


@pytest.mark.parametrize("delta", [1e-6, 1e-4, 1e-3])
def test_p_curves_that_miss_at_vertices_are_named_and_the_estimate_carries_them(delta):
    (c,) = face_checks(_body(square_with_a_pcurve_gap(delta)))
    assert c.rim == pytest.approx(1 + delta, rel=1e-13)  # the loop closed by straight pieces
    assert c.gap == pytest.approx(delta, rel=1e-9)
    assert "miss each other at a vertex by up to" in c.cause and "OCCT integrates it open" in c.cause
    # OCCT integrates the open loop (1 here); the file leaves the area undefined by about δ,
    # and the estimate carries that: it covers OCCT, and the straight-closed region
    assert c.difference == pytest.approx(delta, rel=1e-6)
    assert c.covered and c.rim_error <= 10 * delta


def test_an_exact_file_has_no_face_to_explain(tmp_path):
    from propgeo_occ import load_step

    (body,) = load_step(REF / "c_beam_twin.step").bodies
    checks = face_checks(body)
    assert len(checks) == len(body.faces)
    assert not [c for c in checks if c.cause]
    assert all(c.difference <= 1e-12 * c.rim for c in checks)


def test_props_faces_reports_every_face_and_the_causes(tmp_path):
    from propgeo_occ.occ.step_io import write_step

    path = write_step(square_with_a_pcurve_gap(1e-4), tmp_path / "gap.step")
    res = subprocess.run([sys.executable, "-m", "propgeo_occ.cli", "props", str(path), "--faces", "--json"],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    (solid,) = json.loads(res.stdout)["solids"]
    (check,) = solid["face_checks"]
    assert set(check) >= {"rim", "rim_error", "occt_tight", "occt_default", "gap", "cause", "covered", "difference"}
    text = subprocess.run([sys.executable, "-m", "propgeo_occ.cli", "props", str(path), "--faces"],
                          capture_output=True, text=True, timeout=120).stdout
    assert "1 checked against OCCT" in text
