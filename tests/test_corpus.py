"""Every real STEP file of ../shared/corpus: numbers that meet the tolerances, or a named
diagnostic; never a crash, never a silent number."""

import json
from functools import lru_cache
from pathlib import Path

import pytest

from propgeo_occ.errors import PropgeoError
from propgeo_occ.occ.gprop import occ_mass_properties
from propgeo_occ.validate.step_props import analyse_step

CORPUS = Path(__file__).resolve().parents[2] / "shared" / "corpus"
if not CORPUS.is_dir():  # CI lays shared/ beside the clone
    CORPUS = Path(__file__).resolve().parents[1].parent / "shared" / "corpus"
MANIFEST = json.loads((CORPUS / "manifest.json").read_text()) if (CORPUS / "manifest.json").exists() else {"files": []}
FILES = [f["file"] for f in MANIFEST["files"]]
TOL = 1e-7


@lru_cache(maxsize=None)
def _analysis(name):
    try:
        return analyse_step(CORPUS / name, eps=1e-9)
    except PropgeoError as exc:
        return {"error": str(exc)}


def _valid_solid(s) -> bool:
    return s["kind"] in ("solid", "closed shell") and s.get("status") == "ok" and not s.get("diagnostics")


pytestmark = pytest.mark.skipif(not FILES, reason="shared/corpus not found")


@pytest.mark.parametrize("name", FILES)
def test_corpus_file_gives_numbers_or_a_named_diagnostic(name):
    rep = _analysis(name)
    if "error" in rep:
        assert name in rep["error"] and len(rep["error"].splitlines()) == 1
        return
    assert rep["solids"], "a file that reads must list its bodies"
    for s in rep["solids"]:
        if _valid_solid(s):
            assert "rim" in s and s["rim"]["volume"] > 0
        elif s.get("status") == "ok" and s["kind"] in ("open shell", "free faces"):
            assert "no volume" in s["note"] and s["rim_surface"]["area"] > 0
        else:
            assert s.get("diagnostics"), f"{s['name']}: no numbers and no diagnostic"


@pytest.mark.parametrize("name", FILES)
def test_corpus_rim_agrees_with_occt_adaptive(name):
    rep = _analysis(name)
    if "error" in rep:
        pytest.skip(rep["error"])
    checked = 0
    for s in rep["solids"]:
        if not _valid_solid(s) or "comparison" not in s:
            continue
        rim = s["rim"]
        assert rim["error"]["volume"] <= 1e-10 * rim["volume"], f"{s['name']}: RIM's own estimate {rim['error']['volume'] / rim['volume']:.1e}"
        diff = s["comparison"]["occt_adaptive"]
        if max(diff["volume"], diff["area"], diff["centroid"]) > TOL:
            pytest.fail(f"{name} {s['name']}: RIM vs OCCT adaptive (eps 1e-9) {diff}")
        checked += 1
    if not checked:
        pytest.skip("no valid closed solid in this file")


@pytest.mark.parametrize("name", [f["file"] for f in MANIFEST["files"] if f.get("carries_validation_properties")])
def test_corpus_validation_properties_are_reported(name):
    rep = _analysis(name)
    assert "error" not in rep
    rows = rep["validation_properties"]
    assert rows, "the file carries validation properties: they must be read"
    matched = [r for r in rows if "rim_rel_diff" in r]
    assert matched, "at least one property is matched to our value"
    for r in matched:
        assert r["file_value"] is not None and r["rim"] is not None
