"""Verdicts are made in one place (analysis/verdicts.py) from the typed reports: ``props`` and
``validate`` give the same ones."""

import json
import re
from pathlib import Path

import pytest

from propgeo_occ.analysis.files import analyse_step
from propgeo_occ.analysis.reports import Verdict
from propgeo_occ.batch.task import process_file
from propgeo_occ.cli import main

BEAM = Path(__file__).resolve().parents[2] / "examples" / "c_beam.step"


def _volume_changed(tmp_path, factor: float) -> Path:
    text = BEAM.read_text(encoding="latin-1")
    m = re.search(r"VOLUME_MEASURE\(\s*([-+0-9.Ee]+)\s*\)", text)
    new = text[:m.start(1)] + repr(float(m.group(1)) * factor) + text[m.end(1):]
    path = tmp_path / f"beam_{factor}.step"
    path.write_text(new, encoding="latin-1")
    return path


@pytest.mark.parametrize("factor,expected", [(1.0, Verdict.PASS), (1.001, Verdict.FILE_DIFFERS)])
def test_props_and_validate_give_the_same_verdicts(tmp_path, capsys, factor, expected):
    path = _volume_changed(tmp_path, factor)
    report = analyse_step(path)
    assert report.verdict is expected and all(b.verdict is Verdict.PASS for b in report.bodies)
    record = process_file(str(path), {"mesh": False, "thumbnails": False})
    assert record["verdict"] == str(expected)
    assert [s["verdict"] for s in record["report"]["solids"]] == [str(b.verdict) for b in report.bodies]
    assert main(["props", str(path), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["verdict"] == str(expected) and data["solids"][0]["verdict"] == "pass"
    assert main(["props", str(path)]) == 0
    assert f"  verdict: {expected}" in capsys.readouterr().out


def test_one_engine_gives_no_verdict(capsys):
    report = analyse_step(BEAM, engine="rim")
    assert report.verdict is None and all(b.verdict is None for b in report.bodies)
    assert main(["props", str(BEAM), "--engine", "rim", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert "verdict" not in data and "verdict" not in data["solids"][0]


# --- the file's precision and the referee ----------------------------------------------------------


def _file(tmp_path, shape, name: str) -> Path:
    from propgeo_occ.occ.step_io import write_step

    return write_step(shape, tmp_path / f"{name}.step")


def test_a_difference_inside_the_files_precision_is_a_pass_that_says_so(tmp_path):
    """A box whose top face lies 0.05 above its side faces' edges (tolerance 0.1): OCCT integrates
    the faces open, 3e-3 from the closed solid, inside the band; the verdict names it."""
    from occ_builders import leaky_box

    report = analyse_step(_file(tmp_path, leaky_box(0.05, "top"), "lifted"))
    (body,) = report.bodies
    assert body.verdict is Verdict.WITHIN_PRECISION and not body.verdict.is_failure
    assert "inside the file's precision band" in body.reason and "OCCT integrates the faces open" in body.reason
    assert report.verdict is Verdict.WITHIN_PRECISION


def _judged_with(body_report, body, **rim_changes):
    """The references stage (what OCCT adds: its tight eps, the referee) and the judge, on a
    report whose RIM result is changed as given."""
    import dataclasses

    from propgeo_occ.analysis.references import referenced
    from propgeo_occ.analysis.verdicts import judge_body

    rim = dataclasses.replace(body_report.rim, **rim_changes)
    (rep,) = referenced([(body, dataclasses.replace(body_report, rim=rim, verdict=None, reason=""))], 1.0)
    return judge_body(rep, body, 1.0)


def test_a_disagreement_the_referee_does_not_confirm_is_uncertain_never_differs(tmp_path):
    """Our volume made 1 % too large (as a wrong conversion would): OCCT, at both eps, and the
    referee agree with each other, so ours is not certified: 'uncertain', our estimate widened
    to cover the referee, the referee's opinion in the report."""
    import propgeo_occ as pg
    from propgeo_occ.analysis.files import analyse_body

    model = pg.load_step(BEAM)
    (body,) = model.bodies
    good = analyse_body(body, eps=1e-9, engines=("rim", "occt"), f=1.0)
    bad = _judged_with(good, body, volume=good.rim.volume * 1.01)
    assert bad.verdict is Verdict.UNCERTAIN and bad.verdict.is_failure
    assert "sides with OCCT" in bad.reason and "not certified" in bad.reason
    assert bad.rim.error.volume >= 0.01 * good.rim.volume * 0.99
    assert bad.referee.side == "theirs" and bad.to_dict()["referee"]["what"] == "Volume"


def test_a_disagreement_the_referee_sides_with_us_on_is_differs(tmp_path, monkeypatch):
    """OCCT's answers made 1 % too small at every eps (as its rule is on offset plates): the
    referee (a tessellation) sides with RIM, so the verdict is 'differs', with OCCT off."""
    import dataclasses

    import propgeo_occ as pg
    from propgeo_occ.analysis import files
    from propgeo_occ.occ import gprop

    real = gprop.occ_mass_properties

    def off(shape, eps=None, **kw):
        p = real(shape, eps=eps, **kw) if eps is not None else real(shape, **kw)
        return dataclasses.replace(p, volume=0.99 * p.volume)

    monkeypatch.setattr(gprop, "occ_mass_properties", off)
    model = pg.load_step(BEAM)
    (body,) = model.bodies
    rep = files.analyse_body(body, eps=1e-9, engines=("rim", "occt"), f=1.0)
    rep = dataclasses.replace(rep, occt_adaptive=dataclasses.replace(rep.occt_adaptive, volume=0.99 * rep.occt_adaptive.volume),
                              occt_default=dataclasses.replace(rep.occt_default, volume=0.99 * rep.occt_default.volume))
    judged = _judged_with(rep, body)
    assert judged.verdict is Verdict.DIFFERS and "sides with RIM: OCCT's volume is off" in judged.reason
