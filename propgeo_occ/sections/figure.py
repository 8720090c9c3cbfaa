"""A plane figure bounded by closed loops of NURBS curves: the general input of the section
properties (a :class:`Section` of lines and arcs, a DXF drawing with ellipses and splines, a
planar face of a STEP file).

Loops are oriented with the material on their left (outer boundaries counter-clockwise, holes
clockwise) and know their nesting depth. Figures built from free curves are checked here:
chaining within a stated tolerance, duplicates, crossings and overlaps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import SectionError
from ..nurbs import NurbsCurve
from ..nurbs.bezier import bernstein, bezier_segments
from .section import Section, box_pairs

SAMPLES_PER_PIECE = 48  # polyline used for nesting and crossing tests of free curves


@dataclass(frozen=True, slots=True, eq=False)
class FigureLoop:
    """A closed chain of 2D NURBS curves, each running with the loop; ``labels`` name where each
    curve came from (``segment 3 (P3-P4)``, ``LINE #1F``) for messages and reports."""

    curves: tuple[NurbsCurve, ...]
    labels: tuple[str, ...]
    depth: int

    @property
    def is_hole(self) -> bool:
        return self.depth % 2 == 1


@dataclass(frozen=True, slots=True, eq=False)
class PlaneFigure:
    """Oriented, nested loops plus provenance.

    ``frame`` is ``(origin, x_axis, y_axis)`` in 3D when the figure is a planar face of a solid
    (its coordinates are then in that frame), else None.
    """

    loops: tuple[FigureLoop, ...]
    units: str | None = None
    source: str = ""
    frame: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def in_part(self, point=None, direction=None) -> np.ndarray:
        """A point (or a direction) of the figure's plane coordinates in the part's 3D frame
        (for a planar face of a solid; ``frame`` must be set)."""
        if self.frame is None:
            raise ValueError("the figure has no 3D frame")
        o, ex, ey = (np.asarray(v, float) for v in self.frame)
        if point is not None:
            return o + point[0] * ex + point[1] * ey
        return direction[0] * ex + direction[1] * ey

    @classmethod
    def from_section(cls, section: Section, source: str = "") -> "PlaneFigure":
        loops = tuple(
            FigureLoop(loop.curves(), tuple(s.where for s in loop.segments), loop.depth)
            for loop in section.loops
        )
        return cls(loops, section.units, source)

    @classmethod
    def from_loops(cls, loops, labels=None, *, units=None, source="", frame=None) -> "PlaneFigure":
        """From already chained closed loops (each a sequence of curves, end to end): orient and
        nest them. Used for faces whose wires are chained by the modeller."""
        labels = labels or [[f"loop {i + 1} curve {j + 1}" for j in range(len(l))] for i, l in enumerate(loops)]
        polys = [_polyline(l) for l in loops]
        if polys:  # in a local frame: a figure far from the origin keeps its digits
            allp = np.concatenate(polys)
            centre = 0.5 * (allp.min(axis=0) + allp.max(axis=0))
            polys = [p - centre for p in polys]
        depths = _depths(polys)
        out = []
        for i, (curves, names) in enumerate(zip(loops, labels)):
            depth = int(depths[i])
            area = _polygon_area(polys[i])
            if (area > 0) != (depth % 2 == 0):
                curves = [c.reversed() for c in reversed(curves)]
                names = list(reversed(names))
            out.append(FigureLoop(tuple(curves), tuple(names), depth))
        return cls(tuple(out), units, source, frame)

    @classmethod
    def from_curves(cls, curves, labels, tol: float, *, units=None, source="") -> "PlaneFigure":
        """Chain free curves (any order and direction) into closed loops whose ends meet within
        ``tol``, reject duplicates, crossings and overlaps, then orient and nest."""
        loops, names = chain_curves(list(curves), list(labels), tol)
        check_crossings(loops, names, tol)
        return cls.from_loops(loops, names, units=units, source=source)

    @property
    def curves(self) -> list[NurbsCurve]:
        return [c for l in self.loops for c in l.curves]

    def polylines(self, per_piece: int = SAMPLES_PER_PIECE) -> list[np.ndarray]:
        """Each loop sampled densely along its Bezier pieces (for plots and containment)."""
        return [_polyline(l.curves, per_piece) for l in self.loops]


# --- sampling ---------------------------------------------------------------------------------
def _sample(curve: NurbsCurve, per_piece: int) -> np.ndarray:
    pw, _ = bezier_segments(curve)
    t = np.linspace(0.0, 1.0, per_piece + 1)[:-1]
    h = np.einsum("np,mpd->mnd", bernstein(pw.shape[1] - 1, t), pw)
    return (h[..., :-1] / h[..., -1:]).reshape(-1, curve.dim)


def _polyline(curves, per_piece: int = SAMPLES_PER_PIECE) -> np.ndarray:
    return np.concatenate([_sample(c, per_piece) for c in curves])


def _polygon_area(p: np.ndarray) -> float:
    q = np.roll(p, -1, axis=0)
    return 0.5 * float(np.sum(p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]))


def _depths(polys: list[np.ndarray], chunk: int = 512) -> np.ndarray:
    """How many other loops contain each loop (its nesting depth), from one sample point of
    each (not a vertex): only the loops whose box holds the point are tested (vectorised over
    chunks of points), so disjoint loops cost about n log n, not n² × segments."""
    n = len(polys)
    depth = np.zeros(n, int)
    if n < 2:
        return depth
    q = np.array([p[1 % len(p)] for p in polys])
    lo = np.array([p.min(axis=0) for p in polys])
    hi = np.array([p.max(axis=0) for p in polys])
    order = np.argsort(lo[:, 0])
    xs = lo[order, 0]
    for a in range(0, n, chunk):  # candidates: boxes starting left of the point (sorted), then the rest of the box test
        qa = q[a:a + chunk]
        upto = np.searchsorted(xs, qa[:, 0], side="right")
        m = int(upto.max(initial=0))
        cand = order[:m]
        inside = ((lo[cand][None, :, 0] <= qa[:, None, 0]) & (hi[cand][None, :, 0] >= qa[:, None, 0])
                  & (lo[cand][None, :, 1] <= qa[:, None, 1]) & (hi[cand][None, :, 1] >= qa[:, None, 1]))
        for r, c in zip(*np.nonzero(inside)):  # over (point, box holding it) pairs only
            i, j = a + int(r), int(cand[c])
            if i != j and _winding(polys[j], q[i]) != 0:
                depth[i] += 1
    return depth


def _winding(poly: np.ndarray, q: np.ndarray) -> int:
    a = poly - q
    b = np.roll(a, -1, axis=0)
    ang = np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], np.sum(a * b, axis=1))
    return round(float(np.sum(ang)) / (2 * math.pi))


# --- chaining free curves -----------------------------------------------------------------------
def _ends(curve: NurbsCurve) -> tuple[np.ndarray, np.ndarray]:
    e = curve.points(np.array(curve.domain))
    return e[0], e[1]


def chain_curves(curves: list[NurbsCurve], labels: list[str], tol: float):
    """Closed loops from free curves. Every curve end must meet exactly one other end within
    ``tol``; a curve closed on itself is a loop of its own."""
    if not curves:
        raise SectionError("no boundary curves found")
    loops, names, free = [], [], []
    for k, c in enumerate(curves):
        a, b = _ends(c)
        if math.hypot(*(a - b)) <= tol:
            loops.append([c])
            names.append([labels[k]])
        else:
            free.append(k)
    if not free:
        return loops, names
    from scipy.spatial import cKDTree

    ends = np.array([e for k in free for e in _ends(curves[k])])  # (2f, 2)
    tree = cKDTree(ends)
    k = min(3, len(ends))
    dist, idx = tree.query(ends, k=k)  # itself, its partner, and a third end that must be farther
    dist, idx = dist.reshape(len(ends), k), idx.reshape(len(ends), k)
    # ties at distance 0 come in any order: drop each end's own entry, keep the others in order
    own = idx == np.arange(len(ends))[:, None]
    own[:, -1] |= ~own.any(axis=1)  # (an end with two exact duplicates: drop the farthest instead)
    dist = dist[~own].reshape(len(ends), k - 1)
    idx = idx[~own].reshape(len(ends), k - 1)
    dist = np.column_stack([np.zeros(len(ends)), dist])
    idx = np.column_stack([np.arange(len(ends)), idx])
    partner = idx[:, 1]
    bad_open = np.flatnonzero(dist[:, 1] > tol)
    if bad_open.size:
        i = int(bad_open[0])
        j = int(partner[i])
        raise SectionError(
            f"open chain: the {'start' if i % 2 == 0 else 'end'} of {labels[free[i // 2]]} at "
            f"({ends[i, 0]:.6g}, {ends[i, 1]:.6g}) meets no other curve (nearest end: {labels[free[j // 2]]}, "
            f"gap {dist[i, 1]:.3g} > tolerance {tol:.3g})")
    crowded = np.flatnonzero(dist[:, 2] <= tol) if dist.shape[1] > 2 else np.zeros(0, int)
    if crowded.size:
        i = int(crowded[0])
        near = [int(j) for j in tree.query_ball_point(ends[i], tol) if j != i]
        others = ", ".join(labels[free[j // 2]] for j in near)
        raise SectionError(f"{len(near) + 1} curve ends meet at ({ends[i, 0]:.6g}, {ends[i, 1]:.6g}) "
                           f"({labels[free[i // 2]]}, {others}); a boundary point joins exactly two")
    used = np.zeros(len(free), dtype=bool)
    for first in range(len(free)):
        if used[first]:
            continue
        chain, chain_names = [], []
        k, forward = first, True
        while not used[k]:
            used[k] = True
            c = curves[free[k]]
            chain.append(c if forward else c.reversed())
            chain_names.append(labels[free[k]])
            exit_end = 2 * k + (1 if forward else 0)
            nxt = int(partner[exit_end])
            k, forward = nxt // 2, nxt % 2 == 0
        loops.append(_snapped(chain))
        names.append(chain_names)
    return loops, names


def _is_clamped(c: NurbsCurve) -> bool:
    p, k = c.degree, c.knots
    return bool(np.all(k[: p + 1] == k[0]) and np.all(k[-p - 1 :] == k[-1]))


def _snapped(chain: list[NurbsCurve]) -> list[NurbsCurve]:
    """The chain with each joint's two ends moved to their midpoint (gaps are within the
    chaining tolerance), so the loop closes exactly. Ends of unclamped curves are not control
    points and stay put."""
    ctrl = [c.ctrl.copy() for c in chain]
    n = len(chain)
    for i in range(n):  # over the joints of the loop
        a, b = chain[i], chain[(i + 1) % n]
        if not (_is_clamped(a) and _is_clamped(b)):
            continue
        mid = 0.5 * (ctrl[i][-1] + ctrl[(i + 1) % n][0])
        ctrl[i][-1] = mid
        ctrl[(i + 1) % n][0] = mid
    return [NurbsCurve(c.degree, c.knots, q, c.weights) for c, q in zip(chain, ctrl)]


def check_crossings(loops, names, tol: float) -> None:
    """Reject duplicate curves, crossings and overlaps between any two curves (on polylines of
    :data:`SAMPLES_PER_PIECE` chords per Bezier piece; contacts within ``tol`` of a shared end
    are the joints themselves)."""
    flat = [(li, c, n) for li, (l, ln) in enumerate(zip(loops, names)) for c, n in zip(l, ln)]
    polys = [_sample(c, SAMPLES_PER_PIECE) for _, c, _ in flat]
    polys = [np.vstack([p, _ends(c)[1]]) for p, (_, c, _) in zip(polys, flat)]
    boxes = np.array([np.r_[p.min(0) - tol, p.max(0) + tol] for p in polys])
    for a, b in box_pairs(boxes[:, :2], boxes[:, 2:]):  # over candidate curve pairs (sort and sweep)
        (la, ca, na), (lb, cb, nb) = flat[a], flat[b]
        ends_a, ends_b = _ends(ca), _ends(cb)
        shared = [p for p in ends_a if any(math.hypot(*(p - q)) <= tol for q in ends_b)]
        same = polys[a].shape == polys[b].shape and min(
            np.max(np.hypot(*(polys[a] - q).T)) for q in (polys[b], polys[b][::-1])) <= 100 * tol
        if len(shared) == 2 and same:
            raise SectionError(f"duplicate curves: {na} and {nb} are the same curve")
        hit = _polyline_hit(polys[a], polys[b], shared, tol)
        if hit is not None:
            kind = "self-intersection" if la == lb else "overlapping loops"
            raise SectionError(f"{kind}: {na} and {nb} meet at ({hit[0]:.6g}, {hit[1]:.6g})")


def _polyline_hit(p: np.ndarray, q: np.ndarray, shared, tol: float):
    """A point where polylines p and q cross or run together away from their shared ends."""
    a0, a1 = p[:-1, None, :], p[1:, None, :]
    b0, b1 = q[None, :-1, :], q[None, 1:, :]
    da, db = a1 - a0, b1 - b0
    cross = lambda u, v: u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]  # noqa: E731
    den = cross(da, db)
    w = b0 - a0
    with np.errstate(divide="ignore", invalid="ignore"):
        s = cross(w, db) / den
        t = cross(w, da) / den
    hit = (np.abs(den) > 0) & (s >= 0) & (s <= 1) & (t >= 0) & (t <= 1)
    pts = (a0 + s[..., None] * da)[hit]
    # collinear pieces lying on each other
    la = np.hypot(*da.transpose(2, 0, 1))
    near_line = np.abs(cross(da, w)) <= tol * la
    par = (np.abs(den) <= 1e-12 * la * np.hypot(*db.transpose(2, 0, 1))) & near_line
    if np.any(par):
        ua = da / np.maximum(la, 1e-300)[..., None]
        s0 = np.sum(ua * (b0 - a0), axis=-1)
        s1 = np.sum(ua * (b1 - a0), axis=-1)
        lo, hi = np.maximum(np.minimum(s0, s1), 0), np.minimum(np.maximum(s0, s1), la)
        ov = par & (hi - lo > tol)
        if np.any(ov):
            i, j = np.argwhere(ov)[0]
            pts = np.vstack([pts, (a0[i, 0] + ua[i, j] * 0.5 * (lo[i, j] + hi[i, j]))[None]])
    for x in pts:
        if all(math.hypot(*(x - e)) > max(100 * tol, 1e-9) for e in shared):
            return x
    return None
