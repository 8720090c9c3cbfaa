"""Translation comparison: model A (native, or the file sent) against model B (translated, or
the file received), body by body and face by face.

load both → bodies as our solids in one unit → RIM properties → match → per pair: property
differences against the two results' own precision and the tolerances, deviation both ways,
face-level findings → :class:`Comparison` (typed; serialised only by the report writers).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path

import numpy as np

from ..brep import Solid
from ..errors import PropgeoError
from ..properties import MassProperties, mass_properties
from ..settings import LENGTH_UNITS, CompareSettings
from .deviation import Deviation, DistanceField, deviation
from .matching import Item, match_bodies

QUANTITIES = ("volume", "area", "centroid", "inertia")
ROUND_OFF = 64 * np.finfo(float).eps


class PairVerdict(StrEnum):
    EQUAL = "equal within the files' own precision"
    WITHIN = "within tolerance"
    DIFFERS = "differs"

    @property
    def is_failure(self) -> bool:
        return self is PairVerdict.DIFFERS


@dataclass(frozen=True, slots=True)
class Difference:
    """One quantity of a pair: relative difference, what the two estimates allow, the tolerance."""

    quantity: str
    relative: float
    allowed: float  # by the two results' own error estimates (quadrature and file precision)
    tolerance: float

    @property
    def verdict(self) -> PairVerdict:
        if self.relative <= self.allowed + ROUND_OFF:
            return PairVerdict.EQUAL
        return PairVerdict.WITHIN if self.relative <= self.tolerance else PairVerdict.DIFFERS


@dataclass(frozen=True, slots=True)
class FaceFindings:
    """Face-level findings of a pair (face indices as in each body, 0-based)."""

    types_a: dict[str, int]
    types_b: dict[str, int]
    changed: tuple[tuple[int, str, int, str], ...]  # (face of A, its type, face of B, its type)
    split: tuple[tuple[int, tuple[int, ...]], ...]  # a face of A that is several faces of B
    merged: tuple[tuple[int, tuple[int, ...]], ...]  # a face of B that is several faces of A
    missing_in_b: tuple[int, ...]  # faces of A with no counterpart in B within the tolerance (most of their area)
    missing_in_a: tuple[int, ...]
    partly_b: tuple[int, ...] = ()  # faces of A only part of which (≤ half their area) is beyond the tolerance
    partly_a: tuple[int, ...] = ()
    not_sampled: int = 0  # faces the time budget left out


@dataclass(frozen=True, slots=True)
class PairReport:
    a: str
    b: str
    props_a: MassProperties
    props_b: MassProperties
    differences: tuple[Difference, ...]
    deviation_ab: Deviation
    deviation_ba: Deviation
    deviation_tolerance: float  # in the model unit
    deviation_allowed: float  # the files' own precision (edge tolerances), model unit
    faces: FaceFindings
    match_cost: float
    reasons: tuple[str, ...] = ()

    @property
    def hausdorff(self) -> float:
        return max(self.deviation_ab.max, self.deviation_ba.max)

    @property
    def deviation_verdict(self) -> PairVerdict:
        if self.hausdorff <= self.deviation_allowed:
            return PairVerdict.EQUAL
        return PairVerdict.WITHIN if self.hausdorff <= self.deviation_tolerance else PairVerdict.DIFFERS

    @property
    def verdict(self) -> PairVerdict:
        order = list(PairVerdict)
        worst = max([d.verdict for d in self.differences] + [self.deviation_verdict], key=order.index)
        return PairVerdict.DIFFERS if self.reasons else worst


@dataclass(frozen=True, slots=True)
class Unmatched:
    side: str  # "A" or "B"
    name: str
    why: str


@dataclass(frozen=True, slots=True)
class Comparison:
    path_a: str
    path_b: str
    unit: str
    pairs: tuple[PairReport, ...]
    unmatched: tuple[Unmatched, ...]
    matched_by: str
    scale: float
    settings: CompareSettings
    seconds: float
    notes: tuple[str, ...] = ()
    shapes: dict = field(default_factory=dict, compare=False, repr=False)  # for the pictures

    @property
    def verdict(self) -> PairVerdict:
        if self.unmatched or self.scale != 1.0 or not self.pairs:
            return PairVerdict.DIFFERS
        order = list(PairVerdict)
        return max((p.verdict for p in self.pairs), key=order.index)


@dataclass
class _Body:
    name: str
    solid: Solid
    props: MassProperties
    types: list[str]
    shape: object
    precision: float


def _bodies(model, f: float, side: str) -> tuple[list[_Body], list[Unmatched]]:
    from ..occ.face_types import surface_types

    out, skipped = [], []
    for b in model.bodies:
        if not b.has_volume or not b.faces or b.diagnostics:
            why = "no volume (an open shell)" if not b.has_volume else "; ".join(b.diagnostics) or "no faces converted"
            skipped.append(Unmatched(side, b.name, f"not compared: {why}"))
            continue
        solid = Solid(b.faces, b.name)
        solid = solid if f == 1.0 else solid.transformed(f * np.eye(3))
        try:
            props = mass_properties(solid)
        except PropgeoError as exc:
            skipped.append(Unmatched(side, b.name, f"not compared: {exc}"))
            continue
        out.append(_Body(b.name, solid, props, surface_types(b.shape), b.shape, solid.precision))
    return out, skipped


def _model(x, units: str | None):
    from ..occ.load import StepModel, load_step

    if isinstance(x, StepModel):
        return x
    if isinstance(x, (str, Path)):
        return load_step(x, units)
    raise PropgeoError(f"compare takes paths or StepModels, got {type(x).__name__}")


def _differences(pa: MassProperties, pb: MassProperties, size: float, tol: float) -> tuple[Difference, ...]:
    ea, eb = pa.error, pb.error
    i_scale = float(np.abs(pa.inertia).max()) or 1.0
    return (
        Difference("volume", abs(pa.volume - pb.volume) / abs(pa.volume), (ea.volume + eb.volume) / abs(pa.volume), tol),
        Difference("area", abs(pa.area - pb.area) / pa.area, (ea.area + eb.area) / pa.area, tol),
        Difference("centroid", float(np.linalg.norm(pa.centroid - pb.centroid)) / size,
                   float(np.linalg.norm(ea.centroid) + np.linalg.norm(eb.centroid)) / size, tol),
        Difference("inertia", float(np.abs(pa.inertia - pb.inertia).max()) / i_scale,
                   float(np.abs(ea.inertia).max() + np.abs(eb.inertia).max()) / i_scale, tol),
    )


def _findings(a: _Body, b: _Body, ab: Deviation, ba: Deviation, tol: float) -> FaceFindings:
    def counts(types):
        out: dict[str, int] = {}
        for t in types:
            out[t] = out.get(t, 0) + 1
        return dict(sorted(out.items()))

    changed, split, merged = [], [], []
    for fd in ab.faces:
        if fd.max > tol or not fd.nearest_faces:
            continue
        j, share = fd.nearest_faces[0]
        if share >= 0.5 and a.types[fd.index] != b.types[j]:
            changed.append((fd.index, a.types[fd.index], j, b.types[j]))
        many = tuple(k for k, s in fd.nearest_faces if s >= 0.1)
        if len(many) > 1:
            split.append((fd.index, many))
    for fd in ba.faces:
        many = tuple(k for k, s in fd.nearest_faces if s >= 0.1)
        if fd.max <= tol and len(many) > 1:
            merged.append((fd.index, many))
    return FaceFindings(counts(a.types), counts(b.types), tuple(changed), tuple(split), tuple(merged),
                        tuple(fd.index for fd in ab.faces if fd.max > tol and fd.beyond > 0.5),
                        tuple(fd.index for fd in ba.faces if fd.max > tol and fd.beyond > 0.5),
                        tuple(fd.index for fd in ab.faces if fd.max > tol and fd.beyond <= 0.5),
                        tuple(fd.index for fd in ba.faces if fd.max > tol and fd.beyond <= 0.5),
                        (len(a.solid.faces) - len(ab.faces)) + (len(b.solid.faces) - len(ba.faces)))


def compare(a, b, settings: CompareSettings = CompareSettings()) -> Comparison:
    """Compare model A with model B (paths or :class:`~propgeo_occ.occ.load.StepModel`).

    Parameters
    ----------
    a, b : the two models (A: the reference, e.g. the native export; B: the translation)
    settings : tolerances, matching limit, the deviation time budget, the unit

    Returns
    -------
    Comparison : matched pairs (properties, differences, deviation both ways, face findings),
        the bodies left unmatched on each side, how they were matched and any common scale

    Raises
    ------
    StepReadError : a file that cannot be read
    PropgeoError : an argument that is neither a path nor a model
    """
    t0 = time.perf_counter()
    ma = _model(a, settings.units)
    mb = _model(b, settings.units or ma.unit[0])
    unit = settings.units or ma.unit[0]
    mm = LENGTH_UNITS[unit]
    bodies_a, skip_a = _bodies(ma, 1.0 / mm, "A")
    bodies_b, skip_b = _bodies(mb, 1.0 / mm, "B")
    boxes = np.array([bd.solid.control_box() for bd in bodies_a or bodies_b]).reshape(-1, 2, 3)  # A's size (B may be scaled)
    size = float(np.linalg.norm(boxes[:, 1].max(0) - boxes[:, 0].min(0))) if len(boxes) else 1.0
    m = match_bodies([Item(x.name, x.props) for x in bodies_a], [Item(x.name, x.props) for x in bodies_b],
                     size=size, limit=settings.match)
    notes = []
    if m.moved:
        angle = math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(m.rotation) - 1) / 2))))
        notes.append(f"B's model is placed differently (rotated {angle:.6g}°, moved by "
                     f"({', '.join(f'{x:.6g}' for x in m.shift)}) {unit}, fitted to the matched bodies' centroids): "
                     "B is compared in A's frame")
    if m.scale != 1.0:
        notes.append(f"B is A scaled by {m.scale:.6g} (every body): a length unit declared wrongly? "
                     f"({Path(str(ma.path)).name}: {ma.file_unit[0]}, {Path(str(mb.path)).name}: {mb.file_unit[0]}); "
                     "bodies matched and compared after removing the scale")
    pairs = []
    fields: dict[int, DistanceField] = {}
    for i, j, cost in m.pairs:
        ba_, bb_ = bodies_a[i], bodies_b[j]
        same = m.scale == 1.0 and not m.moved
        solid_b = bb_.solid if same else bb_.solid.transformed(m.rotation / m.scale, m.shift)
        props_b = bb_.props if same else mass_properties(solid_b)
        body_size = ba_.solid.size
        fa = DistanceField(ba_.solid)
        fb = fields.setdefault(j, DistanceField(solid_b))
        dev_tol = settings.deviation * body_size
        ab = deviation(ba_.solid, fb, budget=settings.budget, tol=dev_tol)
        ba = deviation(solid_b, fa, budget=settings.budget, tol=dev_tol)
        pairs.append(PairReport(
            ba_.name, bb_.name, ba_.props, props_b, _differences(ba_.props, props_b, body_size, settings.properties),
            ab, ba, dev_tol, ba_.precision + bb_.precision / m.scale + ROUND_OFF * body_size,
            _findings(ba_, bb_, ab, ba, dev_tol), cost,
            (f"scaled by {m.scale:.6g}",) if m.scale != 1.0 else (),
        ))
    unmatched = (skip_a + skip_b + [Unmatched("A", bodies_a[i].name, "no body of B matches it") for i in m.unmatched_a]
                 + [Unmatched("B", bodies_b[j].name, "no body of A matches it") for j in m.unmatched_b])
    shapes = {"A": [x.shape for x in bodies_a], "B": [x.shape for x in bodies_b]}
    return Comparison(str(ma.path), str(mb.path), unit, tuple(pairs), tuple(unmatched), m.by, m.scale, settings,
                      time.perf_counter() - t0, tuple(notes), shapes)
