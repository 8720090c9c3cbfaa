"""The walk of ``propgeo props FILE`` (scripts/walk.py): load → analyse → references → judge →
render, each room once, whatever the number of bodies (one body and an 18-solid assembly)."""

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _walk():
    spec = importlib.util.spec_from_file_location("walk", ROOT / "scripts" / "walk.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("name", ["c_beam", "as1"])
def test_props_walks_load_analyse_judge_render_without_a_return(name, corpus):
    path = ROOT / "examples" / "c_beam.step" if name == "c_beam" else corpus / "as1-oc-214.stp"
    w = _walk()
    stays = w.walk(str(path))
    assert stays == ["occ.load", "occ.body_facts", "properties.mass", "analysis.references", "analysis.mass_report",
                     "analysis.matching", "analysis.verdicts", "render.console"]
    assert w.figures(stays)["returns"] == 0
