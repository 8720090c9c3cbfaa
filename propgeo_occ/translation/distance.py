"""Exact distances from points to a body's trimmed faces (numpy and scipy).

A point's distance to body B is the smallest distance to B's faces, and on a face it is reached
either inside the trim, where the residual is normal to the surface, or on a trimming curve.

* **Samples that cover each face.** Each face of B is sampled on a tensor grid of Gauss nodes
  over its trim's box (the points inside the trim kept) and along every trimming curve. The
  face's *cover* is a radius within which every point of the face has a sample: the longest
  diagonal of the grid's cells (the box's sides included) plus half the longest gap between
  curve samples, with 10 % for the curvature inside a cell.
* **Which faces can hold the nearest point.** The nearest sample of B bounds the distance from
  above (it is a point of B). A face can hold a nearer point only if the point's distance to
  the face's box grown by its cover, and then to the face's nearest sample less its cover, is
  below the bound; every such face is examined and no other needs to be.
* **On each face examined.** Gauss-Newton with backtracking in the trim parameters from the
  face's nearest sample gives a foot; the foot counts if it lies inside the trim, decided
  exactly near the boundary (the uv point projected onto the exact trimming curve and judged by
  the side it lies on, the loop's orientation found from its polygon). Where it does not, or a
  trimming curve of the face may be nearer, the point is projected onto the curves of its
  nearest boundary samples (Gauss-Newton along the curve).
* **Certainty.** A distance is *certain* when its foot passed the test of a converged
  projection: inside the trim and normal to the surface, or on a curve and normal to it, or at
  a curve's end. Distances are never below the true one (every foot is a point of B); an
  uncertain one may be above it, and the deviation verifies those it reports
  (:mod:`propgeo_occ.translation.deviation`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..brep import TrimmedFace
from ..nurbs import NurbsCurve
from ..nurbs.scattered import CurvePoints, SurfacePoints

MAX_FACE_SAMPLES = 1024  # Gauss nodes per face (before the trim keeps those inside)
ORDER = 4  # Gauss nodes per sub-cell and direction
CURVE_SAMPLES = 24  # per trimming curve span (both ends included), fewer on curves of many spans
POLY_SAMPLES = 48  # polygon vertices per span for the inside test, fewer on curves of many spans
CURVE_BUDGET = 256  # samples per curve above which its spans get fewer (down to MIN_PER_SPAN)
MIN_PER_SPAN = 4
STEPS = 40  # Gauss-Newton iterations at most
NORMAL = 1e-7  # |cos| between the residual and a tangent below which a foot is a critical point
FLOOR = 1e-13  # tangential residual below this (relative to the coordinates) counts as zero
COVER_SLACK = 1.1  # curvature inside a grid cell


def _line(a, b) -> NurbsCurve:
    return NurbsCurve(1, np.array([0.0, 0.0, 1.0, 1.0]), np.array([a, b], float), np.ones(2))


def boundary_curves(face: TrimmedFace) -> tuple[list[NurbsCurve], list[int]]:
    """The face's boundary in trim space: its trimming curves, or the four sides of an
    untrimmed face's domain; and the loop each curve belongs to."""
    if face.loops:
        curves, loop_of = [], []
        for k, loop in enumerate(face.loops):
            curves += list(loop)
            loop_of += [k] * len(loop)
        return curves, loop_of
    (u0, u1), (v0, v1) = face.trim_domain()
    corners = [(u0, v0), (u1, v0), (u1, v1), (u0, v1)]
    return [_line(corners[i], corners[(i + 1) % 4]) for i in range(4)], [0] * 4


def _params(c: NurbsCurve, per_span: int) -> np.ndarray:
    """Parameters along every span of c: ``per_span`` a span, fewer (at least MIN_PER_SPAN) when
    the curve has so many spans that it would exceed CURVE_BUDGET (a fitted curve's spans are
    short: the cover and the polygons' exact band follow the gaps actually left)."""
    bp = c.breakpoints()
    per_span = int(min(per_span, max(MIN_PER_SPAN, math.ceil(CURVE_BUDGET / max(1, len(bp) - 1)))))
    return np.unique(np.concatenate([np.linspace(x, y, per_span) for x, y in zip(bp[:-1], bp[1:])]))


def _project_on_curve_2d(c: NurbsCurve, at: CurvePoints, uv: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Parameters of the points of the planar curve ``c`` nearest to ``uv`` (Gauss-Newton from
    ``t``, each point until its residual is normal to the curve or its step vanishes)."""
    t0, t1 = c.domain
    t = t.copy()
    active = np.arange(len(t))
    floor = _floor(uv)
    for _ in range(STEPS):
        if not len(active):
            break
        q, dq = at(t[active])
        r = uv[active] - q
        gg = (dq * dq).sum(1)
        along = (r * dq).sum(1)
        step = np.where(gg > 0, along / np.where(gg > 0, gg, 1.0), 0.0)
        normal = np.abs(along) <= np.maximum(NORMAL * np.sqrt((r * r).sum(1)), floor[active]) * np.sqrt(gg)
        new = np.clip(t[active] + step, t0, t1)
        small = np.abs(new - t[active]) <= 1e-15 * (t1 - t0)
        t[active] = np.where(normal, t[active], new)
        active = active[~(normal | small)]
    return t


class Trim:
    """The inside test of a face's trim: even-odd over dense polygons of its loops, decided on
    the exact curves near the boundary."""

    def __init__(self, face: TrimmedFace):
        self.face = face
        self.box = face.trim_domain()
        self.curves, loop_of = boundary_curves(face)
        self._surface = SurfacePoints(face.surface)
        self.curve_at = [CurvePoints(c) for c in self.curves]
        self.trimmed = bool(face.loops)
        if not self.trimmed:
            return
        from matplotlib.path import Path as Polygon  # compiled point-in-polygon

        polys, owner, params = [], [], []
        for k in range(len(face.loops)):
            pts = []
            for i, c in enumerate(self.curves):
                if loop_of[i] != k:
                    continue
                t = _params(c, POLY_SAMPLES)[:-1]
                pts.append(c.points(t))
                owner.append(np.full(len(t), i))
                params.append(t)
            if pts:
                polys.append(np.concatenate(pts))
        self.polygons = [Polygon(p, closed=False) for p in polys]
        self.verts = np.concatenate(polys)
        self.owner = np.concatenate(owner)
        self.params = np.concatenate(params)
        seg = [np.linalg.norm(np.diff(np.vstack([p, p[:1]]), axis=0), axis=1).max() for p in polys]
        self.near = 2.0 * max(seg)  # a point farther from every vertex than this is decided by the polygons
        self.tree = cKDTree(self.verts)
        # region on the left of a curve: counter-clockwise outer loops and clockwise holes, as the
        # model promises; found from the polygons (signed area, nesting depth) all the same
        left = []
        for k, p in enumerate(polys):
            area = 0.5 * float(np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]))
            depth = sum(bool(g.contains_point(p[0])) for j, g in enumerate(self.polygons) if j != k)
            left.append((area > 0) != (depth % 2 == 1))
        self.left = np.array([left[loop_of[i]] for i in range(len(self.curves))])
        self.scale = float(np.ptp(self.verts, axis=0).max()) or 1.0

    def space(self, u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Points and first derivatives in the face's trim parameters (through its angle maps),
        evaluated on the surface's Bezier patches (decomposed once: for repeated calls)."""
        u, v = np.asarray(u, float).ravel(), np.asarray(v, float).ravel()
        du = dv = 1.0
        su_, sv_ = u, v
        if self.face.param_map[0] is not None:
            su_, du = self.face.param_map[0].forward(u)
        if self.face.param_map[1] is not None:
            sv_, dv = self.face.param_map[1].forward(v)
        p, su, sv = self._surface(su_, sv_)
        return p, su * np.reshape(du, (-1, 1)), sv * np.reshape(dv, (-1, 1))

    def boundary(self, i: int, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Points of boundary curve i and their derivative along it, in 3D."""
        uv, duv = self.curve_at[i](t)
        s, su, sv = self.space(uv[:, 0], uv[:, 1])
        return s, su * duv[:, :1] + sv * duv[:, 1:2]

    def inside(self, uv: np.ndarray) -> np.ndarray:
        uv = np.asarray(uv, float).reshape(-1, 2)
        (u0, u1), (v0, v1) = self.box
        tol = 1e-12 * max(u1 - u0, v1 - v0)
        box = (uv[:, 0] >= u0 - tol) & (uv[:, 0] <= u1 + tol) & (uv[:, 1] >= v0 - tol) & (uv[:, 1] <= v1 + tol)
        if not self.trimmed:
            return box
        inside = np.zeros(len(uv), dtype=bool)
        for g in self.polygons:
            inside ^= g.contains_points(uv)
        dist, j = self.tree.query(uv)
        near = np.flatnonzero(dist <= self.near)
        if len(near):
            inside[near] = self._exact(uv[near], j[near], inside[near])
        return box & inside

    def _exact(self, uv, j, polygon):
        """Inside by the side of the exact curve nearest to each point (the polygon's answer at
        the curves' ends, where two curves meet)."""
        out = polygon.copy()
        cid = self.owner[j]
        for i in np.unique(cid):
            sel = np.flatnonzero(cid == i)
            c = self.curves[i]
            t = _project_on_curve_2d(c, self.curve_at[i], uv[sel], self.params[j[sel]])
            q, dq = self.curve_at[i](t)
            t0, t1 = c.domain
            end = (t - t0 <= 1e-9 * (t1 - t0)) | (t1 - t <= 1e-9 * (t1 - t0))
            d = uv[sel] - q
            cross = dq[:, 0] * d[:, 1] - dq[:, 1] * d[:, 0]
            on = np.linalg.norm(d, axis=1) <= 1e-13 * self.scale
            side = np.where(on, True, (cross > 0) == self.left[i])
            out[sel] = np.where(end & ~on, polygon[sel], side)
        return out


@dataclass(frozen=True, slots=True, eq=False)
class FaceSamples:
    """A face's samples: Gauss nodes inside the trim (first ``n_interior``, with their area
    weights) and points along its boundary curves; each with its trim-space (u, v), and the
    boundary ones with their curve and parameter."""

    index: int
    points: np.ndarray  # (m, 3)
    uv: np.ndarray  # (m, 2)
    curve: np.ndarray  # (m,) int: -1 inside, else the boundary curve
    t: np.ndarray  # (m,) the curve parameter (nan inside)
    weights: np.ndarray  # (n_interior,) area weights: Σ w f ≈ ∫ f dS over the trimmed face
    n_interior: int
    step: tuple[float, float]  # the grid's spacing in (u, v)
    cover: float  # every point of the face lies within this of one of its samples
    edge_cover: float  # every point of the face's boundary lies within this of a boundary sample
    lo: np.ndarray  # the face's box grown by its cover
    hi: np.ndarray


def _nodes(lo: float, hi: float, inner: np.ndarray, split: int, g: np.ndarray, w: np.ndarray):
    b = np.unique(np.r_[lo, inner[(inner > lo) & (inner < hi)], hi])
    b = np.unique(np.concatenate([np.linspace(x, y, split + 1) for x, y in zip(b[:-1], b[1:])]))
    x = (b[:-1, None] + np.diff(b)[:, None] * g).reshape(-1)
    wx = (np.diff(b)[:, None] * w).reshape(-1)
    return x, wx, len(b) - 1


def sample_face(face: TrimmedFace, index: int, trim: Trim | None = None) -> tuple[FaceSamples, Trim]:
    """The face's samples and its trim (see :class:`FaceSamples`)."""
    trim = trim or Trim(face)
    (u0, u1), (v0, v1) = face.trim_domain()
    if trim.trimmed:  # only the trim's own box (a face may use a small part of its surface)
        u0, v0 = np.maximum(trim.verts.min(axis=0), (u0, v0))
        u1, v1 = np.minimum(trim.verts.max(axis=0), (u1, v1))
    ku, kv = face.trim_knots()
    g, w = np.polynomial.legendre.leggauss(ORDER)
    g, w = 0.5 * (g + 1), 0.5 * w
    cells = (1 + np.count_nonzero((ku > u0) & (ku < u1))) * (1 + np.count_nonzero((kv > v0) & (kv < v1)))
    split = int(min(16, max(1, math.sqrt(MAX_FACE_SAMPLES / (ORDER * ORDER * cells)))))
    u, wu, _ = _nodes(u0, u1, ku, split, g, w)
    v, wv, _ = _nodes(v0, v1, kv, split, g, w)
    ue, ve = np.r_[u0, u, u1], np.r_[v0, v, v1]  # the grid with the box's sides: its cells cover the box
    uu, vv = np.meshgrid(ue, ve, indexing="ij")
    p, su, sv = trim.space(uu.reshape(-1), vv.reshape(-1))
    grid = p.reshape(len(ue), len(ve), 3)
    diag = max(float(np.linalg.norm(grid[1:, 1:] - grid[:-1, :-1], axis=2).max()),
               float(np.linalg.norm(grid[1:, :-1] - grid[:-1, 1:], axis=2).max()))
    inner = np.zeros((len(ue), len(ve)), dtype=bool)
    inner[1:-1, 1:-1] = True
    inner = inner.reshape(-1)
    uv_in = np.c_[uu.reshape(-1), vv.reshape(-1)][inner]
    area = np.linalg.norm(np.cross(su, sv), axis=1)[inner]
    keep = trim.inside(uv_in)
    wt = np.outer(wu, wv).reshape(-1)[keep] * area[keep]
    pts, uvs, cid, ts = [p[inner][keep]], [uv_in[keep]], [np.full(int(keep.sum()), -1)], [np.full(int(keep.sum()), np.nan)]
    gap = 0.0
    for i, c in enumerate(trim.curves):
        t = _params(c, CURVE_SAMPLES)
        q = c.points(t)
        x = trim.space(q[:, 0], q[:, 1])[0]
        if len(x) > 1:
            gap = max(gap, float(np.linalg.norm(np.diff(x, axis=0), axis=1).max()))
        pts.append(x), uvs.append(q), cid.append(np.full(len(t), i)), ts.append(t)
    pts_all = np.concatenate(pts)
    cover = COVER_SLACK * diag + 0.5 * gap
    lo, hi = pts_all.min(axis=0) - cover, pts_all.max(axis=0) + cover
    step = ((u1 - u0) / max(1, len(u)), (v1 - v0) / max(1, len(v)))
    return FaceSamples(index, pts_all, np.concatenate(uvs), np.concatenate(cid), np.concatenate(ts), wt,
                       int(keep.sum()), step, cover, 0.5 * COVER_SLACK * gap, lo, hi), trim


@dataclass(frozen=True, slots=True)
class Distances:
    """Distances from points to a body: the distance, the face and point where it is reached,
    and whether the foot passed the test of a converged projection (see the module docstring)."""

    distance: np.ndarray  # (n,)
    face: np.ndarray  # (n,) int
    foot: np.ndarray  # (n, 3)
    certain: np.ndarray  # (n,) bool


class DistanceField:
    """Distances from points to the faces of ``solid`` (see the module docstring)."""

    def __init__(self, solid):
        self.solid = solid
        made = [sample_face(f, i) for i, f in enumerate(solid.faces)]
        self.samples = [s for s, _ in made]
        self.trims = [t for _, t in made]
        self.points = np.concatenate([s.points for s in self.samples]) if self.samples else np.empty((0, 3))
        self.face_of = np.concatenate([np.full(len(s.points), s.index) for s in self.samples]) if self.samples else np.empty(0, int)
        self.tree = cKDTree(self.points) if len(self.points) else None
        self.lo = np.array([s.lo for s in self.samples]).reshape(-1, 3)
        self.hi = np.array([s.hi for s in self.samples]).reshape(-1, 3)
        self._trees: dict[tuple[int, bool], cKDTree] = {}

    def __call__(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(distance (n,), face of the nearest point (n,), the nearest point (n, 3))."""
        r = self.query(points)
        return r.distance, r.face, r.foot

    def _tree(self, f: int, boundary: bool) -> tuple[cKDTree | None, np.ndarray]:
        s = self.samples[f]
        idx = np.flatnonzero(s.curve >= 0) if boundary else np.arange(len(s.points))
        key = (f, boundary)
        if key not in self._trees:
            self._trees[key] = cKDTree(s.points[idx]) if len(idx) else None
        return self._trees[key], idx

    def query(self, points: np.ndarray) -> Distances:
        points = np.asarray(points, float).reshape(-1, 3)
        n = len(points)
        if self.tree is None or n == 0:
            return Distances(np.full(n, np.inf), np.full(n, -1), np.full((n, 3), np.nan), np.zeros(n, bool))
        best, i0 = self.tree.query(points)
        best = np.asarray(best, float)
        foot = self.points[i0].copy()
        face = self.face_of[i0].copy()
        certain = best == 0.0  # the point is a sample of B
        first = face.copy()
        for f in np.unique(first[~certain]):  # the nearest sample's face first: it tightens the bound
            self._on_face(int(f), points, np.flatnonzero((first == f) & ~certain), best, foot, face, certain)
        rows, faces = self._candidates(points, best)
        keep = faces != first[rows]
        rows, faces = rows[keep], faces[keep]
        for f in np.unique(faces):
            self._on_face(int(f), points, rows[faces == f], best, foot, face, certain)
        certain |= best <= 10.0 * _floor(points)  # overstated, if at all, by round-off
        return Distances(best, face, foot, certain)

    def _candidates(self, points, best):
        """(point, face) pairs whose grown box lies nearer than the point's current bound."""
        rows, faces = [], []
        chunk = max(64, 2_000_000 // max(1, len(self.lo)))
        for a in range(0, len(points), chunk):
            p = points[a:a + chunk, None, :]
            gap = np.maximum(np.maximum(self.lo[None] - p, p - self.hi[None]), 0.0)
            lb = np.sqrt((gap * gap).sum(axis=2))
            rr, ff = np.nonzero(lb < best[a:a + chunk, None])
            rows.append(rr + a), faces.append(ff)
        return np.concatenate(rows), np.concatenate(faces)

    def _on_face(self, f, points, r, best, foot, face_of, certain):
        s, face, trim = self.samples[f], self.solid.faces[f], self.trims[f]
        tree, _ = self._tree(f, False)
        k = min(3, len(s.points))
        ds, js = tree.query(points[r], k=k)
        ds, js = np.asarray(ds).reshape(len(r), k), np.asarray(js).reshape(len(r), k)
        near = ds[:, 0] - s.cover < best[r]  # the face may hold a nearer point than the bound
        r, js = r[near], js[near]
        if not len(r):
            return
        sure = np.zeros(len(r), bool)
        inside = np.zeros(len(r), bool)
        tried = np.zeros(len(r), bool)
        for m in range(k):  # the nearest sample first; the next ones where that did not converge
            todo = np.flatnonzero(~sure & ~tried)
            if not len(todo):
                break
            q, ok, normal, settled = _onto_surface(face, trim, points[r[todo]], s.uv[js[todo, m]])
            dq = np.linalg.norm(q - points[r[todo]], axis=1)
            _update(r[todo], np.where(ok, dq, np.inf), q, normal & ok, f, best, foot, face_of, certain)
            sure[todo] |= ok & normal
            inside[todo] |= ok
            tried[todo] |= settled  # a foot outside the trim or held at a side: the boundary decides
        btree, bidx = self._tree(f, True)
        if btree is None:
            return
        kb = min(3, len(bidx))
        db, jb = btree.query(points[r], k=kb)
        db, jb = np.asarray(db).reshape(len(r), kb), bidx[np.asarray(jb).reshape(len(r), kb)]
        # the boundary may be nearer where no foot fell inside the trim or a boundary sample
        # comes within the boundary's cover of the distance found
        want = (~inside) | (db[:, 0] - s.edge_cover < best[r])
        if not np.any(want):
            return
        rr = np.repeat(r[want], kb)
        jj = jb[want].reshape(-1)
        cid = s.curve[jj]
        key = np.unique(np.c_[rr, cid], axis=0, return_index=True)[1]  # one start per point and curve
        rr, jj, cid = rr[key], jj[key], cid[key]
        qc, normal_c = _onto_curve(trim, cid, points[rr], s.t[jj])  # every curve of the face at once
        _update(rr, np.linalg.norm(qc - points[rr], axis=1), qc, normal_c, f, best, foot, face_of, certain)


def _update(r, d, q, sure, f, best, foot, face_of, certain):
    """Keep, for each point, the smallest distance (several candidates of one point allowed)."""
    order = np.lexsort((d, r))
    rr, first = np.unique(r[order], return_index=True)
    dd, qq, ss = d[order][first], q[order][first], sure[order][first]
    better = dd < best[rr]
    same = (dd == best[rr]) & ss
    best[rr[better]] = dd[better]
    foot[rr[better]] = qq[better]
    face_of[rr[better]] = f
    certain[rr[better]] = ss[better]
    certain[rr[same]] = True


def _floor(p: np.ndarray) -> np.ndarray:
    return FLOOR * (1.0 + np.abs(p).max(axis=1))


def _critical(res: np.ndarray, tangents: tuple[np.ndarray, ...], floor: np.ndarray) -> np.ndarray:
    """A foot is a critical point of the distance when the residual's component along each
    tangent is below NORMAL times the distance, or below the round-off floor. The distance found
    then exceeds the distance to the true critical point by at most that component."""
    d = np.sqrt((res * res).sum(1))
    ok = np.ones(len(res), bool)
    for t in tangents:
        n = np.linalg.norm(t, axis=1)
        along = np.abs((res * t).sum(1)) / np.maximum(n, 1e-300)
        ok &= (along <= NORMAL * d) | (along <= floor)
    return ok


def _pinned(x, g, lo, hi):
    """A parameter held at a side of the domain by a descent direction pointing out of it."""
    return ((x <= lo) & (g < 0)) | ((x >= hi) & (g > 0))


def _onto_surface(face: TrimmedFace, trim: Trim, p: np.ndarray, uv: np.ndarray):
    """Projected Gauss-Newton with backtracking for the foot of each point on the (untrimmed)
    surface within its domain (a parameter held at a side is dropped from the step): (foot,
    inside the trim, a critical point of the distance on the surface, settled: critical on the
    parameters not held at a side)."""
    (u0, u1), (v0, v1) = face.trim_domain()
    u, v = uv[:, 0].copy(), uv[:, 1].copy()
    s, su, sv = trim.space(u, v)
    res = p - s
    f = (res * res).sum(1)
    floor = _floor(p)

    def settled(a):
        """Critical on the free parameters (a held one is settled by the side holding it)."""
        b1, b2 = (su[a] * res[a]).sum(1), (sv[a] * res[a]).sum(1)
        d = np.sqrt(f[a])
        ok_u = np.abs(b1) <= np.maximum(NORMAL * d, floor[a]) * np.linalg.norm(su[a], axis=1)
        ok_v = np.abs(b2) <= np.maximum(NORMAL * d, floor[a]) * np.linalg.norm(sv[a], axis=1)
        return (ok_u | _pinned(u[a], b1, u0, u1)) & (ok_v | _pinned(v[a], b2, v0, v1))

    active = ~settled(np.arange(len(p)))
    for _ in range(STEPS):
        a = np.flatnonzero(active)
        if not len(a):
            break
        ub, vb = u[a].copy(), v[a].copy()
        su_, sv_, r_ = su[a], sv[a], res[a]
        a11, a12, a22 = (su_ * su_).sum(1), (su_ * sv_).sum(1), (sv_ * sv_).sum(1)
        b1, b2 = (su_ * r_).sum(1), (sv_ * r_).sum(1)
        det = a11 * a22 - a12 * a12
        good = det > 1e-300 * np.maximum(a11 * a22, 1e-300)
        det = np.where(good, det, 1.0)
        du = np.where(good, (a22 * b1 - a12 * b2) / det, b1 / np.maximum(a11, 1e-300))
        dv = np.where(good, (a11 * b2 - a12 * b1) / det, b2 / np.maximum(a22, 1e-300))
        hold_u, hold_v = _pinned(ub, du, u0, u1), _pinned(vb, dv, v0, v1)
        du = np.where(hold_u, 0.0, np.where(hold_v, b1 / np.maximum(a11, 1e-300), du))
        dv = np.where(hold_v, 0.0, np.where(hold_u, b2 / np.maximum(a22, 1e-300), dv))
        lam = np.ones(len(a))
        moved = np.zeros(len(a), bool)
        for _ in range(6):  # halve the step of those not moved yet until the distance does not grow
            w = np.flatnonzero(~moved)
            aw = a[w]
            un = np.clip(u[aw] + lam[w] * du[w], u0, u1)
            vn = np.clip(v[aw] + lam[w] * dv[w], v0, v1)
            sn, sun, svn = trim.space(un, vn)
            rn = p[aw] - sn
            fn = (rn * rn).sum(1)
            take = fn <= f[aw]
            t = aw[take]
            u[t], v[t], s[t], su[t], sv[t], res[t], f[t] = un[take], vn[take], sn[take], sun[take], svn[take], rn[take], fn[take]
            moved[w[take]] = True
            if moved.all():
                break
            lam[w[~take]] *= 0.5
        small = (np.abs(u[a] - ub) <= 1e-15 * (u1 - u0)) & (np.abs(v[a] - vb) <= 1e-15 * (v1 - v0))
        active[a[~moved | small | settled(a)]] = False
    normal = _critical(res, (su, sv), floor)
    return s, trim.inside(np.c_[u, v]), normal, settled(np.arange(len(p)))


def _onto_curve(trim: Trim, cid: np.ndarray, p: np.ndarray, t: np.ndarray):
    """Gauss-Newton with backtracking along the boundary curves ``cid`` (one per point, any of
    the face's): (foot, a critical point of the distance along the curve, or at its end). The
    surface is evaluated once a step for the points of every curve."""
    cid = np.asarray(cid, int)
    domains = np.array([c.domain for c in trim.curves])
    t0, t1 = domains[cid, 0], domains[cid, 1]
    t = t.copy()
    curves = [int(i) for i in np.unique(cid)]

    def at(t, rows=None):  # the points (of ``rows``, default all) at their parameters
        ids = cid if rows is None else cid[rows]
        uv, duv = np.empty((len(t), 2)), np.empty((len(t), 2))
        for i in curves:
            sel = np.flatnonzero(ids == i)
            if sel.size:
                uv[sel], duv[sel] = trim.curve_at[i](t[sel])
        s, su, sv = trim.space(uv[:, 0], uv[:, 1])
        return s, su * duv[:, :1] + sv * duv[:, 1:2]

    s, g = at(t)
    res = p - s
    f = (res * res).sum(1)
    floor = _floor(p)
    active = ~_critical(res, (g,), floor)
    for _ in range(STEPS):
        a = np.flatnonzero(active)
        if not len(a):
            break
        before = t[a].copy()
        gg = (g[a] * g[a]).sum(1)
        step = np.where(gg > 0, (res[a] * g[a]).sum(1) / np.where(gg > 0, gg, 1.0), 0.0)
        lam = np.ones(len(a))
        moved = np.zeros(len(a), bool)
        for _ in range(6):
            w = np.flatnonzero(~moved)
            aw = a[w]
            tn = np.clip(t[aw] + lam[w] * step[w], t0[aw], t1[aw])
            sn, gn = at(tn, aw)
            rn = p[aw] - sn
            fn = (rn * rn).sum(1)
            take = fn <= f[aw]
            k = aw[take]
            t[k], s[k], g[k], res[k], f[k] = tn[take], sn[take], gn[take], rn[take], fn[take]
            moved[w[take]] = True
            if moved.all():
                break
            lam[w[~take]] *= 0.5
        small = np.abs(t[a] - before) <= 1e-15 * (t1[a] - t0[a])  # includes a step stopped at an end
        active[a[~moved | small | _critical(res[a], (g[a],), floor[a])]] = False
    end = ((t <= t0) & ((res * g).sum(1) <= 0)) | ((t >= t1) & ((res * g).sum(1) >= 0))
    return s, end | _critical(res, (g,), floor)
