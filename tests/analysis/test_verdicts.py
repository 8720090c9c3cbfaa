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
