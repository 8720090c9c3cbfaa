"""The walk of ``propgeo props FILE`` (scripts/walk.py): load → analyse → references → judge →
render, each room once, whatever the number of bodies (one body and an 18-solid assembly)."""

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
AS1 = ROOT.parent / "shared" / "corpus" / "as1-oc-214.stp"


def _walk():
    spec = importlib.util.spec_from_file_location("walk", ROOT / "scripts" / "walk.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("path", [ROOT / "examples" / "c_beam.step", AS1], ids=["c_beam", "as1"])
def test_props_walks_load_analyse_judge_render_without_a_return(path):
    if not path.exists():
        pytest.skip(f"{path.name} is not here (the corpus is beside the repository)")
    w = _walk()
    stays = w.walk(str(path))
    assert stays == ["occ.load", "occ.body_facts", "properties.mass", "analysis.references", "analysis.matching",
                     "analysis.verdicts", "render.console"]
    assert w.figures(stays)["returns"] == 0
