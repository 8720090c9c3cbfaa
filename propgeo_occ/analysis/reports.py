"""Typed results of analysing a user's file: :class:`BodyReport` per body, :class:`FileReport`
per file, the vocabulary as enums (:class:`BodyKind`, :class:`BodyStatus`, :class:`Verdict`).
They are serialised only at the edges (``to_dict`` for JSON, the results store, reports)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from enum import StrEnum
from typing import TYPE_CHECKING

import numpy as np

from ..properties import MassProperties, SurfaceProperties
from ..properties.compare import relative_differences
from ..units import units_block
from .serial import mass_dict
from .faces import FaceCheck

if TYPE_CHECKING:
    from ..occ.referee import Ruling
    from .mass_report import MassReport


class BodyKind(StrEnum):
    """What a body of a file is."""

    SOLID = "solid"
    CLOSED_SHELL = "closed shell"  # no solid entity, treated as one
    OPEN_SHELL = "open shell"
    FREE_FACES = "free faces"

    @property
    def has_volume(self) -> bool:
        return self in (BodyKind.SOLID, BodyKind.CLOSED_SHELL)


class BodyStatus(StrEnum):
    """How far the analysis of a body got."""

    OK = "ok"  # numbers (volume, or area only for open bodies)
    NOT_CLOSED = "not closed"  # meant to bound a volume, does not: area only
    INCOMPLETE = "incomplete"  # faces could not be read: no numbers (they would be wrong)
    UNREADABLE = "unreadable"  # no face at all could be read
    ERROR = "error"  # an analysis step failed (named in the diagnostics)


NO_NUMBERS = frozenset({BodyStatus.INCOMPLETE, BodyStatus.UNREADABLE, BodyStatus.ERROR})  # props exits 1 on them


class Verdict(StrEnum):
    """The one verdict vocabulary, for bodies, files and pairs (batch, suite, compare)."""

    PASS = "pass"
    PASS_UNCONVERGED = "pass (OCCT unconverged)"  # RIM stable, OCCT still moving towards it
    WITHIN_PRECISION = "within the file's precision"  # the engines differ inside what the file's tolerances leave open
    UNCERTAIN = "uncertain"  # RIM and OCCT differ and the referee does not side with RIM: ours is not certified
    DIFFERS = "differs"  # RIM and OCCT differ beyond both estimates and the file's band, and the referee sides with RIM
    FILE_DIFFERS = "file differs"  # a value the CAD system wrote disagrees with RIM and OCCT
    AREA_ONLY = "area only"
    ERROR = "error"
    EMPTY = "empty"
    BAD_INPUT = "bad input"
    FAILED = "failed"
    CRASHED = "crashed"
    TIMED_OUT = "timed out"
    OUT_OF_MEMORY = "out of memory"

    @property
    def is_failure(self) -> bool:
        """A verdict that makes ``propgeo validate`` exit 1."""
        return self in (Verdict.DIFFERS, Verdict.FILE_DIFFERS, Verdict.UNCERTAIN, Verdict.ERROR, Verdict.FAILED,
                        Verdict.CRASHED, Verdict.TIMED_OUT, Verdict.OUT_OF_MEMORY)

    @classmethod
    def worst(cls, verdicts) -> "Verdict":
        """The verdict of a file from its bodies' (and values'): the most severe one."""
        present = set(verdicts)
        for v in (cls.DIFFERS, cls.FILE_DIFFERS, cls.UNCERTAIN, cls.PASS_UNCONVERGED, cls.WITHIN_PRECISION, cls.PASS,
                  cls.AREA_ONLY, cls.ERROR):
            if v in present:
                return cls.ERROR if v is cls.AREA_ONLY and cls.ERROR in present else v
        return cls.EMPTY


class ValueVerdict(StrEnum):
    """How a validation property the file carries compares with our value."""

    AGREES = "agrees"
    DIFFERS = "differs"
    NOT_MATCHED = "not matched"
    NOT_COMPARED = "not compared (see note)"  # its target has no value we can compute, and the note says why
    REPORTED = "reported, not judged"  # a family we do not compute (pmi, tessellated, attribute ...)
    EXPLAINED = "explained (see note)"  # differs for a stated reason, e.g. faces counted twice


@dataclass(frozen=True, slots=True)
class BodyReport:
    """One body of a file, in the report's unit.

    Attributes
    ----------
    name, product : where it is (product path in the assembly)
    kind : what it is; status : how far the analysis got
    faces, approximated_faces : face counts (approximated: no exact NURBS form)
    diagnostics : what was met on the way, in words (file precision, tolerances, corrections)
    size : the bounding-box diagonal (the scale of centroid differences)
    rim : RIM mass properties (bodies with a volume); rim_surface : area and area centroid
        (open bodies, or closed ones whose volume is meaningless)
    occt_default, occt_adaptive : OCCT's ``BRepGProp`` in its two modes (bodies with a volume)
    occt_surface : OCCT's adaptive (area, area centroid) of open bodies
    note : one line on what the numbers are (e.g. "open: area and area centroid only")
    reversed : its faces were oriented inward and were flipped
    """

    name: str
    product: str
    kind: BodyKind
    status: BodyStatus
    faces: int = 0
    approximated_faces: int = 0
    diagnostics: tuple[str, ...] = ()
    size: float = 0.0
    rim: MassProperties | None = None
    rim_surface: SurfaceProperties | None = None
    occt_default: MassProperties | None = None
    occt_adaptive: MassProperties | None = None
    occt_surface: tuple[float, tuple[float, ...]] | None = None
    note: str = ""
    reversed: bool = False
    rim_seconds: float = 0.0
    occt_seconds: tuple[float, float] = (0.0, 0.0)
    position: tuple[float, float, float] | None = None  # where the assembly placed it (its origin; None: not moved)
    face_checks: tuple[FaceCheck, ...] = ()  # the per-face cross-check, when asked for (props --faces)
    # the volume of the faces alone about OCCT's vertex barycentre (None: they close): OCCT
    # integrates the open faces, so this, not our closed volume, is what its volume must match
    occt_open_volume: float | None = None
    occt_open_allowance: float = 0.0  # what the faces' own open loops can add to OCCT's volume there
    # the references OCCT was asked for when its default rule did not settle RIM's result (the
    # references stage of analysis/files.py): its adaptive rule at ``occt_eps`` (in ``occt_adaptive``)
    # and at the tight eps, the referee's ruling beyond the file's band, and what could not be had
    occt_eps: float = 0.0
    occt_analytic: bool = False  # every face analytic (lines and circles in its parameters): OCCT's default rule is exact
    occt_tight: MassProperties | None = None
    referee: "Ruling | None" = None
    references_note: str = ""
    # the judgement (analysis/verdicts.py), when both engines ran: the verdict and its reason in words
    verdict: "Verdict | None" = None
    reason: str = ""

    @property
    def mass(self) -> MassProperties | None:
        """The body's mass properties as reported: the RIM's, or with ``--engine occt`` OCCT's
        adaptive ones."""
        return self.rim if self.rim is not None else self.occt_adaptive

    @property
    def occt_best(self) -> MassProperties | None:
        """OCCT's most accurate result for the body: its adaptive rule at the tight eps, else at
        the eps asked for, else its default rule."""
        return self.occt_tight or self.occt_adaptive or self.occt_default

    def occt(self) -> dict[str, MassProperties]:
        """OCCT's results by mode name ("occt_default", "occt_adaptive")."""
        out = {}
        if self.occt_default is not None:
            out["occt_default"] = self.occt_default
        if self.occt_adaptive is not None:
            out["occt_adaptive"] = self.occt_adaptive
        return out

    def comparison(self) -> dict[str, dict[str, float]]:
        """RIM against each OCCT mode: relative differences per quantity."""
        if self.rim is None:
            return {}
        ours = self.rim if self.occt_open_volume is None else dataclasses.replace(self.rim, volume=self.occt_open_volume)
        return {k: relative_differences(ours, v, self.size) for k, v in self.occt().items()}

    def to_dict(self) -> dict:
        d: dict = {"name": self.name, "product": self.product, "kind": str(self.kind), "faces": self.faces,
                   "approximated_faces": self.approximated_faces, "diagnostics": list(self.diagnostics),
                   "status": str(self.status)}
        if self.position is not None:
            d["position"] = list(self.position)
        if self.size:
            d["size"] = self.size
        if self.rim is not None:
            d["rim_seconds"] = self.rim_seconds
            d["rim"] = mass_dict(self.rim)
            if self.rim.notes:
                d["rim"]["notes"] = list(self.rim.notes)
        occ = self.occt()
        if occ:
            d["occt"] = {k: mass_dict(v) for k, v in occ.items()}
            d["occt_seconds"] = {"occt_default": self.occt_seconds[0], "occt_adaptive": self.occt_seconds[1]}
        if self.rim is not None and occ:
            d["comparison"] = self.comparison()
            if self.occt_tight is not None:
                d["comparison"]["occt_1e-12"] = relative_differences(self.rim, self.occt_tight, self.size)
                d["occt"]["occt_1e-12"] = mass_dict(self.occt_tight)
            if self.occt_eps:
                d["occt_eps"] = self.occt_eps
            if self.occt_open_volume is not None:
                d["occt_open_volume"] = self.occt_open_volume
                d["occt_open_allowance"] = self.occt_open_allowance
        if self.note:
            d["note"] = self.note
        if self.verdict is not None:
            d["verdict"], d["reason"] = str(self.verdict), self.reason
        if self.referee is not None:
            d["referee"] = self.referee.to_dict()
        if self.references_note:
            d["references_note"] = self.references_note
        if self.face_checks:
            d["face_checks"] = [c.to_dict() for c in self.face_checks]
        if self.rim_surface is not None:
            s = self.rim_surface
            d["rim_surface"] = {"area": s.area, "centroid": s.centroid.tolist(),
                                "error": {"area": s.area_error, "centroid": s.centroid_error.tolist()}}
        if self.occt_surface is not None:
            d["occt_surface"] = {"area": self.occt_surface[0], "centroid": list(self.occt_surface[1])}
        return d


@dataclass(frozen=True, slots=True)
class ValidationMatch:
    """A validation property the file carries, next to our value for what it is attached to.

    kind : "volume", "area" or "centroid"; file_value : the file's number (a 3-tuple for a
    centroid), in the report's unit; attached_to, target, entity, note : where it is attached
    (as the file says); matched : the body (or "file total") it was compared with, None when it
    could not be; rim, rim_rel_diff : our value and the relative difference; occt_adaptive,
    occt_rel_diff : OCCT's; explained : the difference has the reason ``note`` gives.
    attached_to "face group": the values are integrated over that shape aspect's faces alone.
    """

    kind: str
    file_value: object
    attached_to: str
    target: str
    entity: int
    note: str = ""
    matched: str | None = None
    rim: object = None
    rim_rel_diff: float | None = None
    occt_adaptive: object = None
    occt_rel_diff: float | None = None
    explained: bool = False  # differs, for a reason the note gives (not a translation error)
    verdict: "ValueVerdict | None" = None

    def to_dict(self) -> dict:
        d = {"kind": self.kind, "file_value": _plain(self.file_value), "attached_to": self.attached_to,
             "target": self.target, "entity": self.entity, "matched": self.matched, "note": self.note,
             "explained": self.explained, "verdict": str(self.verdict) if self.verdict is not None else None}
        for k in ("rim", "rim_rel_diff", "occt_adaptive", "occt_rel_diff"):
            v = getattr(self, k)
            if v is not None:
                d[k] = _plain(v)
        return d


def _plain(v):
    if isinstance(v, tuple):
        return [_plain(x) for x in v]
    return v


@dataclass(frozen=True, slots=True)
class FileReport:
    """Everything ``propgeo props`` reports for one file (values in ``unit``)."""

    path: str
    file_unit: str
    unit: str
    bodies: tuple[BodyReport, ...]
    products: dict[str, MassProperties] = field(default_factory=dict)
    total: MassProperties | None = None
    validation: tuple[ValidationMatch, ...] = ()
    verdict: Verdict | None = None  # the file's (analysis/verdicts.py), when both engines ran
    masses: "MassReport | None" = None  # materials, mass per body and assembly node, overlaps

    def worst_rim_vs_occt(self) -> dict[str, float] | None:
        """The largest RIM-vs-OCCT-adaptive difference per quantity over the bodies compared."""
        cmp = [b.comparison()["occt_adaptive"] for b in self.bodies if "occt_adaptive" in b.comparison()]
        if not cmp:
            return None
        return {q: max(c[q] for c in cmp) for q in ("volume", "area", "centroid", "inertia")}

    def statuses(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for b in self.bodies:
            out[str(b.status)] = out.get(str(b.status), 0) + 1
        return out

    def to_dict(self) -> dict:
        m = self.masses
        solids = [b.to_dict() for b in self.bodies]
        if m is not None:
            for d, bm in zip(solids, m.bodies):
                d.update(bm.to_dict())
        mass_unit = (m.mass_unit if m is not None and any(b.props is not None for b in m.bodies) else None)
        return {
            "file": self.path, "file_unit": self.file_unit, "unit": self.unit,
            "units": units_block(self.unit, self.file_unit, mass_unit),
            **({"verdict": str(self.verdict)} if self.verdict is not None else {}),
            "solids": solids,
            **({"mass": m.to_dict()} if m is not None else {}),
            "products": {k: mass_dict(v) for k, v in self.products.items()},
            "total": mass_dict(self.total) if self.total is not None else None,
            "validation_properties": [v.to_dict() for v in self.validation],
            "comparison": {"solids_compared": sum(1 for b in self.bodies if "occt_adaptive" in b.comparison()),
                           "worst_rim_vs_occt_adaptive": self.worst_rim_vs_occt(), "statuses": self.statuses()},
        }


def centroid_scale(p: MassProperties) -> float:
    """The length a centroid difference is judged against: |centroid| or the volume's cube root."""
    return max(float(np.linalg.norm(p.centroid)), abs(p.volume) ** (1 / 3))
