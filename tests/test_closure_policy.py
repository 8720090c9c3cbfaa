"""One closure policy for the API and the CLI, tested on parts with injected gaps of known size:
a face of a STEP file moved off its edges by δ (the file then holds together only to its
tolerance). The CAD system's part is the unmoved one, so its closed form is the truth that the
estimate must cover; OCCT reads the same moved face, so our estimate must cover it too."""

import math
import re
from pathlib import Path

import pytest

import propgeo_occ as pg
from propgeo_occ.analysis.files import analyse_step
from propgeo_occ.errors import NotClosedError
from propgeo_occ.occ.gprop import occ_mass_properties

REF = Path(__file__).resolve().parent.parent / "reference"
BOX = {"volume": 30.0, "area": 2 * (3 * 2 + 3 * 5 + 2 * 5)}  # 3 × 2 × 5
CYL = {"volume": math.pi * 4 * 5, "area": 2 * math.pi * 2 * 5 + 2 * math.pi * 4}  # r 2, h 5


def _mutated(tmp_path, name, old, new):
    text = (REF / name).read_text()
    assert old in text
    p = tmp_path / f"gap_{name}"
    p.write_text(text.replace(old, new))
    return p


def _moved_plane(tmp_path, delta):
    """box_twin.step with its y = 0 face (plane #181 through (6, 0, 0)) moved out to y = δ."""
    return _mutated(tmp_path, "box_twin.step", "#183 = CARTESIAN_POINT('',(6.,0.,0.));",
                    f"#183 = CARTESIAN_POINT('',(6.,{delta:.17E},0.));")


def _fattened_cylinder(tmp_path, delta):
    """cylinder_twin.step with its lateral surface's radius 2 → 2 + δ (the circles stay)."""
    return _mutated(tmp_path, "cylinder_twin.step", "#31 = CYLINDRICAL_SURFACE('',#32,2.);",
                    f"#31 = CYLINDRICAL_SURFACE('',#32,{2 + delta:.17E});")


CASES = [(_moved_plane, BOX), (_fattened_cylinder, CYL)]


@pytest.mark.parametrize("delta", [1e-6, 1e-5, 1e-4, 1e-3])
@pytest.mark.parametrize("make, truth", CASES, ids=["box, plane moved", "cylinder, radius grown"])
def test_a_gap_within_the_file_precision_gets_every_property_and_an_honest_estimate(tmp_path, make, truth, delta):
    path = make(tmp_path, delta)
    (solid,) = pg.load_step(path).solids()
    p = pg.mass_properties(solid)  # never raises: the file is closed to its precision
    assert solid.precision >= 0.5 * delta  # OCCT's edge tolerances grew to hold the gap
    for q in ("volume", "area"):
        err = getattr(p.error, q)
        # the CAD system's part (the unmoved face) and OCCT's reading of the moved one
        assert abs(getattr(p, q) - truth[q]) <= err, (q, getattr(p, q) - truth[q], err)
        occ = getattr(occ_mass_properties(pg.load_step(path).bodies[0].shape, eps=1e-12), q)
        assert abs(getattr(p, q) - occ) <= err, (q, getattr(p, q) - occ, err)
        assert err <= 1e3 * delta * truth[q]  # and still useful: about the gap's own size
    notes = " ".join(p.notes)
    assert re.search(r"closed to \S+ of its area \(file precision \S+", notes), notes
    # the same numbers through ``propgeo props`` (one policy)
    (body,) = analyse_step(path).bodies
    assert body.rim.volume == p.volume and body.rim.error.volume == p.error.volume
    assert any("closed to" in d for d in body.diagnostics)


def test_exact_files_keep_a_round_off_estimate():
    (solid,) = pg.load_step(REF / "box_twin.step").solids()
    p = pg.mass_properties(solid)
    assert not p.notes and p.error.volume <= 1e-12 * p.volume and p.error.tolerance_volume <= 1e-12 * p.volume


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
