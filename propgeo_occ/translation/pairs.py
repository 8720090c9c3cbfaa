"""Translation comparison: model A (native, or the file sent) against model B (translated, or
the file received), body by body and face by face.

load both → bodies as our solids in one unit → RIM properties → match → per pair: property
differences against the two results' own precision and the tolerances, deviation both ways,
face-level findings → :class:`Comparison` (typed; serialised only by the report writers).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path

import numpy as np

from ..brep import Solid
from ..errors import PropgeoError
from ..progress import stage
from ..properties import MassProperties, mass_properties
from ..settings import LENGTH_UNITS, CompareSettings
from .deviation import Deviation, DistanceField, deviation
from .matching import Item, match_bodies
from ..properties.compare import QUANTITIES, relative_differences

ROUND_OFF = 64 * np.finfo(float).eps


class PairVerdict(StrEnum):
    """From best to worst; a pair's verdict is the worst of its quantities' and deviation's."""

    EQUAL = "equal within the files' own precision"
    WITHIN = "within tolerance"
    UNDECIDED = "not decided (deviation incomplete)"
    DIFFERS = "differs"

    @property
    def is_failure(self) -> bool:
        return self in (PairVerdict.DIFFERS, PairVerdict.UNDECIDED)


@dataclass(frozen=True, slots=True)
class Reason:
    """Why a pair got its verdict: which quantity (or the deviation, or the scale), its value,
    the limit it was judged against and the verdict it gives on its own. ``text`` says the same
    in words (text, JSON and HTML print it as it is)."""

    what: str  # "volume", "area", "centroid", "inertia", "deviation", "sampling", "scale"
    verdict: PairVerdict
    value: float
    limit: float
    text: str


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
    scale: float = 1.0  # B is A scaled by this (a wrongly declared unit): always "differs"
    materials: tuple = (None, None)  # each side's material as its file gives it: (name, kg/m³) or None

    @property
    def hausdorff(self) -> float:
        return max(self.deviation_ab.max, self.deviation_ba.max)

    @property
    def complete(self) -> bool:
        return self.deviation_ab.complete and self.deviation_ba.complete

    @property
    def deviation_verdict(self) -> PairVerdict:
        if self.hausdorff > max(self.deviation_tolerance, self.deviation_allowed):
            return PairVerdict.DIFFERS  # a deviation found is one reached: incomplete or not
        if not self.complete:
            return PairVerdict.UNDECIDED  # faces not sampled can never support "equal"
        # within the files' own precision is never "differs", whatever the tolerance
        return PairVerdict.EQUAL if self.hausdorff <= self.deviation_allowed else PairVerdict.WITHIN

    @property
    def verdict(self) -> PairVerdict:
        return _worst(self.all_reasons())

    @property
    def reasons(self) -> tuple[Reason, ...]:
        """The reasons that decide the verdict (those that give it on their own)."""
        rs = self.all_reasons()
        v = _worst(rs)
        return tuple(r for r in rs if r.verdict is v)

    def all_reasons(self) -> tuple[Reason, ...]:
        """One reason per quantity, one for the deviation (and the scale, if any)."""
        out = []
        for d in self.differences:
            v = d.verdict
            limit = d.allowed if v is PairVerdict.EQUAL else d.tolerance
            rel = {"volume": "relative", "area": "relative", "centroid": "relative to the size",
                   "inertia": "relative to the largest component"}[d.quantity]
            how = {PairVerdict.EQUAL: f"within the two results' own estimates {_f(d.allowed)}",
                   PairVerdict.WITHIN: f"beyond the estimates {_f(d.allowed)}, within the tolerance {_f(d.tolerance)}",
                   PairVerdict.DIFFERS: f"beyond the tolerance {_f(d.tolerance)} (estimates {_f(d.allowed)})"}[v]
            out.append(Reason(d.quantity, v, d.relative, limit, f"{d.quantity} differs by {_f(d.relative)} {rel}: {how}"))
        v = self.deviation_verdict
        ab, ba = self.deviation_ab, self.deviation_ba
        side, dv = ("A→B", ab) if ab.max >= ba.max else ("B→A", ba)
        where = ""
        if dv.max > 0 and dv.faces:
            w = dv.worst(1)[0]
            where = f" {side} at ({', '.join(f'{x:.6g}' for x in w.where)}) on face {w.index + 1} of {side[0]}"
        if v is PairVerdict.UNDECIDED:
            n_a = len(ab.faces) + len(ba.faces)
            text = (f"deviation incomplete: the time budget stopped sampling after {ab.points + ba.points} points on "
                    f"{n_a} faces ({self.faces.not_sampled} faces not sampled); its max so far {_f(self.hausdorff)} "
                    f"cannot support equal (tolerance {_f(self.deviation_tolerance)})")
            out.append(Reason("sampling", v, self.hausdorff, self.deviation_tolerance, text))
        else:
            limit = self.deviation_allowed if v is PairVerdict.EQUAL else self.deviation_tolerance
            how = {PairVerdict.EQUAL: f"within the files' own precision {_f(self.deviation_allowed)}",
                   PairVerdict.WITHIN: f"beyond the files' precision {_f(self.deviation_allowed)}, within the tolerance "
                                       f"{_f(self.deviation_tolerance)}",
                   PairVerdict.DIFFERS: f"beyond the tolerance {_f(self.deviation_tolerance)}"}[v]
            out.append(Reason("deviation", v, self.hausdorff, limit, f"max deviation {_f(self.hausdorff)}{where}: {how}"))
        if self.scale != 1.0:
            out.append(Reason("scale", PairVerdict.DIFFERS, self.scale, 1.0,
                              f"B is A scaled by {self.scale:.6g} (a length unit declared wrongly?)"))
        material = _material_reason(*self.materials, self.props_a.volume)
        if material is not None:
            out.append(material)
        return tuple(out)


MATERIAL_RTOL = 1e-9  # densities that differ by more than this are another material


def _material_reason(a, b, volume: float) -> Reason | None:
    """A material changed, lost or gained between the two files (None: the same, or none either side)."""
    if a is None and b is None:
        return None
    text = lambda m: "none" if m is None else f"{m[0] or 'unnamed'} ({'no density' if m[1] is None else f'{m[1]:.6g} kg/m³'})"  # noqa: E731
    if a is not None and b is not None and a[1] is not None and b[1] is not None:
        rel = abs(a[1] - b[1]) / max(a[1], b[1])
        if rel > MATERIAL_RTOL:
            return Reason("material", PairVerdict.DIFFERS, rel, MATERIAL_RTOL,
                          f"the material changed: A {text(a)}, B {text(b)}; the mass differs by {_f(rel)} relative")
        if (a[0] or "").strip().lower() != (b[0] or "").strip().lower() and a[0] and b[0]:
            return Reason("material", PairVerdict.WITHIN, 0.0, MATERIAL_RTOL,
                          f"the material's name changed (A {a[0]!r}, B {b[0]!r}), its density did not")
        return None
    return Reason("material", PairVerdict.WITHIN, 1.0, MATERIAL_RTOL,
                  f"only one file gives the material: A {text(a)}, B {text(b)} (its mass is not in the other)")


def _worst(reasons) -> PairVerdict:
    order = list(PairVerdict)
    return max((r.verdict for r in reasons), key=order.index)


def _f(x: float) -> str:
    return f"{x:.3g}" if math.isfinite(x) else "—"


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
    placement: np.ndarray | None = None  # (4, 4) in the model unit: where the shape's definition is placed
    material: tuple | None = None  # (name, density kg/m³ or None) as the file gives it


def _placed(shape, f: float) -> np.ndarray:
    """Where a body's shape definition is placed, as a 4×4 map in the model unit."""
    from ..occ.shapes import location_matrix

    m = location_matrix(shape)
    m[:3, 3] *= f
    return m


def _moved(dv: Deviation, m: np.ndarray, shift: float = 0.0) -> Deviation:
    """A deviation computed for one instance, carried to another by the rigid map ``m`` (4×4):
    the points move. ``shift``: the other instance's pair is placed relative to each other
    differently by at most this (a displacement of B's points): every distance lies within it
    of the one computed, so the max reported drops by it (it stays one reached or below) and the
    bound above the true max grows by it."""
    def pt(w):
        w = np.asarray(w, float)
        return tuple(float(x) for x in (m[:3, :3] @ w + m[:3, 3])) if np.all(np.isfinite(w)) else tuple(w)

    faces = tuple(dataclasses.replace(fd, where=pt(fd.where), max=max(fd.max - shift, 0.0), cover=fd.cover + 2 * shift)
                  for fd in dv.faces)
    cloud = None if dv.cloud is None else (dv.cloud[0] @ m[:3, :3].T + m[:3, 3], dv.cloud[1])
    return dataclasses.replace(dv, where=pt(dv.where), faces=faces, cloud=cloud, seconds=0.0,
                               max=max(dv.max - shift, 0.0), bound=dv.bound + shift)


def _shift(rel0: np.ndarray, rel: np.ndarray, corners: np.ndarray, pa: np.ndarray) -> float:
    """How far B's points move, in the frame the pair is compared in (A's placement ``pa``),
    between two relative placements (4×4) of its definition in A's: the largest displacement
    at the corners of a box around its definition (homogeneous, (8, 4)); the displacement is
    affine, so its largest length over the box is at a corner (a placement that scales is
    measured with its scale)."""
    return float(np.linalg.norm(corners @ (pa @ (rel - rel0))[:3].T, axis=1).max())


def _box_corners(solid, placement: np.ndarray) -> np.ndarray:
    """(8, 4) the corners of a solid's box, taken back by its placement into its definition's frame."""
    lo, hi = solid.box()
    c = np.array([[x, y, z, 1.0] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    return c @ np.linalg.inv(placement).T


REUSE_SHIFT = 1e-3  # of the files' own precision: instances placed alike to within it share one deviation


def _definitions(bodies: list[_Body]) -> list[int]:
    """Each body's first body with the same shape definition (instances of one part share it)."""
    from ..occ.shapes import same_definition

    out: list[int] = []
    for i, b in enumerate(bodies):
        out.append(next((k for k in range(i) if out[k] == k and same_definition(bodies[k].shape, b.shape)), i))
    return out


def _bodies(model, f: float, side: str) -> tuple[list[_Body], list[Unmatched]]:
    from ..occ.face_types import surface_types
    from ..occ.load import body_solid

    from ..analysis.mass_report import _file_materials

    out, skipped = [], []
    mats = _file_materials(model, model.bodies)
    for b, fm in zip(model.bodies, mats):
        solid = body_solid(b, f)
        if isinstance(solid, str):
            skipped.append(Unmatched(side, b.name, f"not compared: {solid}"))
            continue
        try:
            props = mass_properties(solid)
        except PropgeoError as exc:
            skipped.append(Unmatched(side, b.name, f"not compared: {exc}"))
            continue
        out.append(_Body(b.name, solid, props, surface_types(b.shape), b.shape, solid.precision, _placed(b.shape, f),
                         (fm.name, fm.density) if fm is not None else None))
    return out, skipped


def _model(x, units: str | None):
    from ..occ.load import StepModel, load_step

    if isinstance(x, StepModel):
        return x
    if isinstance(x, (str, Path)):
        return load_step(x, units)
    raise PropgeoError(f"compare takes paths or StepModels, got {type(x).__name__}")


def _differences(pa: MassProperties, pb: MassProperties, size: float, tol: float) -> tuple[Difference, ...]:
    """B's differences from A (the reference) as :mod:`propgeo_occ.properties.compare` defines
    them, each with what the two results leave open (their estimates and the files' precision
    bands, the band the verdicts use), in the same measure."""
    ea, eb, fa, fb = pa.error, pb.error, pa.file_precision, pb.file_precision
    rel = relative_differences(pb, pa, size)
    i_scale = float(np.abs(pa.inertia).max()) or 1.0
    allowed = {"volume": (ea.volume + eb.volume + fa.volume + fb.volume) / abs(pa.volume),
               "area": (ea.area + eb.area + fa.area + fb.area) / pa.area,
               "centroid": float(np.abs(ea.centroid).max() + np.abs(eb.centroid).max() + np.abs(fa.centroid).max()
                                 + np.abs(fb.centroid).max()) / size,
               "inertia": float(np.abs(ea.inertia).max() + np.abs(eb.inertia).max() + np.abs(fa.inertia).max()
                                + np.abs(fb.inertia).max()) / i_scale}
    return tuple(Difference(q, rel[q], allowed[q], tol) for q in QUANTITIES)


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
    from ..occ.distance import ExactDistance

    t0 = time.perf_counter()
    ma = _model(a, settings.units)
    mb = _model(b, settings.units or ma.unit[0])
    unit = settings.units or ma.unit[0]
    mm = LENGTH_UNITS[unit]
    f = 1.0 / mm  # model units per mm
    bodies_a, skip_a = _bodies(ma, f, "A")
    bodies_b, skip_b = _bodies(mb, f, "B")
    boxes = np.array([bd.solid.control_box() for bd in bodies_a or bodies_b]).reshape(-1, 2, 3)  # A's size (B may be scaled)
    size = float(np.linalg.norm(boxes[:, 1].max(0) - boxes[:, 0].min(0))) if len(boxes) else 1.0
    stage(f"compare: matching {len(bodies_a)} bodies of A to {len(bodies_b)} of B")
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
    placed = []  # per pair: A's and B's shapes with the maps from their coordinates (mm) to A's frame
    fields: dict[int, DistanceField] = {}
    def_a, def_b = _definitions(bodies_a), _definitions(bodies_b)
    global_b = np.eye(4)  # B's bodies into A's frame
    global_b[:3, :3], global_b[:3, 3] = m.rotation / m.scale, m.shift
    done: dict[tuple, list] = {}  # (definition of A, of B) → [(relative placement, A's placement, B's box corners, ab, ba)]
    for k, (i, j, cost) in enumerate(m.pairs):
        ba_, bb_ = bodies_a[i], bodies_b[j]
        stage(f"compare: deviation of pair {k + 1} of {len(m.pairs)} ({ba_.name})")
        pa, pb = ba_.placement, global_b @ bb_.placement
        rel = np.linalg.solve(pa, pb)  # B's definition placed in A's definition frame
        same = m.scale == 1.0 and not m.moved
        solid_b = bb_.solid if same else bb_.solid.transformed(m.rotation / m.scale, m.shift)
        props_b = bb_.props if same else mass_properties(solid_b)
        body_size = ba_.solid.size
        dev_tol = settings.deviation * body_size
        allowed = ba_.precision + bb_.precision / m.scale + ROUND_OFF * body_size
        # OCCT's BRepExtrema for the few distances our projections leave unsettled: A's points
        # into B's shape (mm, in its own placement) and back
        to_b = ExactDistance(bb_.shape, m.scale * m.rotation.T / f, -m.scale * m.rotation.T @ m.shift / f, f / m.scale)
        to_a = ExactDistance(ba_.shape, np.eye(3) / f, np.zeros(3), f)
        # another instance of the same pair of definitions, placed alike (to a sliver of the
        # files' precision): its deviation moved here, not recomputed
        near = [(_shift(r0, rel, c0, pa), p0, ab0, ba0) for r0, p0, c0, ab0, ba0 in done.get((def_a[i], def_b[j]), [])]
        near = [x for x in near if x[0] <= REUSE_SHIFT * allowed]
        if near:
            shift, p0, ab0, ba0 = min(near, key=lambda x: x[0])
            move = pa @ np.linalg.inv(p0)
            ab, ba = _moved(ab0, move, shift), _moved(ba0, move, shift)
        else:
            fa = DistanceField(ba_.solid)
            if j not in fields:
                fields[j] = DistanceField(solid_b)
            fb = fields[j]
            ab = deviation(fa, fb, budget=settings.budget, tol=dev_tol, exact=to_b)
            ba = deviation(fb, fa, budget=settings.budget, tol=dev_tol, exact=to_a)
            if ab.complete and ba.complete:
                done.setdefault((def_a[i], def_b[j]), []).append((rel, pa, _box_corners(solid_b, pb), ab, ba))
        pairs.append(PairReport(
            ba_.name, bb_.name, ba_.props, props_b, _differences(ba_.props, props_b, body_size, settings.properties),
            ab, ba, dev_tol, allowed,
            _findings(ba_, bb_, ab, ba, dev_tol), cost, m.scale, (ba_.material, bb_.material),
        ))
        placed.append((ba_.shape, (f * np.eye(3), np.zeros(3)), bb_.shape, (f * m.rotation / m.scale, m.shift)))
    unmatched = (skip_a + skip_b + [Unmatched("A", bodies_a[i].name, "no body of B matches it") for i in m.unmatched_a]
                 + [Unmatched("B", bodies_b[j].name, "no body of A matches it") for j in m.unmatched_b])
    shapes = {"A": [x.shape for x in bodies_a], "B": [x.shape for x in bodies_b], "pairs": placed}
    return Comparison(str(ma.path), str(mb.path), unit, tuple(pairs), tuple(unmatched), m.by, m.scale, settings,
                      time.perf_counter() - t0, tuple(notes), shapes)
