"""Judge: the verdicts of a file's bodies and of the file, made from the typed reports of
:mod:`~propgeo_occ.analysis.files`, in this one place. ``propgeo props`` and ``propgeo validate``
both show them; the batch only runs, stores and schedules."""

from __future__ import annotations

import dataclasses

from ..properties.compare import relative
from ..settings import TOL
from .reports import BodyReport, BodyStatus, FileReport, ValueVerdict, Verdict

FACE_CHECK_FROM = 1e-10  # a body whose RIM and OCCT areas differ by more gets the per-face cross-check


def judge_body(rep: BodyReport, body, f: float) -> BodyReport:
    """``rep`` with its verdict, the reason in words, RIM against OCCT at the tight eps when the
    run's eps did not settle it, and the flagged faces of the per-face cross-check when RIM and
    OCCT differ in area (``body``: the file's body, ``f``: report units per mm).

    pass: RIM and OCCT adaptive agree on volume and area within ``TOL.agree`` (or RIM's own
    estimate, which carries the file's gaps); where they do not at the run's eps, OCCT is asked
    again at ``TOL.occt_eps_tight`` (its adaptive rule is often not converged on rational faces)
    before the body is said to differ."""
    verdict, reason, again, ruling = _verdict(rep, body, f)
    out = dataclasses.replace(rep, verdict=verdict, reason=reason, occt_tight=again,
                              referee=None if ruling is None else ruling.to_dict())
    if ruling is not None and verdict is Verdict.UNCERTAIN and rep.rim is not None:
        out = dataclasses.replace(out, rim=_widened(rep.rim, ruling, f))
    area_diff = (rep.comparison().get("occt_adaptive") or {}).get("area", 0.0)
    if rep.rim is not None and not rep.face_checks and (again is not None or area_diff > FACE_CHECK_FROM):
        from .faces import face_checks

        out = dataclasses.replace(out, face_checks=tuple(c.scaled(f) for c in face_checks(body) if c.cause))
    return out


def _widened(rim, ruling, f: float):
    """RIM's properties with the volume's and area's estimates widened to cover the referee's
    value and spread (a result the referee does not confirm is not certified tighter)."""
    ref, q = ruling.decisive, ruling.what.lower()
    if ref is None or q not in ("volume", "area"):
        return rim
    k = 3 if q == "volume" else 2
    wide = max(getattr(rim.error, q), abs(getattr(rim, q) - float(ref.value) * f**k) + float(ref.spread) * f**k)
    return dataclasses.replace(rim, error=dataclasses.replace(rim.error, **{q: wide}))


def _verdict(rep: BodyReport, body, f: float):
    if rep.status is not BodyStatus.OK:
        return Verdict.ERROR, "; ".join(rep.diagnostics)[:300] or str(rep.status), None, None
    rim = rep.rim
    if rim is None:
        return Verdict.AREA_ONLY, rep.note, None, None
    cmp = rep.comparison().get("occt_adaptive")
    err = {"volume": rim.error.volume, "area": rim.error.area}
    tol = {q: max(TOL.agree, 2 * err[q] / abs(getattr(rim, q))) for q in err}
    # OCCT integrates the faces open (between faces and within their loops): what that can do
    tol["volume"] = max(tol["volume"], 2 * rep.occt_open_allowance / abs(rim.volume))
    closed = relative(rim.volume, rep.occt_adaptive.volume) if rep.occt_adaptive is not None else 0.0
    band_v = rim.file_precision.volume / abs(rim.volume)
    if not cmp or all(cmp[q] <= tol[q] for q in tol):
        if closed <= tol["volume"]:
            return Verdict.PASS, "", None, None
        if closed <= tol["volume"] + band_v:
            # OCCT agrees with the faces integrated open about its vertex barycentre, not with the
            # closed solid: the difference is the file's gaps, which the band holds
            return Verdict.WITHIN_PRECISION, (
                f"OCCT integrates the faces open (it agrees with them open about its vertex barycentre to "
                f"{cmp['volume']:.1e}); the closed solid is {closed:.1e} from it in volume, inside the file's "
                f"precision band ({band_v:.1e})"), None, None
        cmp = {**(cmp or {}), "volume": closed}  # the closed solid is what is certified: judged below
    from ..occ.gprop import occ_mass_properties

    tight = occ_mass_properties(body.shape, eps=TOL.occt_eps_tight)
    vol, area = abs(tight.volume) * f**3, tight.area * f**2
    ours = rim.volume if rep.occt_open_volume is None else rep.occt_open_volume  # OCCT integrates the open faces
    again = {"volume": relative(ours, vol), "area": relative(rim.area, area)}
    if closed > tol["volume"] + band_v:  # the closed solid's own distance, beyond what the file leaves open
        again["volume"] = max(again["volume"], relative(rim.volume, vol))
    if all(again[q] <= tol[q] for q in tol):
        return Verdict.PASS, (f"OCCT adaptive at eps {TOL.occt_eps:g} was {max(cmp['volume'], cmp['area']):.1e} off; "
                              f"at {TOL.occt_eps_tight:g} it agrees ({max(again.values()):.1e}, within RIM's estimate)"), \
            again, None
    # OCCT still moving: if its own value changed between the two eps by at least what still
    # separates it from RIM, the disagreement is OCCT's unconverged rule, not a finding
    occ9 = rep.occt_adaptive
    assert occ9 is not None  # the comparison above was made with it
    moved = {"volume": relative(occ9.volume, vol), "area": relative(occ9.area, area)}
    failing = [q for q in tol if again[q] > tol[q]]
    if all(moved[q] >= again[q] for q in failing):
        return Verdict.PASS_UNCONVERGED, (
            f"OCCT adaptive not converged: between eps {TOL.occt_eps:g} and {TOL.occt_eps_tight:g} its "
            + ", ".join(f"{q} moved {moved[q]:.1e} and is still {again[q]:.1e} from RIM" for q in failing)), again, None
    # the file's precision: what its tolerances leave open (an engine that integrates the faces
    # open lands anywhere in it); a difference inside it blames neither engine
    closed = {"volume": relative(rim.volume, vol), "area": relative(rim.area, area)}
    band = {"volume": rim.file_precision.volume / abs(rim.volume), "area": rim.file_precision.area / abs(rim.area)}
    if all(closed[q] <= tol[q] + band[q] for q in tol):
        worst = max(tol, key=lambda q: closed[q] / (tol[q] + band[q]))
        why = next((n for n in rim.notes if n.startswith(("faces meet only", "closed to", "not closed", "gap"))), "")
        return Verdict.WITHIN_PRECISION, (
            f"RIM and OCCT differ by {closed[worst]:.1e} in {worst}, inside the file's precision band "
            f"({band[worst]:.1e}{': ' + why.split(';')[0] if why else ''})"), again, None
    from ..occ.referee import rule

    q = max(failing, key=lambda k: again[k] / tol[k])
    k = 3 if q == "volume" else 2
    ours = getattr(rim, q) / f**k
    ruling = rule(body.shape, q.capitalize(), ours, (getattr(rim.error, q) + getattr(rim.file_precision, q)) / f**k,
                  vol / f**3 if q == "volume" else area / f**2)
    said = (f"RIM vs OCCT adaptive (eps {TOL.occt_eps_tight:g}): volume {again['volume']:.1e}, area {again['area']:.1e}, "
            f"beyond both estimates and the file's band ({band[q]:.1e})")
    if ruling.side == "ours":
        return Verdict.DIFFERS, f"{said}; the referee ({ruling.how}) sides with RIM: OCCT's {q} is off", again, ruling
    face = _worst_face(rep)
    return Verdict.UNCERTAIN, (f"{said}; the referee ({ruling.how}) sides with {_said_side(ruling.side)}, so RIM's "
                               f"{q} is not certified (its estimate widened to cover the referee){face}"), again, ruling


def _said_side(side: str) -> str:
    return {"theirs": "OCCT", "neither": "neither engine", "undecided": "no one (it cannot tell them apart)"}.get(side, side)


def _worst_face(rep: BodyReport) -> str:
    """'; the face that differs most from OCCT: …' from the per-face cross-check, when it ran."""
    flagged = [c for c in rep.face_checks if c.cause]
    if not flagged:
        return ""
    c = max(flagged, key=lambda c: c.difference)
    return f"; the face that differs most from OCCT: {c.name} ({c.cause})"


def judge_file(report: FileReport) -> Verdict:
    """The file's verdict: its bodies' worst, and "file differs" when a validation property the
    CAD system wrote disagrees with our value."""
    verdicts = {b.verdict for b in report.bodies if b.verdict is not None}
    if any(v.verdict is ValueVerdict.DIFFERS for v in report.validation):
        verdicts.add(Verdict.FILE_DIFFERS)
    return Verdict.worst(verdicts)
