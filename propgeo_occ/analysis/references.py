"""The references stage of ``props`` and ``validate``: what OCCT must add before RIM's result
can be judged, asked for only where what it already gave does not settle it
(:mod:`~propgeo_occ.analysis.evidence`), for every body of a file in one pass:

1. OCCT's default rule (from the load stage) agrees, or differs by no more than that rule can be
   off on B-spline faces (:func:`~propgeo_occ.analysis.evidence.default_plausible`): nothing
   more (``--engine all`` runs its adaptive rule on every body anyway);
2. otherwise its adaptive rule at the eps that can confirm RIM
   (:func:`~propgeo_occ.analysis.evidence.adaptive_eps`), then at ``TOL.occt_eps_tight``, each
   within ``REFERENCE_TIME`` (a multiple of RIM's own time on the body, at least a floor; the
   report says when it is hit);
3. still apart and beyond the file's band: the referee (:func:`~propgeo_occ.occ.referee.rule`)
   and the per-face cross-check that names the face behind it.

A repeated instance of an assembly's part takes its part's references, moved by its placement:
OCCT runs once per shape definition, as RIM does."""

from __future__ import annotations

import dataclasses

import numpy as np

from ..properties import MassProperties, scaled
from ..properties.mass import moved, placement_between
from ..settings import TOL
from .evidence import adaptive_eps, agrees, default_plausible, differences, tolerances, within_band
from .reports import BodyReport, BodyStatus

REFERENCE_TIME = (20.0, 1.0)  # OCCT's adaptive rule may take this multiple of RIM's time on the body, or this many seconds


def referenced(rows, f: float, *, faces: bool = False) -> list[BodyReport]:
    """Every ``(body, report)`` of a file with the references its verdict needs (see the module
    docstring); ``f``: report units per mm; ``faces``: the referee on every face of a per-face
    check it runs."""
    done: dict[str, tuple[BodyReport, np.ndarray | None]] = {}  # by shape definition
    out = []
    for body, rep in rows:
        first = done.get(body.definition) if body.definition else None
        if first is not None and rep.rim is not None:
            out.append(_moved_references(rep, first[0], placement_between(first[1], body.placement), f))
            continue
        rep = _referenced(rep, body, f, faces=faces)
        if body.definition:
            done[body.definition] = (rep, body.placement)
        out.append(rep)
    return out


def _moved_references(rep: BodyReport, first: BodyReport, m: np.ndarray, f: float) -> BodyReport:
    """A repeated instance's references: its part's, moved by the rigid motion ``m`` (mm)."""
    R, t = m[:3, :3], f * m[:3, 3]

    def mv(p: MassProperties | None) -> MassProperties | None:
        return None if p is None else moved(p, R, t)

    return dataclasses.replace(rep, occt_adaptive=mv(first.occt_adaptive) if rep.occt_adaptive is None else rep.occt_adaptive,
                               occt_eps=first.occt_eps or rep.occt_eps, occt_tight=mv(first.occt_tight),
                               referee=first.referee, references_note=first.references_note,
                               face_checks=first.face_checks or rep.face_checks)


def _referenced(rep: BodyReport, body, f: float, *, faces: bool) -> BodyReport:
    if rep.rim is None or rep.status is not BodyStatus.OK or rep.occt_default is None:
        return rep
    if agrees(rep, rep.occt_default) or agrees(rep, rep.occt_adaptive):
        return rep
    if rep.occt_adaptive is None and default_plausible(rep):  # the default rule's own error on B-spline faces
        return rep
    limit = max(REFERENCE_TIME[1], REFERENCE_TIME[0] * rep.rim_seconds)
    notes = []
    if rep.occt_adaptive is None:
        eps = adaptive_eps(rep)
        got = _adaptive(body, eps, f, limit)
        if got is None:
            notes.append(f"OCCT's adaptive rule at eps {eps:g} did not finish within {limit:.2g} s")
        else:
            rep = dataclasses.replace(rep, occt_adaptive=got[0], occt_eps=eps, occt_seconds=(rep.occt_seconds[0], got[1]))
            if agrees(rep, got[0]):
                return rep
    got = _adaptive(body, TOL.occt_eps_tight, f, limit)
    if got is None:
        notes.append(f"OCCT's adaptive rule at eps {TOL.occt_eps_tight:g} did not finish within {limit:.2g} s")
    else:
        rep = dataclasses.replace(rep, occt_tight=got[0])
    rep = dataclasses.replace(rep, references_note="; ".join(notes))
    last = rep.occt_best
    assert last is not None  # the default rule at least
    if agrees(rep, last) or within_band(rep, last) or _unconverged(rep):
        return rep
    from ..occ.referee import rule

    diff = differences(rep, last)
    q = max(diff, key=lambda k: diff[k])
    k = 3 if q == "volume" else 2
    rim = rep.rim
    assert rim is not None
    ruling = rule(body.shape, q.capitalize(), getattr(rim, q) / f**k,
                  (getattr(rim.error, q) + getattr(rim.file_precision, q)) / f**k,
                  (abs(last.volume) if q == "volume" else last.area) / f**k)
    rep = dataclasses.replace(rep, referee=ruling)
    if not rep.face_checks:
        from .faces import face_checks

        rep = dataclasses.replace(rep, face_checks=tuple(c.scaled(f) for c in face_checks(body, referee=faces) if c.cause))
    return rep


def _unconverged(rep: BodyReport) -> bool:
    """OCCT's adaptive rule moved between its two eps by at least what still separates it from RIM."""
    a, t = rep.occt_adaptive, rep.occt_tight
    if a is None or t is None:
        return False
    gap, tol = differences(rep, t), tolerances(rep)
    moved_by = {"volume": abs(a.volume - t.volume) / abs(t.volume), "area": abs(a.area - t.area) / abs(t.area)}
    return all(moved_by[q] >= gap[q] for q in gap if gap[q] > tol[q])


def _adaptive(body, eps: float, f: float, limit: float) -> tuple[MassProperties, float] | None:
    """OCCT's adaptive rule on the body at ``eps``, in the report's unit, within ``limit``
    seconds (None: it did not finish), with its seconds."""
    from ..occ.body_facts import _negated
    from ..occ.limited import run_limited

    done = run_limited(_occt_adaptive, body.shape, eps, seconds=limit)
    if done.value is None:
        return None
    p = done.value
    return scaled(_negated(p) if p.volume < 0 else p, f), done.seconds  # OCCT sums a reversed solid as negative


def _occt_adaptive(shape, eps: float) -> MassProperties:
    from ..occ.gprop import occ_mass_properties

    return occ_mass_properties(shape, eps=eps)
