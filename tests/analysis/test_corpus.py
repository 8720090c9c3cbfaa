"""Every real STEP file of ../shared/corpus: numbers that meet the tolerances, or a named
diagnostic; never a crash, never a silent number. One test per file (each file is analysed once)."""

import dataclasses
import json

import numpy as np
import pytest

from propgeo_occ.errors import PropgeoError
from propgeo_occ.analysis.files import analyse_step
from corpus import ABSENT, CORPUS  # noqa: E402 (tests/ is on the path)


MANIFEST = json.loads((CORPUS / "manifest.json").read_text()) if (CORPUS / "manifest.json").exists() else {"files": []}
ENTRIES = {f["file"]: f for f in MANIFEST["files"]}
TOL = 1e-7

pytestmark = pytest.mark.skipif(not ENTRIES, reason=ABSENT)

# by default a sample that covers the corpus's kinds (writers, assemblies, tolerances, B-splines,
# tessellated, corrupted, PMI); every file with -m full (.ci/run runs both)
SAMPLE = {"as1-oc-214.stp", "dm1-id-214.stp", "occt_caxif_b2-oc-214.stp", "occt_screw.step", "kicad_sot-23.step",
          "b123d_m6_countersunk_screw.step", "occt_corrupted_bug32314.stp", "occt_nist_ftc_08_ap242_tessellated.stp",
          "soarm_passive_horn.step", "occt_box_openshell_bug25169.stp", "s1-tu-203_headfront.stp", "nist_mbe_pmi_3.stp",
          "occt_toroidal_bug28414.stp", "axom_sliced_cylinder.step"}
if not SAMPLE & set(ENTRIES):  # another corpus: every fourth file
    SAMPLE = set(sorted(ENTRIES)[::4])
FILES = [name if name in SAMPLE else pytest.param(name, marks=pytest.mark.full) for name in sorted(ENTRIES)]

# the files we refuse, each with the words of its refusal: any other refusal fails the tests (a
# file that starts being refused must be seen, never passed over)
REFUSED = {"occt_corrupted_bug32314.stp": "closes a parameter list it never opened"}


def _model(name):
    """The file read, or (for a file we refuse by design) an explicit skip naming why."""
    from propgeo_occ import load_step

    if name in REFUSED:
        pytest.skip(f"{name} is refused by design ({REFUSED[name]}); test_corpus_file checks the refusal")
    return load_step(CORPUS / name)


def _analysis(name, eps=1e-9, model=None):
    try:
        return analyse_step(CORPUS / name, eps=eps, model=model, engine="all").to_dict()
    except PropgeoError as exc:
        return {"error": str(exc)}


def _api_agrees_with_props(model, rep):
    """``mass_properties(s) for s in load_step(p).solids()`` never raises and gives what
    ``propgeo props`` reports for the same body: one closure and orientation policy."""
    from propgeo_occ import mass_properties

    kept = [(b, r) for b, r in zip(model.bodies, rep["solids"]) if b.has_volume and b.faces and not b.diagnostics]
    solids = model.solids()
    assert len(kept) == len(solids)
    seen = set()
    for s, (body, row) in zip(solids, kept):
        p = mass_properties(s)
        rim = row["rim"]
        assert p.volume == pytest.approx(rim["volume"], rel=1e-12), s.name
        assert p.area == pytest.approx(rim["area"], rel=1e-12), s.name
        if body.definition in seen:  # props moved its part's result: the two agree within both estimates
            assert abs(p.volume - rim["volume"]) <= p.error.volume + rim["error"]["volume"], s.name
            assert np.all(np.abs(p.centroid - rim["centroid"]) <= p.error.centroid + rim["error"]["centroid"]), s.name
        else:  # the estimates' round-off parts see the unit change (file unit here, mm there)
            assert 0.5 <= p.error.volume / rim["error"]["volume"] <= 2, s.name
        if body.definition:
            seen.add(body.definition)


def _valid_solid(s) -> bool:
    return s["kind"] in ("solid", "closed shell") and s.get("status") == "ok" and not s.get("diagnostics")


@pytest.mark.parametrize("name", FILES)
def test_corpus_file(name):
    from propgeo_occ import load_step

    if name in REFUSED:  # refused as expected: named, one line, with the words we expect
        with pytest.raises(PropgeoError) as info:
            load_step(CORPUS / name)
        assert name in str(info.value) and REFUSED[name] in str(info.value) and len(str(info.value).splitlines()) == 1
        return
    model = load_step(CORPUS / name)  # any other file reads: a refusal here fails the test
    rep = _analysis(name, model=model)
    assert "error" not in rep, rep
    _api_agrees_with_props(model, rep)
    assert rep["solids"], "a file that reads must list its bodies"
    tight = None
    for s in rep["solids"]:
        if _valid_solid(s):
            rim = s["rim"]
            assert rim["volume"] > 0
            quadrature = rim["error"]["volume"]  # the file's own part is its band, apart
            assert quadrature <= 1e-10 * rim["volume"], \
                f"{s['name']}: RIM's quadrature estimate {quadrature / rim['volume']:.1e}"
            diff = s["comparison"]["occt_adaptive"]
            if max(diff["volume"], diff["area"], diff["centroid"]) > TOL:
                # OCCT's adaptive rule at eps 1e-9 is itself off by up to ~1e-7 on rational
                # faces (see the validate report): ask for its tightest answer before judging
                tight = tight or {x["name"]: x for x in _analysis(name, 1e-12)["solids"]}
                t = tight[s["name"]]
                diff = t["comparison"]["occt_adaptive"]
                # beyond TOL only where the file itself leaves that much undefined (p-curves that
                # miss each other at vertices: OCCT integrates the open loop, we close it), which
                # our estimate then carries
                # the room is the file's own band (what its tolerances leave open), never our
                # quadrature estimate: a widened estimate must not make this pass
                for q in ("volume", "area"):
                    room = rim["file_precision"][q]
                    assert diff[q] <= max(TOL, room / rim[q]), \
                        f"{s['name']}: RIM vs OCCT adaptive (eps 1e-12) {diff}, the file's band {room / rim[q]:.1e}"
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
        _validation_verdicts_are_sound(rows)


def _validation_verdicts_are_sound(rows):
    """Each property is compared with a body or says why not; a "differs" is one that OCCT,
    integrating the same body independently, confirms (the file's value is off from both of us
    by the same amount), so it is never a mismatch of targets."""
    for r in rows:
        what = f"{r['kind']} of {r['target']} ({r['attached_to']})"
        assert r["verdict"] != "not matched", what
        if r["verdict"] in ("not compared (see note)", "explained (see note)", "reported, not judged"):
            assert r["note"], what
        if r["verdict"] == "differs" and r.get("occt_rel_diff") is not None:
            assert abs(r["rim_rel_diff"] - r["occt_rel_diff"]) <= 1e-2 * r["rim_rel_diff"], \
                f"{what}: RIM {r['rim_rel_diff']:.2e} from the file, OCCT {r['occt_rel_diff']:.2e}"


@pytest.mark.parametrize("name", FILES)
def test_estimate_covers_a_rule_twice_as_fine(name):
    """On every solid of the file, the difference to a rule twice as fine (every quadrature block
    bisected once more) is within the two error estimates, for volume, area, centroid and
    inertia: the estimate never understates."""
    from propgeo_occ import mass_properties
    from propgeo_occ.brep import Solid

    model = _model(name)
    for s in model.solids():
        # the quadrature's own estimate: without the file's tolerances, which would cover anything
        exact = Solid(tuple(dataclasses.replace(f, tolerance=0.0, uncertain_area=0.0) for f in s.faces), s.name)
        a = mass_properties(exact)  # every solid of the corpus integrates: a refusal fails the test
        b = mass_properties(Solid(exact.faces, s.name), refine=1)
        size = s.size
        imax = float(np.abs(b.inertia).max())
        slack = 1e-15
        assert abs(a.volume - b.volume) <= a.error.volume + b.error.volume + slack * abs(b.volume), s.name
        assert abs(a.area - b.area) <= a.error.area + b.error.area + slack * b.area, s.name
        assert np.all(np.abs(a.centroid - b.centroid) <= a.error.centroid + b.error.centroid + slack * size), s.name
        assert np.all(np.abs(a.inertia - b.inertia) <= a.error.inertia + b.error.inertia + slack * imax), s.name


@pytest.mark.parametrize("name", FILES)
def test_closed_solids_do_not_depend_on_the_point_and_their_estimate_is_tight(name):
    """Every corpus solid is closed by the gap closure: its volume, centroid and inertia taken
    about points up to 10 sizes away agree to 1e-12 (or within the two estimates, which then
    carry the residual vector area); the volume estimate is within 30 times the largest of the
    measured ambiguities (the other admissible closure, a rule twice as fine, 1e-14 of the
    value), or at round-off (1e-12) anyway; and it is <= 1e-6 wherever the file's edge
    tolerances are <= 1e-4 of the part."""
    from propgeo_occ import mass_properties

    model = _model(name)
    rng = np.random.default_rng(7)
    for s in model.solids():
        p = mass_properties(s)  # every solid of the corpus integrates: a refusal fails the test
        size, imax = s.size, float(np.abs(p.inertia).max())
        centre = 0.5 * (s.box()[0] + s.box()[1])
        for _ in range(2):
            q = mass_properties(s, origin=centre + rng.uniform(-1, 1, 3) / np.sqrt(3) * 10 * size)
            assert abs(q.volume - p.volume) <= max(1e-12 * abs(p.volume), p.error.volume + q.error.volume), s.name
            assert np.all(np.abs(q.centroid - p.centroid) <= np.maximum(1e-12 * size, p.error.centroid + q.error.centroid)), s.name
            assert np.all(np.abs(q.inertia - p.inertia) <= np.maximum(1e-12 * imax, p.error.inertia + q.error.inertia)), s.name
        v = abs(p.volume)
        other = mass_properties(s, ruling="closest")
        fine = mass_properties(s, refine=1)
        ambiguity = max(abs(other.volume - p.volume), abs(fine.volume - p.volume), 1e-14 * v)
        assert p.error.volume <= max(30 * ambiguity, 1e-12 * v), (s.name, p.error.volume / ambiguity)
        if s.precision <= 1e-4 * size:
            assert p.error.volume <= 1e-6 * v, s.name
