"""Judge: the verdicts of a file's bodies and of the file, made from the typed reports of
:mod:`~propgeo_occ.analysis.files` in this one place, from what the reports already hold (no
OCCT call: the references stage gathered what a verdict needs). ``propgeo props`` and
``propgeo validate`` both show them; the batch only runs, stores and schedules.

Verdicts in order of evidence: **pass** where an OCCT rule agrees with RIM (its default rule, or
its adaptive rule at the eps asked for, or at the tight eps: the reason says which, and how far
the looser ones were off); **within the file's precision** where OCCT agrees with the faces
integrated open, or differs from the closed solid inside the band the file's tolerances leave
open; **pass (OCCT unconverged)** where OCCT's adaptive rule moved between two eps by at least
what still separates it from RIM; beyond the band the referee's ruling: **differs** where it
sides with RIM (OCCT is off), **uncertain** otherwise (RIM's estimate widened to cover the
referee)."""

from __future__ import annotations

import dataclasses

from ..properties import MassProperties
from ..settings import TOL
from .evidence import (PLAUSIBLE_DEFAULT, agrees, band, closed_agrees, default_plausible, differences, tolerances,
                       within_band)
from .reports import BodyReport, BodyStatus, FileReport, ValueVerdict, Verdict


def judge_body(rep: BodyReport, body=None, f: float = 1.0) -> BodyReport:
    """``rep`` with its verdict and the reason in words (``body`` and ``f`` are not used: kept
    for callers of the earlier signature); an uncertain result gets its estimate widened to
    cover the referee (``f``: report units per mm, the referee's unit)."""
    verdict, reason = _verdict(rep)
    out = dataclasses.replace(rep, verdict=verdict, reason=reason)
    if verdict is Verdict.UNCERTAIN and rep.referee is not None and rep.rim is not None:
        out = dataclasses.replace(out, rim=_widened(rep.rim, rep.referee, f))
    return out


def _widened(rim, ruling, f: float):
    """RIM's properties with the ruled quantity's estimate widened to cover the referee's value
    and spread (a result the referee does not confirm is not certified tighter)."""
    ref, q = ruling.decisive, ruling.what.lower()
    if ref is None or q not in ("volume", "area"):
        return rim
    k = 3 if q == "volume" else 2
    wide = max(getattr(rim.error, q), abs(getattr(rim, q) - float(ref.value) * f**k) + float(ref.spread) * f**k)
    return dataclasses.replace(rim, error=dataclasses.replace(rim.error, **{q: wide}))


def _said(diff: dict[str, float]) -> str:
    return f"volume {diff['volume']:.1e}, area {diff['area']:.1e}"


def _verdict(rep: BodyReport) -> tuple[Verdict, str]:
    if rep.status is not BodyStatus.OK:
        return Verdict.ERROR, "; ".join(rep.diagnostics)[:300] or str(rep.status)
    rim = rep.rim
    if rim is None:
        return Verdict.AREA_ONLY, rep.note
    candidates = [("default rule", rep.occt_default), (f"adaptive rule at eps {rep.occt_eps:g}", rep.occt_adaptive),
                  (f"adaptive rule at eps {TOL.occt_eps_tight:g}", rep.occt_tight)]
    rules: list[tuple[str, MassProperties]] = [(name, p) for name, p in candidates if p is not None]
    if not rules:
        return Verdict.PASS, "OCCT gave no value to compare with"
    tried: list[tuple[str, MassProperties]] = []
    for name, occt in rules:
        if agrees(rep, occt):
            earlier = "; ".join(f"{n} was {max(differences(rep, p).values()):.1e} off" for n, p in tried)
            if not closed_agrees(rep, occt):
                # OCCT agrees with the faces integrated open about its vertex barycentre, not with the
                # closed solid: the difference is the file's gaps, which the band holds
                closed = abs(rim.volume - abs(occt.volume)) / abs(rim.volume)
                return Verdict.WITHIN_PRECISION, (
                    f"OCCT integrates the faces open (its {name} agrees with them open about its vertex barycentre to "
                    f"{differences(rep, occt)['volume']:.1e}); the closed solid is {closed:.1e} from it in volume, "
                    f"inside the file's precision band ({band(rep)['volume']:.1e})")
            if not tried:
                return Verdict.PASS, ""
            return Verdict.PASS, (f"OCCT's {earlier}; its {name} agrees ({max(differences(rep, occt).values()):.1e}, "
                                  "within RIM's estimate)")
        tried.append((name, occt))
    if rep.occt_default is not None and rep.occt_adaptive is None and rep.occt_tight is None and default_plausible(rep):
        gap = differences(rep, rep.occt_default)
        return Verdict.PASS, (f"OCCT's default rule differs by {max(gap.values()):.1e}, within what that rule is off by "
                              f"on B-spline faces (up to {PLAUSIBLE_DEFAULT:g}: a fixed Gauss rule, no knot splitting); "
                              "its adaptive rule was not needed (--engine all runs it)")
    last_name, last = tried[-1]
    gap = differences(rep, last)
    tol = tolerances(rep)
    failing = [q for q in gap if gap[q] > tol[q]]
    if rep.occt_adaptive is not None and rep.occt_tight is not None:
        # OCCT still moving: if its own value changed between the two eps by at least what still
        # separates it from RIM, the disagreement is OCCT's unconverged rule, not a finding
        a, t = rep.occt_adaptive, rep.occt_tight
        moved = {"volume": abs(a.volume - t.volume) / abs(t.volume), "area": abs(a.area - t.area) / abs(t.area)}
        if all(moved[q] >= gap[q] for q in failing):
            return Verdict.PASS_UNCONVERGED, (
                f"OCCT adaptive not converged: between eps {rep.occt_eps:g} and {TOL.occt_eps_tight:g} its "
                + ", ".join(f"{q} moved {moved[q]:.1e} and is still {gap[q]:.1e} from RIM" for q in failing))
    if within_band(rep, last):
        b = band(rep)
        worst = max(("volume", "area"), key=lambda q: gap[q] / (tol[q] + b[q]))
        why = next((n for n in rim.notes if n.startswith(("faces meet only", "closed to", "not closed", "gap"))), "")
        return Verdict.WITHIN_PRECISION, (
            f"RIM and OCCT differ by {gap[worst]:.1e} in {worst}, inside the file's precision band "
            f"({b[worst]:.1e}{': ' + why.split(';')[0] if why else ''})")
    said = (f"RIM vs OCCT's {last_name}: {_said(gap)}, beyond both estimates and the file's band "
            f"({max(band(rep).values()):.1e})" + (f"; {rep.references_note}" if rep.references_note else ""))
    ruling = rep.referee
    if ruling is None:
        return Verdict.UNCERTAIN, f"{said}; no referee could be run, so RIM's result is not certified"
    q = ruling.what.lower()
    if ruling.side == "ours":
        return Verdict.DIFFERS, f"{said}; the referee ({ruling.how}) sides with RIM: OCCT's {q} is off"
    return Verdict.UNCERTAIN, (f"{said}; the referee ({ruling.how}) sides with {_side(ruling.side)}, so RIM's {q} is "
                               f"not certified (its estimate widened to cover the referee){_worst_face(rep)}")


def _side(side: str) -> str:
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
