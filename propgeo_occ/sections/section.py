"""A 2D section in the paper's input form (Tables 1-2): numbered points plus segments
``(from, to, r)``. Validated, chained into closed loops, nested into outer boundaries and holes,
and oriented (material on the left: outer loops counter-clockwise, holes clockwise)."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import PropgeoError, SectionError
from ..io import regular_file
from ..nurbs import NurbsCurve
from ..settings import LENGTH_UNITS, TOL
from .segments import TWO_PI, Segment, contact_points



@dataclass(frozen=True, slots=True, eq=False)
class Loop:
    """A closed chain of segments, oriented with the section's material on its left.

    ``depth`` is the number of other loops enclosing it: even = outer boundary, odd = hole.
    """

    segments: tuple[Segment, ...]
    depth: int

    @property
    def is_hole(self) -> bool:
        return self.depth % 2 == 1

    @property
    def signed_area(self) -> float:
        return math.fsum(s.area_term() for s in self.segments)

    def curves(self) -> tuple[NurbsCurve, ...]:
        """The exact NURBS curves of the loop, in order, each running with the loop."""
        return tuple(s.to_nurbs() for s in self.segments)


@dataclass(frozen=True, slots=True, eq=False)
class Section:
    """A validated plane section. Build it with :meth:`from_table`, :meth:`from_dict` or
    :meth:`from_json`; every problem raises :class:`~propgeo_occ.errors.SectionError`.

    Attributes
    ----------
    points : (n, 2) float, the input points (P1 is row 0)
    segments : (m, 3) float, the input ``(from, to, r)`` rows, point numbers 1-based
    loops : the closed loops, oriented, outer boundaries and holes
    units : the declared length unit, or None
    tol : the absolute length tolerance used for closure and contact tests
    """

    points: np.ndarray
    segments: np.ndarray
    loops: tuple[Loop, ...]
    units: str | None
    tol: float

    # --- constructors -----------------------------------------------------------------------
    @classmethod
    def from_table(cls, points, segments, *, units: str | None = None, rel_tol: float = TOL.section_join) -> "Section":
        """Build from a point table and a segment table (1-based point numbers).

        ``rel_tol`` (default 1e-9) times the bounding-box diagonal of the points is the absolute
        tolerance for zero lengths, the half-chord radius check and segment contacts.
        """
        pts, segs = _parse_tables(points, segments)
        _check_magnitude(pts, segs)
        span = float(np.hypot(*(pts.max(0) - pts.min(0)))) if len(pts) else 0.0
        tol = rel_tol * max(span, np.finfo(float).tiny)
        segment_objs = _make_segments(pts, segs, tol)
        _check_point_use(pts, segs)
        chains = _chain_loops(segment_objs, segs)
        _check_contacts(chains, tol)
        loops = _nest_and_orient(chains)
        pts.flags.writeable = False
        segs.flags.writeable = False
        return cls(pts, segs, loops, units, tol)

    @classmethod
    def from_dict(cls, data: dict, *, rel_tol: float = TOL.section_join) -> "Section":
        """Build from ``{"points": [[x, y], ...], "segments": [[i, j, r], ...], "units": "mm"}``."""
        if not isinstance(data, dict) or "points" not in data or "segments" not in data:
            raise SectionError('section data must be an object with "points" and "segments"')
        units = data.get("units")
        if units is not None and (not isinstance(units, str) or units.lower() not in LENGTH_UNITS):
            raise SectionError(f'"units" must be one of {", ".join(LENGTH_UNITS)}, got {units!r}')
        _strict_rows(data["points"], "points", "[x, y]", (float,) * 2)
        _strict_rows(data["segments"], "segments", "[from, to, r]", (int, int, float))
        return cls.from_table(data["points"], data["segments"], units=units, rel_tol=rel_tol)

    @classmethod
    def from_json(cls, path: str | Path, *, rel_tol: float = TOL.section_join) -> "Section":
        """Read a section JSON file (see :meth:`from_dict` for the form).

        Parameters
        ----------
        path : the JSON file: ``{"points": [[x, y], ...], "segments": [[i, j, r], ...][, "units": "mm"]}``
        rel_tol : points closer than this times their box diagonal are one point

        Returns
        -------
        Section

        Raises
        ------
        SectionError : an unreadable file or an invalid section, naming the segment and points
        """
        path = Path(path)
        try:
            raw = regular_file(path, "section file").read_bytes()
        except PropgeoError as exc:
            raise SectionError(str(exc)) from None
        except OSError as exc:
            raise SectionError(f"cannot read section file {path}: {exc.strerror or exc}") from None
        try:
            text = raw.decode("utf-8-sig")
        except UnicodeDecodeError as exc:
            raise SectionError(f"{path}: not UTF-8 text (byte {exc.start}: binary, or UTF-16?)") from None
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise SectionError(f"{path}: not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})") from None
        except RecursionError:
            raise SectionError(f"{path}: JSON nested too deeply to be a section") from None
        try:
            return cls.from_dict(data, rel_tol=rel_tol)
        except SectionError as exc:
            raise SectionError(f"{path}: {exc}") from None

    def to_dict(self) -> dict:
        out = {
            "points": self.points.tolist(),
            "segments": [[int(i), int(j), float(r)] for i, j, r in self.segments],
        }
        if self.units:
            out["units"] = self.units
        return out

    def moved(self, angle_deg: float = 0.0, offset=(0.0, 0.0), mirror: bool = False) -> "Section":
        """The same section rotated by ``angle_deg`` about the origin, optionally mirrored in the
        x axis first, then translated. A mirror reverses every arc's turning sense."""
        pts = self.points * ([1.0, -1.0] if mirror else [1.0, 1.0])
        c, s = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
        pts = pts @ np.array([[c, -s], [s, c]]).T + np.asarray(offset, dtype=float)
        segs = self.segments.copy()
        if mirror:
            segs[:, 2] *= -1
        return Section.from_table(pts, segs, units=self.units)

    # --- derived ----------------------------------------------------------------------------
    def regions(self) -> tuple[tuple[Loop, tuple[Loop, ...]], ...]:
        """Each connected region: an outer loop and the holes directly inside it."""
        out = []
        for outer in self.outer_loops:
            holes = tuple(
                h for h in self.holes
                if h.depth == outer.depth + 1 and _winding(list(outer.segments), h.segments[0].point_at(1.0 / math.pi)) != 0
            )
            out.append((outer, holes))
        return tuple(out)

    @property
    def outer_loops(self) -> tuple[Loop, ...]:
        return tuple(l for l in self.loops if not l.is_hole)

    @property
    def holes(self) -> tuple[Loop, ...]:
        return tuple(l for l in self.loops if l.is_hole)

    def extent(self, direction) -> tuple[float, float]:
        """Exact min and max of ``direction · x`` over the boundary (arcs' bulges included)."""
        d = np.asarray(direction, dtype=float)
        ext = [s.extent(d) for l in self.loops for s in l.segments]
        return min(e[0] for e in ext), max(e[1] for e in ext)

    def bounding_box(self) -> np.ndarray:
        """Exact (2, 2) box ``[[xmin, ymin], [xmax, ymax]]``."""
        (x0, x1), (y0, y1) = self.extent([1.0, 0.0]), self.extent([0.0, 1.0])
        return np.array([[x0, y0], [x1, y1]])


# --- validation steps -------------------------------------------------------------------------
def _as_table(rows, what: str, form: str, width: int) -> np.ndarray:
    """Rows of numbers as an (n, width) float array, n >= 2, or a SectionError saying what."""
    try:
        table = np.array(rows, dtype=np.float64)
    except (TypeError, ValueError):
        raise SectionError(f"{what} must be a list of {form} numbers") from None
    if table.ndim != 2 or table.shape[1] != width or table.shape[0] < 2:
        raise SectionError(f"{what} must be a list of at least two {form} rows, got shape {table.shape}")
    return table


def _strict_rows(rows, name: str, form: str, kinds: tuple) -> None:
    """A JSON table must hold numbers as JSON numbers: ``"1"`` or ``true`` is an error, not a
    value (Python's bool is an int, so it is checked first)."""
    if not isinstance(rows, list):
        raise SectionError(f'"{name}" must be a list of {form}, got {type(rows).__name__}')
    for k, row in enumerate(rows, start=1):
        if not isinstance(row, list) or len(row) != len(kinds):
            raise SectionError(f"{name} entry {k} must be {form}, got {row!r}")
        for v, kind in zip(row, kinds):
            ok = not isinstance(v, bool) and (isinstance(v, int) if kind is int else isinstance(v, (int, float)))
            if not ok:
                what = "an integer point number" if kind is int else "a number"
                raise SectionError(f"{name} entry {k} ({row!r}): {v!r} is not {what}")


def _parse_tables(points, segments) -> tuple[np.ndarray, np.ndarray]:
    pts = _as_table(points, "points", "[x, y]", 2)
    bad = np.flatnonzero(~np.all(np.isfinite(pts), axis=1))
    if bad.size:
        i = int(bad[0])
        raise SectionError(f"point P{i + 1} is not finite: {pts[i].tolist()}")
    segs = _as_table(segments, "segments", "[from, to, r]", 3)
    for k, (i, j, r) in enumerate(segs, start=1):
        if not math.isfinite(r):
            raise SectionError(f"segment {k}: radius is not finite ({r})")
        for q in (i, j):
            if not (math.isfinite(q) and q == int(q) and 1 <= q <= len(pts)):
                raise SectionError(f"segment {k}: point number {q:g} is not one of P1..P{len(pts)}")
        if i == j:
            raise SectionError(f"segment {k} (P{int(i)}-P{int(j)}) starts and ends at the same point")
    return pts, segs


# A section's second moments go as length⁴: beyond these sizes they overflow float64, or fall
# into its subnormal range, so such a section is refused instead of given inf or lost digits.
LARGEST_SIZE = 2.0**250   # about 1.8e75
SMALLEST_SIZE = 2.0**-240  # about 5.7e-73


def _check_magnitude(pts: np.ndarray, segs: np.ndarray) -> None:
    if not len(pts):
        return
    big = float(max(np.abs(pts).max(), np.abs(segs[:, 2]).max() if len(segs) else 0.0))
    if big > LARGEST_SIZE:
        i = int(np.argmax(np.abs(pts).max(1)))
        raise SectionError(f"coordinates up to {big:.3g} (point P{i + 1}): the section's second moments would "
                           "overflow float64; give it in larger units")
    span = float(np.abs(pts.max(0) - pts.min(0)).max())
    if span < SMALLEST_SIZE:
        raise SectionError(f"the section spans only {span:.3g}: its second moments would underflow float64; "
                           "give it in smaller units")


def _make_segments(pts: np.ndarray, segs: np.ndarray, tol: float) -> list[Segment]:
    out = []
    for k, (i, j, r) in enumerate(segs, start=1):
        i, j = int(i), int(j)
        seg = Segment(pts[i - 1], pts[j - 1], float(r), k, (f"P{i}", f"P{j}"))
        c = seg.chord
        if c <= tol:
            raise SectionError(f"{seg.where} has zero length (the points coincide: {pts[i - 1].tolist()})")
        if seg.is_arc and abs(seg.radius) < 0.5 * c - tol:
            raise SectionError(
                f"{seg.where}: arc radius |r| = {abs(seg.radius):g} is smaller than half the chord "
                f"({0.5 * c:g}); no circle of that radius passes through "
                f"{seg.labels[0]} {pts[i - 1].tolist()} and {seg.labels[1]} {pts[j - 1].tolist()}"
            )
        if seg.is_arc and abs(abs(seg.radius) - 0.5 * c) <= tol:
            # Within tol of a half circle: make it exact. The sweep of a near-half circle is
            # ill-conditioned in (chord, radius) (an error δ in r moves it by √δ), its points are not.
            seg = Segment(seg.start, seg.end, math.copysign(0.5 * c, seg.radius), k, seg.labels)
        out.append(seg)
    return out


def _check_point_use(pts: np.ndarray, segs: np.ndarray) -> None:
    ends = segs[:, :2].astype(int).ravel()
    uses = np.bincount(ends, minlength=len(pts) + 1)[1:]
    for p in range(1, len(pts) + 1):
        n = int(uses[p - 1])
        if n == 2:
            continue
        which = [k + 1 for k in range(len(segs)) if p in segs[k, :2].astype(int)]
        names = ", ".join(f"{k} (P{int(segs[k - 1, 0])}-P{int(segs[k - 1, 1])})" for k in which)
        if n == 0:
            raise SectionError(f"point P{p} is used by no segment (every point must join two segments)")
        if n == 1:
            raise SectionError(
                f"open loop: point P{p} ends only segment {names}; no other segment continues from it"
            )
        raise SectionError(f"point P{p} is used by {n} segments ({names}); a boundary point joins exactly two")


def _chain_loops(segments: list[Segment], segs: np.ndarray) -> list[list[Segment]]:
    """Chain segments into closed loops, reversing any that run against their neighbours."""
    by_point: dict[int, list[int]] = {}
    for k, (i, j, _) in enumerate(segs):
        by_point.setdefault(int(i), []).append(k)
        by_point.setdefault(int(j), []).append(k)
    used = np.zeros(len(segments), dtype=bool)
    loops = []
    for first in range(len(segments)):
        if used[first]:
            continue
        chain = []
        k, at = first, int(segs[first, 0])
        while not used[k]:
            used[k] = True
            i, j = int(segs[k, 0]), int(segs[k, 1])
            seg = segments[k] if i == at else segments[k].reversed()
            at = j if i == at else i
            chain.append(seg)
            nxt = [m for m in by_point[at] if m != k]
            k = nxt[0]
        loops.append(chain)
    return loops


def _bbox(seg: Segment) -> np.ndarray:
    (x0, x1), (y0, y1) = seg.extent(np.array([1.0, 0.0])), seg.extent(np.array([0.0, 1.0]))
    return np.array([x0, y0, x1, y1])


def box_pairs(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Index pairs (i < j) of boxes (n, 2) that overlap, by sort and sweep along x: memory and
    time grow with the number of candidate pairs, not with n² (10^5 segments take seconds)."""
    order = np.argsort(lo[:, 0], kind="stable")
    lo_s, hi_s = lo[order], hi[order]
    end = np.searchsorted(lo_s[:, 0], hi_s[:, 0], side="right")  # boxes starting before i ends
    count = np.maximum(end - np.arange(len(order)) - 1, 0)
    first = np.repeat(np.arange(len(order)), count)
    second = first + 1 + (np.arange(first.size) - np.repeat(np.cumsum(count) - count, count))
    keep = (lo_s[second, 1] <= hi_s[first, 1]) & (lo_s[first, 1] <= hi_s[second, 1])
    a, b = order[first[keep]], order[second[keep]]
    return np.column_stack([np.minimum(a, b), np.maximum(a, b)])


def _check_contacts(chains: list[list[Segment]], tol: float) -> None:
    """Reject crossing, touching or overlapping segments (self-intersection, loops that touch
    or overlap, also at a single vertex). Only consecutive segments of one loop may meet, and
    only at their common vertex.

    Broad phase: box overlap by sort and sweep; narrow phase: exact line/arc intersection for
    the candidate pairs only.
    """
    flat = [(li, k, len(chain), s) for li, chain in enumerate(chains) for k, s in enumerate(chain)]
    boxes = np.array([_bbox(s) for *_, s in flat])
    for a, b in box_pairs(boxes[:, :2] - tol, boxes[:, 2:] + tol):  # over candidate pairs only
        (la, ka, na, s), (lb, kb, _, t) = flat[a], flat[b]
        adjacent = la == lb and ((ka - kb) % na in (1, na - 1))
        shared = [p for p in (s.start, s.end) if any(np.array_equal(p, q) for q in (t.start, t.end))] if adjacent else []
        pts = contact_points(s, t, tol)
        kind = "self-intersection" if la == lb else "overlapping loops"
        if isinstance(pts, str):
            raise SectionError(f"{kind}: {s.where} and {t.where} overlap along a common piece")
        for p in pts:
            if all(math.hypot(*(p - q)) > 10 * tol for q in shared):
                raise SectionError(
                    f"{kind}: {s.where} and {t.where} meet at ({p[0]:.6g}, {p[1]:.6g})"
                )


def _winding(chain: list[Segment], q: np.ndarray) -> int:
    return round(math.fsum(s.winding_angle(q) for s in chain) / TWO_PI)


def _nest_and_orient(chains: list[list[Segment]]) -> tuple[Loop, ...]:
    """Each chain's nesting depth and orientation (material on the left). Only the chains whose
    box holds a chain's sample point are tested for containing it (sorted by the boxes' left
    sides, then the box test vectorised), so disjoint loops cost about n log n; the signed areas
    are taken about the figure's own centre, so a figure far from the origin keeps its digits."""
    boxes = np.array([[min(b[k] for b in bb) if k < 2 else max(b[k] for b in bb) for k in range(4)]
                      for bb in ([_bbox(s) for s in chain] for chain in chains)]).reshape(-1, 4)
    centre = 0.5 * (boxes[:, :2].min(axis=0) + boxes[:, 2:].max(axis=0)) if len(boxes) else np.zeros(2)
    # a generic point of each loop (not a vertex: symmetric input puts vertices on chords)
    q = np.array([chain[0].point_at(1.0 / math.pi) for chain in chains]).reshape(-1, 2)
    order = np.argsort(boxes[:, 0])
    depth = np.zeros(len(chains), int)
    for a in range(0, len(chains), 512):  # chunks of points against the boxes starting left of them
        qa = q[a:a + 512]
        cand = order[:int(np.searchsorted(boxes[order, 0], qa[:, 0], side="right").max(initial=0))]
        b = boxes[cand]
        inside = ((b[None, :, 0] <= qa[:, None, 0]) & (b[None, :, 2] >= qa[:, None, 0])
                  & (b[None, :, 1] <= qa[:, None, 1]) & (b[None, :, 3] >= qa[:, None, 1]))
        for r, c in zip(*np.nonzero(inside)):
            i, j = a + int(r), int(cand[c])
            if i != j and _winding(chains[j], q[i]) != 0:
                depth[i] += 1
    loops = []
    for i, chain in enumerate(chains):
        area = math.fsum(s.area_term(centre) for s in chain)
        want_ccw = depth[i] % 2 == 0
        if (area > 0) != want_ccw:
            chain = [s.reversed() for s in reversed(chain)]
        loops.append(Loop(tuple(chain), int(depth[i])))
    return tuple(loops)
