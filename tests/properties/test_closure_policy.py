"""One closure policy for the API and the CLI: exact files keep a round-off estimate, a solid
that cannot be closed gets area only and says why (gaps that can be closed are closed: see
test_watertight.py), and ``props`` applies the same policy as the API."""

import math
from pathlib import Path

import pytest

import propgeo_occ as pg
from propgeo_occ.analysis.files import analyse_step
from propgeo_occ.errors import NotClosedError

REF = Path(__file__).resolve().parents[2] / "reference"
BOX = {"volume": 30.0, "area": 2 * (3 * 2 + 3 * 5 + 2 * 5)}  # 3 × 2 × 5
CYL = {"volume": math.pi * 4 * 5, "area": 2 * math.pi * 2 * 5 + 2 * math.pi * 4}  # r 2, h 5


def test_props_applies_the_api_closure(tmp_path):
    text = (REF / "box_twin.step").read_text().replace("#183 = CARTESIAN_POINT('',(6.,0.,0.));",
                                                       "#183 = CARTESIAN_POINT('',(6.,1.E-04,0.));")
    path = tmp_path / "gap.step"
    path.write_text(text)
    (solid,) = pg.load_step(path).solids()
    p = pg.mass_properties(solid)
    (body,) = analyse_step(path).bodies
    assert body.rim.volume == p.volume and body.rim.error.volume == p.error.volume
    assert any("closed by ribbons" in d for d in body.diagnostics)


def test_exact_files_keep_a_round_off_estimate():
    (solid,) = pg.load_step(REF / "box_twin.step").solids()
    p = pg.mass_properties(solid)
    assert not p.notes and p.error.volume <= 1e-12 * p.volume and p.file_precision.volume <= 1e-12 * p.volume


def test_a_missing_face_gives_area_only_and_says_why(tmp_path):
    # a face of an exact part removed: no tolerance allows that gap, and the volume it leaves is meaningless
    cube = pg.extrude(pg.Section.from_dict({"points": [[0, 0], [1, 0], [1, 1], [0, 1]],
                                            "segments": [[1, 2, 0], [2, 3, 0], [3, 4, 0], [4, 1, 0]]}), 1.0)
    with pytest.raises(NotClosedError, match=r"beyond round-off .*uncertain by \d+%, so it has area only") as exc:
        pg.mass_properties(pg.Solid(cube.faces[1:], "open cube"))
    assert exc.value.gap == pytest.approx(1.0)
    # a rule of the caller's own is still available, stricter or looser; the estimate stays honest
    with pytest.raises(NotClosedError, match="beyond the 0.1 asked for"):
        pg.mass_properties(pg.Solid(cube.faces[1:], "open cube"), closure_tol=0.1)
    p = pg.mass_properties(pg.Solid(cube.faces[1:], "open cube"), closure_tol=0.5)
    assert abs(p.volume - 1.0) <= p.error.volume * (1 + 1e-12)  # the missing face's pyramid: 1/6
    assert any("not closed to its precision" in n for n in p.notes)
