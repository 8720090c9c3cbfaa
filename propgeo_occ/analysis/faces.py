"""The per-face cross-check: each face's RIM area and estimate against OCCT's area at a tight
eps and at its default, and, for faces of a solid, each face's contribution to the volume and
to the first and second moments about one common point (the cone from the point to the face,
by the RIM and by OCCT's ``BRepGProp_Vinert`` at the tight eps): a face with the right area in
the wrong place, or with the wrong orientation, shows there. The cause of any disagreement is
named from measured facts:

* gaps between consecutive p-curves at vertices (we close them, OCCT integrates the open loop,
  whose value then depends on where its origin lies);
* p-curves that stray from their 3D edges (the face's boundary is undefined by that much);
* an approximated surface; seams and degenerated edges (where conversion could go wrong).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..brep import TrimmedFace
from ..errors import GeometryError
from ..properties import surface_properties
from ..settings import TOL

AGREE = 1e-12  # RIM and OCCT (tight) agree to this relative: no cause to look for
GAP_FLOOR = 1e-9  # p-curve gaps below this (times the face's size) are round-off, not a cause


@dataclass(frozen=True, slots=True)
class FaceCheck:
    """One face: ``rim`` area and ``rim_error`` (quadrature, closing pieces and the source's
    uncertain area), OCCT's ``occt_tight`` (eps ``TOL.occt_eps_tight``) and ``occt_default``
    areas, the largest p-curve ``gap`` at a vertex (3D length), its edges' largest tolerance or
    deviation, seam and degenerated edge counts, and the ``cause`` of a disagreement ("" when
    RIM and OCCT agree to ``AGREE``)."""

    index: int
    name: str
    rim: float
    rim_error: float
    occt_tight: float
    occt_default: float
    gap: float
    tolerance: float
    seams: int
    degenerated: int
    approximated: float
    cause: str
    rim_moments: tuple[float, ...] = ()  # (10,) volume, first and second moments about ``point`` (solids only)
    occt_moments: tuple[float, ...] = ()
    moment_difference: float = 0.0  # largest |RIM − OCCT| of those, relative to the solid's V, V·L, V·L²
    point: tuple[float, ...] = ()
    # where RIM and OCCT differ beyond RIM's estimate: the referee's area and spread, and whom it
    # sides with ("ours", "theirs", "neither", "undecided"; "" where it was not needed)
    referee: float = math.nan
    referee_spread: float = math.nan
    referee_side: str = ""

    @property
    def difference(self) -> float:
        return abs(self.rim - self.occt_tight)

    @property
    def covered(self) -> bool:
        """The estimate covers the disagreement with OCCT (tight eps)."""
        return self.difference <= self.rim_error

    def to_dict(self) -> dict:
        d: dict[str, Any] = {k: getattr(self, k) for k in self.__slots__} | {"difference": self.difference,
                                                                            "covered": self.covered}
        for k in ("rim_moments", "occt_moments", "point"):
            d[k] = list(d[k])
        return d

    def scaled(self, f: float) -> "FaceCheck":
        """The same check with lengths multiplied by ``f`` (a change of unit)."""
        a = f * f
        dims = (3, 4, 4, 4, 5, 5, 5, 5, 5, 5)
        sm = lambda m: tuple(x * f**d for x, d in zip(m, dims))  # noqa: E731
        return FaceCheck(self.index, self.name, self.rim * a, self.rim_error * a, self.occt_tight * a,
                         self.occt_default * a, self.gap * f, self.tolerance * f, self.seams, self.degenerated,
                         self.approximated * f, self.cause, sm(self.rim_moments), sm(self.occt_moments),
                         self.moment_difference, tuple(x * f for x in self.point), self.referee * a,
                         self.referee_spread * a, self.referee_side)


def loop_gap(face: TrimmedFace) -> float:
    """The largest 3D distance between the end of a trimming curve and the start of the next."""
    ends, starts = [], []
    for loop in face.loops:
        for a, b in zip(loop, loop[1:] + loop[:1]):
            ends.append(a.points(np.array([a.domain[1]]))[0])
            starts.append(b.points(np.array([b.domain[0]]))[0])
    if not ends:
        return 0.0
    e, s = np.array(ends), np.array(starts)
    pe, _ = face.evaluate(e[:, 0], e[:, 1])
    ps, _ = face.evaluate(s[:, 0], s[:, 1])
    return float(np.linalg.norm(pe - ps, axis=1).max())


def _cause(f: TrimmedFace, area: float, diff: float, occt_moves: float, gap: float, seams: int,
           degenerated: int) -> str:
    if diff <= AGREE * abs(area):
        return ""
    causes = []
    if occt_moves >= 0.5 * diff:
        causes.append(f"OCCT has not converged: its default and eps {TOL.occt_eps_tight:g} areas differ by "
                      f"{occt_moves:.2g}, as much as it differs from ours")
    if gap > GAP_FLOOR * math.sqrt(abs(area)):
        causes.append(f"p-curves miss each other at a vertex by up to {gap:.2g}: we close the loop, OCCT "
                      "integrates it open (its value then depends on its origin)")
    if f.tolerance > 0 and f.uncertain_area >= 0.1 * diff:
        causes.append(f"p-curves stray from their 3D edges by up to {f.tolerance:.2g} (the boundary is "
                      f"undefined by {f.uncertain_area:.2g} in area)")
    if f.approximated > 0:
        causes.append(f"the surface is approximated to {f.approximated:.2g}")
    if seams or degenerated:
        causes.append(f"{seams} seam(s), {degenerated} degenerated edge(s)")
    return "; ".join(causes) or "unexplained"


MOMENT_AGREE = 1e-9  # face moments agree to this of the solid's V, V·L, V·L²: nothing to explain


def _face_moments(body):
    """(point, RIM rows (faces, 10), OCCT rows, scales (10,)) of a solid body's faces, or None."""
    from ..brep import Solid
    from ..occ.checks import occ_face_moments
    from ..properties.mass import moment_sums, solid_origin

    if not body.has_volume:
        return None
    solid = Solid(body.faces, body.name)
    o = solid_origin(solid)
    try:
        sums = moment_sums(solid, origin=o)
    except GeometryError:
        return None
    rim = sums.per_face[:, 1:11]
    occ = occ_face_moments(body.shape, o, TOL.occt_eps_tight)
    v, size = max(abs(float(sums.value[1])), 1e-300), solid.size
    scales = np.array([v] + [v * size] * 3 + [v * size * size] * 6)
    return o, rim, occ, scales


def _moment_cause(area_ok: bool, rim: np.ndarray, occ, scales: np.ndarray) -> tuple[float, str]:
    if occ is None:
        return math.nan, "OCCT could not integrate the face's volume contribution"
    diff = float((np.abs(rim - np.asarray(occ)) / scales).max())
    if diff <= MOMENT_AGREE:
        return diff, ""
    if abs(rim[0] + occ[0]) <= MOMENT_AGREE * scales[0] and abs(rim[0]) > MOMENT_AGREE * scales[0]:
        return diff, "its volume contribution has the opposite sign in OCCT: the face is oriented the other way"
    if area_ok:
        return diff, (f"the area agrees but its moments differ by {diff:.1e} of the solid's: the face is in another "
                      "place (a location or a parameter map applied differently)")
    return diff, f"its volume and moments differ by {diff:.1e} of the solid's"


def face_checks(body, shape=None, *, referee: bool = True) -> tuple[FaceCheck, ...]:
    """The cross-check of every face of ``body`` (a read STEP body, lengths in mm); with
    ``referee``, the referee on every face where RIM and OCCT differ beyond RIM's estimate."""
    from ..occ.checks import face_edge_facts, occ_face_areas, occ_face_list

    shape = body.shape if shape is None else shape
    tight = occ_face_areas(shape, TOL.occt_eps_tight)
    default = occ_face_areas(shape, None)
    facts = face_edge_facts(shape)
    moments = _face_moments(body) if shape is body.shape else None
    occ_faces = occ_face_list(shape)
    out = []
    for k, f in enumerate(body.faces):
        try:
            sp = surface_properties((f,))
            area, err = sp.area, sp.area_error + f.uncertain_area
        except GeometryError:  # a face without area (a sliver): say so, compare nothing
            area, err = 0.0, math.inf
        gap = loop_gap(f) if f.loops else 0.0
        seams, degenerated = facts[k]
        diff = abs(area - tight[k])
        cause = _cause(f, area, diff, abs(default[k] - tight[k]), gap, seams, degenerated)
        extra: dict = {}
        if moments is not None:
            o, rim, occ, scales = moments
            mdiff, mcause = _moment_cause(not cause, rim[k], occ[k] if k < len(occ) else None, scales)
            cause = "; ".join(c for c in (cause, mcause) if c)
            extra = dict(rim_moments=tuple(float(x) for x in rim[k]),
                         occt_moments=tuple(float(x) for x in occ[k]) if k < len(occ) and occ[k] is not None else (),
                         moment_difference=mdiff, point=tuple(float(x) for x in o))
        if referee and diff > err and area > 0:  # beyond our estimate: the referee says who is off
            extra.update(_face_referee(occ_faces[k], area, err, tight[k]))
            cause = "; ".join(c for c in (cause, f"the referee sides with {_SIDES[extra['referee_side']]}") if c)
        out.append(FaceCheck(k + 1, f.name, area, err, tight[k], default[k], gap, f.tolerance, seams, degenerated,
                             f.approximated, cause, **extra))
    return tuple(out)


_SIDES = {"ours": "RIM", "theirs": "OCCT", "neither": "neither engine", "undecided": "no one (it cannot tell)"}


def _face_referee(face, area: float, err: float, occt: float) -> dict:
    """The referee on one face's area (:func:`propgeo_occ.occ.referee.rule`): its value, spread
    and side, as FaceCheck fields."""
    from ..occ.referee import rule

    ruling = rule(face, "Area", area, err, occt)
    ref = ruling.decisive
    return dict(referee=float(ref.value) if ref is not None else math.nan,
                referee_spread=float(ref.spread) if ref is not None else math.nan, referee_side=ruling.side)
