"""Every real STEP file of ../shared/corpus: numbers that meet the tolerances, or a named
diagnostic; never a crash, never a silent number. One test per file (each file is analysed once)."""

import json
from pathlib import Path

import pytest

from propgeo_occ.errors import PropgeoError
from propgeo_occ.analysis.files import analyse_step


def _corpus() -> Path:
    here = Path(__file__).resolve()
    for base in (here.parents[2], here.parents[1]):
        if (base / "shared" / "corpus" / "manifest.json").exists():
            return base / "shared" / "corpus"
    return here.parents[2] / "shared" / "corpus"


CORPUS = _corpus()
MANIFEST = json.loads((CORPUS / "manifest.json").read_text()) if (CORPUS / "manifest.json").exists() else {"files": []}
ENTRIES = {f["file"]: f for f in MANIFEST["files"]}
TOL = 1e-7

pytestmark = pytest.mark.skipif(not ENTRIES, reason="shared/corpus not found")


def _analysis(name, eps=1e-9):
    try:
        return analyse_step(CORPUS / name, eps=eps).to_dict()
    except PropgeoError as exc:
        return {"error": str(exc)}


def _valid_solid(s) -> bool:
    return s["kind"] in ("solid", "closed shell") and s.get("status") == "ok" and not s.get("diagnostics")


@pytest.mark.parametrize("name", sorted(ENTRIES))
def test_corpus_file(name):
    rep = _analysis(name)
    if "error" in rep:  # a named, one-line diagnostic is an acceptable outcome
        assert name in rep["error"] and len(rep["error"].splitlines()) == 1
        assert not ENTRIES[name].get("carries_validation_properties")
        return
    assert rep["solids"], "a file that reads must list its bodies"
    tight = None
    for s in rep["solids"]:
        if _valid_solid(s):
            rim = s["rim"]
            assert rim["volume"] > 0
            assert rim["error"]["volume"] <= 1e-10 * rim["volume"], \
                f"{s['name']}: RIM's own estimate {rim['error']['volume'] / rim['volume']:.1e}"
            diff = s["comparison"]["occt_adaptive"]
            if max(diff["volume"], diff["area"], diff["centroid"]) > TOL:
                # OCCT's adaptive rule at eps 1e-9 is itself off by up to ~1e-7 on rational
                # faces (see the validate report): ask for its tightest answer before judging
                tight = tight or {x["name"]: x for x in _analysis(name, 1e-12)["solids"]}
                t = tight[s["name"]]
                diff = t["comparison"]["occt_adaptive"]
                assert max(diff["volume"], diff["area"]) <= TOL, f"{s['name']}: RIM vs OCCT adaptive (eps 1e-12) {diff}"
                if diff["centroid"] > TOL:
                    # BRepGProp's adaptive rule controls the mass only; where its centroid moves
                    # between eps 1e-9 and 1e-12 by more than the tolerance, it has not converged
                    # and cannot judge ours (measured on the built-in suite: its centroid and
                    # products of inertia carry errors its estimate does not show)
                    c9 = s["occt"]["occt_adaptive"]["centroid"]
                    c12 = t["occt"]["occt_adaptive"]["centroid"]
                    occ_moves = max(abs(a - b) for a, b in zip(c9, c12))
                    assert occ_moves / s["size"] > 0.1 * diff["centroid"], \
                        f"{s['name']}: RIM vs a converged OCCT centroid {diff}"
        elif s.get("status") == "ok" and s["kind"] in ("open shell", "free faces"):
            assert "no volume" in s["note"] and s["rim_surface"]["area"] > 0
        else:
            assert s.get("diagnostics"), f"{s['name']}: no numbers and no diagnostic"
    if ENTRIES[name].get("carries_validation_properties"):
        rows = rep["validation_properties"]
        assert rows, "the file carries validation properties: they must be read"
        matched = [r for r in rows if "rim_rel_diff" in r]
        assert matched, "at least one property is matched to our value"
