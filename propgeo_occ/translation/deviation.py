"""Geometric deviation between two bodies, on our own trimmed-NURBS faces (numpy and scipy).

* **Distance to a body.** A point's distance to body B is the smallest distance to B's faces.
  B's faces are sampled (a grid inside each trim, and points along every trimming curve); a
  k-d tree gives the nearest samples, and from each the point is projected onto the exact
  surface (Gauss-Newton in the face's trim parameters) or onto the exact trimming curve (the
  same, along the curve). A foot outside the face's trim is not used. Every candidate is a
  point of B, so the distance is never below the true one; it is the true one when the nearest
  point of B is where a projection converges (a face's interior or an edge), which the tests
  check on shapes whose deviation is known. A body compared with itself gives round-off.
* **RMS as a surface integral.** Per face of A, ``∫ d² dS`` and ``∫ dS`` with our tensor Gauss
  rule on the face's knot-span cells (positive area weights |S_u × S_v|, the points inside the
  trim), so the RMS is the deviation's mean over the surface, not over a point cloud. (The
  RIM's own Green-theorem rule is not used here: it evaluates the integrand off the face too,
  where a distance is not smooth.)
* **Max (Hausdorff).** Over the rule's points and points along every trimming curve of A (all
  on A's faces), with where it is.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from ..brep import Solid, TrimmedFace

GRID = 12  # samples per knot span and direction (capped per face by MAX_FACE_SAMPLES)
MAX_FACE_SAMPLES = 1024
CURVE_SAMPLES = 48  # per trimming curve span
NEWTON_STEPS = 8
K_NEAREST = 4
CLOUD_POINTS = 20000


def _trim_space(face: TrimmedFace, u: np.ndarray, v: np.ndarray):
    """Points and first derivatives in the face's trim parameters (through its angle maps)."""
    du = dv = 1.0
    su_, sv_ = u, v
    if face.param_map[0] is not None:
        su_, du = face.param_map[0].forward(u)
    if face.param_map[1] is not None:
        sv_, dv = face.param_map[1].forward(v)
    p, su, sv = face.surface.derivatives(np.asarray(su_, float), np.asarray(sv_, float))
    return p, su * np.reshape(du, (-1, 1)), sv * np.reshape(dv, (-1, 1))


def _polylines(face: TrimmedFace) -> list[np.ndarray]:
    """Each trimming loop as a closed polyline in trim space (dense: CURVE_SAMPLES per span)."""
    out = []
    for loop in face.loops:
        pts = []
        for c in loop:
            bp = c.breakpoints()
            t = np.concatenate([np.linspace(a, b, CURVE_SAMPLES, endpoint=False) for a, b in zip(bp[:-1], bp[1:])])
            pts.append(c.points(t))
        if pts:
            out.append(np.concatenate(pts))
    return out


def inside_trim(face: TrimmedFace, uv: np.ndarray, polys: list[np.ndarray] | None = None) -> np.ndarray:
    """Which (u, v) lie inside the face's trimmed region (crossing number over its loops, on
    dense polylines of the exact curves); an untrimmed face is its whole domain."""
    (u0, u1), (v0, v1) = face.trim_domain()
    tol = 1e-12 * max(u1 - u0, v1 - v0)
    box = (uv[:, 0] >= u0 - tol) & (uv[:, 0] <= u1 + tol) & (uv[:, 1] >= v0 - tol) & (uv[:, 1] <= v1 + tol)
    if not face.loops:
        return box
    from matplotlib.path import Path as Polygon  # compiled point-in-polygon

    polys = _polylines(face) if polys is None else polys
    inside = np.zeros(len(uv), dtype=bool)
    for poly in polys:  # even-odd over the loops: holes and islands, whatever their orientation
        inside ^= Polygon(poly, closed=False).contains_points(uv)
    return box & inside


@dataclass(frozen=True, slots=True)
class Samples:
    """Points on a body's faces: 3D points, the face each lies on, and where (trim space; for
    boundary samples the curve index and its parameter)."""

    points: np.ndarray  # (n, 3)
    face: np.ndarray  # (n,) int
    uv: np.ndarray  # (n, 2): (u, v), or (curve id, t) on boundaries
    boundary: np.ndarray  # (n,) bool


def face_rule(face: TrimmedFace, polys, order: int = 4) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Our tensor Gauss rule on the face: ``order``² points per sub-cell of each knot-span cell
    (cells split so the face has at most about MAX_FACE_SAMPLES points), the points inside the
    trim kept: (points (n, 3), trim-space (u, v) (n, 2), area weights (n,)). Exact where a cell
    is wholly inside; in the cells the trim cuts, the points inside it."""
    (u0, u1), (v0, v1) = face.trim_domain()
    ku, kv = face.trim_knots()
    if face.loops:  # only the trim's own box (a face may use a small part of its surface)
        a = np.concatenate(polys)
        u0, v0 = np.maximum(a.min(axis=0), (u0, v0))
        u1, v1 = np.minimum(a.max(axis=0), (u1, v1))
    bu = np.unique(np.r_[u0, ku[(ku > u0) & (ku < u1)], u1])
    bv = np.unique(np.r_[v0, kv[(kv > v0) & (kv < v1)], v1])
    split = max(1, int(math.sqrt(MAX_FACE_SAMPLES / (order * order * (len(bu) - 1) * (len(bv) - 1)))))
    split = min(split, 16)
    bu = np.unique(np.concatenate([np.linspace(x, y, split + 1) for x, y in zip(bu[:-1], bu[1:])]))
    bv = np.unique(np.concatenate([np.linspace(x, y, split + 1) for x, y in zip(bv[:-1], bv[1:])]))
    g, w = np.polynomial.legendre.leggauss(order)
    g, w = 0.5 * (g + 1), 0.5 * w
    u = (bu[:-1, None] + np.diff(bu)[:, None] * g).reshape(-1)
    wu = (np.diff(bu)[:, None] * w).reshape(-1)
    v = (bv[:-1, None] + np.diff(bv)[:, None] * g).reshape(-1)
    wv = (np.diff(bv)[:, None] * w).reshape(-1)
    uv = np.stack(np.meshgrid(u, v, indexing="ij"), axis=-1).reshape(-1, 2)
    wt = np.outer(wu, wv).reshape(-1)
    keep = inside_trim(face, uv, polys)
    uv, wt = uv[keep], wt[keep]
    if not len(uv):
        return np.empty((0, 3)), uv, wt
    p, su, sv = _trim_space(face, uv[:, 0], uv[:, 1])
    return p, uv, wt * np.linalg.norm(np.cross(su, sv), axis=1)


def body_samples(solid: Solid) -> tuple[Samples, list]:
    """Samples of every face (grid inside the trim + points along each trimming curve), and
    each face's trimming polylines (for the inside tests)."""
    pts, faces, uvs, bnd, polys_all = [], [], [], [], []
    for i, face in enumerate(solid.faces):
        polys = _polylines(face)
        polys_all.append(polys)
        p, uv, _ = face_rule(face, polys)
        pts.append(p), faces.append(np.full(len(p), i)), uvs.append(uv), bnd.append(np.zeros(len(p), bool))
        if not face.loops:  # an untrimmed face: its domain's four sides
            (u0, u1), (v0, v1) = face.trim_domain()
            t = np.linspace(0, 1, CURVE_SAMPLES)
            side = np.concatenate([np.c_[u0 + (u1 - u0) * t, np.full_like(t, v0)], np.c_[np.full_like(t, u1), v0 + (v1 - v0) * t],
                                   np.c_[u0 + (u1 - u0) * t, np.full_like(t, v1)], np.c_[np.full_like(t, u0), v0 + (v1 - v0) * t]])
            p = _trim_space(face, side[:, 0], side[:, 1])[0]
            pts.append(p), faces.append(np.full(len(p), i)), uvs.append(side), bnd.append(np.zeros(len(p), bool))
        for k, t, p in _curve_samples(face):
            pts.append(p), faces.append(np.full(len(p), i)), uvs.append(np.c_[np.full_like(t, k), t])
            bnd.append(np.ones(len(p), bool))
    return Samples(np.concatenate(pts), np.concatenate(faces), np.concatenate(uvs), np.concatenate(bnd)), polys_all


class DistanceField:
    """Distances from points to the faces of ``solid`` (see the module docstring)."""

    def __init__(self, solid: Solid):
        self.solid = solid
        self.samples, self.polys = body_samples(solid)
        self.tree = cKDTree(self.samples.points)
        self.inner_index = np.flatnonzero(~self.samples.boundary)
        self.inner_tree = cKDTree(self.samples.points[self.inner_index]) if len(self.inner_index) else None
        self.edge_index = np.flatnonzero(self.samples.boundary)
        self.edge_tree = cKDTree(self.samples.points[self.edge_index]) if len(self.edge_index) else None
        self.curves = [[c for loop in f.loops for c in loop] for f in solid.faces]

    def __call__(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(distance (n,), face index of the nearest point (n,), the nearest point (n, 3))."""
        points = np.asarray(points, float).reshape(-1, 3)
        d0, i0 = self.tree.query(points, k=1)  # the nearest sample: a point of B, an upper bound
        best = np.asarray(d0, float).reshape(-1).copy()
        foot = self.samples.points[i0].reshape(-1, 3).copy()
        face_of = self.samples.face[i0].reshape(-1).copy()
        rows, cand = [], []
        # candidates: the nearest interior samples and, separately, the nearest edge samples (a
        # dense edge of one face must not crowd out the face a point really lies on)
        for index, tree in ((self.inner_index, self.inner_tree), (self.edge_index, self.edge_tree)):
            if tree is None:
                continue
            k = min(K_NEAREST, len(index))
            _, idx = tree.query(points, k=k)
            rows.append(np.repeat(np.arange(len(points)), k))
            cand.append(index[np.asarray(idx).reshape(-1)])
        rows, cand = np.concatenate(rows), np.concatenate(cand)
        # one start per point and face (and per trimming curve): the nearest sample there
        s = self.samples
        curve = np.where(s.boundary[cand], s.uv[cand, 0], -1.0)
        gap = np.linalg.norm(s.points[cand] - points[rows], axis=1)
        order = np.lexsort((gap, curve, s.face[cand], rows))
        rows, cand, curve = rows[order], cand[order], curve[order]
        key = np.stack([rows, s.face[cand], curve], axis=1)
        first = np.r_[True, np.any(key[1:] != key[:-1], axis=1)]
        rows, cand = rows[first], cand[first]
        for f in np.unique(s.face[cand]):
            sel = s.face[cand] == f
            r, c = rows[sel], cand[sel]
            inner = ~s.boundary[c]
            for mask, project in ((inner, self._onto_face), (~inner, self._onto_curve)):
                if not np.any(mask):
                    continue
                q, ok = project(int(f), points[r[mask]], s.uv[c[mask]])
                dist = np.linalg.norm(q - points[r[mask]], axis=1)
                dist = np.where(ok, dist, np.inf)
                # several candidates of one point on one face: keep each point's smallest
                order = np.lexsort((dist, r[mask]))
                rr, first = np.unique(r[mask][order], return_index=True)
                dd, qq = dist[order][first], q[order][first]
                better = dd < best[rr]
                best[rr[better]] = dd[better]
                foot[rr[better]] = qq[better]
                face_of[rr[better]] = f
        return best, face_of, foot

    def _onto_face(self, f: int, p: np.ndarray, uv: np.ndarray):
        face = self.solid.faces[f]
        (u0, u1), (v0, v1) = face.trim_domain()
        u, v = uv[:, 0].copy(), uv[:, 1].copy()
        for _ in range(NEWTON_STEPS):
            s, su, sv = _trim_space(face, u, v)
            r = p - s
            a11, a12, a22 = (su * su).sum(1), (su * sv).sum(1), (sv * sv).sum(1)
            b1, b2 = (su * r).sum(1), (sv * r).sum(1)
            det = a11 * a22 - a12 * a12
            ok = det > 1e-300
            det = np.where(ok, det, 1.0)
            du = np.where(ok, (a22 * b1 - a12 * b2) / det, 0.0)
            dv = np.where(ok, (a11 * b2 - a12 * b1) / det, 0.0)
            u, v = np.clip(u + du, u0, u1), np.clip(v + dv, v0, v1)
            if max(np.abs(du).max(initial=0) / (u1 - u0), np.abs(dv).max(initial=0) / (v1 - v0)) < 1e-15:
                break  # converged to round-off
        q = _trim_space(face, u, v)[0]
        return q, inside_trim(face, np.c_[u, v], self.polys[f])

    def _onto_curve(self, f: int, p: np.ndarray, ct: np.ndarray):
        face = self.solid.faces[f]
        q = np.empty_like(p)
        ids = ct[:, 0].astype(int)
        for k in np.unique(ids):
            sel = ids == k
            c = self.curves[f][k]
            t0, t1 = c.domain
            t = ct[sel, 1].copy()
            for _ in range(NEWTON_STEPS):
                uv, duv = c.derivatives(t)
                s, su, sv = _trim_space(face, uv[:, 0], uv[:, 1])
                g = su * duv[:, :1] + sv * duv[:, 1:2]
                gg = (g * g).sum(1)
                step = np.where(gg > 1e-300, ((p[sel] - s) * g).sum(1) / np.where(gg > 1e-300, gg, 1.0), 0.0)
                t = np.clip(t + step, t0, t1)
                if np.abs(step).max(initial=0) < 1e-15 * (t1 - t0):
                    break
            uv = c.points(t)
            q[sel] = _trim_space(face, uv[:, 0], uv[:, 1])[0]
        return q, np.ones(len(p), bool)


@dataclass(frozen=True, slots=True)
class FaceDeviation:
    """One face of A against body B: RMS (surface integral) and max (over its samples) of the
    distance, where the max is, and the face of B most of it lies nearest to."""

    index: int
    name: str
    area: float
    rms: float
    max: float
    where: tuple[float, float, float]
    nearest_faces: tuple[tuple[int, float], ...]  # (face of B, share of this face's samples)
    beyond: float = 0.0  # share of the face's area farther from B than the tolerance given


@dataclass(frozen=True, slots=True)
class Deviation:
    """Body A against body B, in the model unit."""

    rms: float
    max: float
    where: tuple[float, float, float]
    faces: tuple[FaceDeviation, ...]
    points: int
    seconds: float
    complete: bool  # False when the time budget stopped it (the faces done are reported)
    # A's sampled points and their distances to B (at most CLOUD_POINTS), for pictures
    cloud: tuple[np.ndarray, np.ndarray] | None = field(default=None, compare=False, repr=False)

    def worst(self, n: int = 5) -> tuple[FaceDeviation, ...]:
        return tuple(sorted(self.faces, key=lambda f: -f.max)[:n])


def deviation(a: Solid, b: Solid | DistanceField, *, budget: float = math.inf, tol: float = 0.0) -> Deviation:
    """Deviation of A's faces from body B (one direction; call it both ways for Hausdorff).
    ``budget``: seconds; faces not reached by then are left out and ``complete`` is False.
    ``tol``: each face records the share of its area farther than this from B."""
    t0 = time.perf_counter()
    to_b = b if isinstance(b, DistanceField) else DistanceField(b)
    faces, sq, area, n = [], 0.0, 0.0, 0
    cloud_p, cloud_d = [], []
    complete = True
    for i, face in enumerate(a.faces):
        if time.perf_counter() - t0 > budget:
            complete = False
            break
        p, _, w = face_rule(face, _polylines(face))
        pts = np.concatenate([p, _edge_points(face)])
        d, nearest, _ = to_b(pts)
        cloud_p.append(pts), cloud_d.append(d)
        dq = d[:len(p)]
        fa, fsq = float(w.sum()), float(w @ (dq * dq))
        j = int(np.argmax(d)) if len(d) else 0
        where = tuple(float(x) for x in pts[j]) if len(d) else (math.nan,) * 3
        ids, counts = np.unique(nearest[:len(p)] if len(p) else nearest, return_counts=True)
        order = np.argsort(-counts)
        near = tuple((int(ids[k]), float(counts[k] / counts.sum())) for k in order[:3])
        share = float(w @ (dq > tol)) / fa if fa > 0 else 0.0
        faces.append(FaceDeviation(i, face.name, fa, math.sqrt(fsq / fa) if fa > 0 else 0.0,
                                   float(d[j]) if len(d) else 0.0, where, near, share))
        sq, area, n = sq + fsq, area + fa, n + len(d)
    worst = max(faces, key=lambda f: f.max) if faces else None
    cloud = None
    if cloud_p:
        cp, cd = np.concatenate(cloud_p), np.concatenate(cloud_d)
        step = max(1, len(cp) // CLOUD_POINTS)
        cloud = (cp[::step], cd[::step])
    return Deviation(math.sqrt(sq / area) if area > 0 else 0.0, worst.max if worst else 0.0,
                     worst.where if worst else (math.nan,) * 3, tuple(faces), n, time.perf_counter() - t0, complete,
                     cloud)


def _curve_samples(face: TrimmedFace) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """(curve index, parameters, 3D points) along each trimming curve of the face."""
    out = []
    for k, c in enumerate(c for loop in face.loops for c in loop):
        bp = c.breakpoints()
        t = np.concatenate([np.linspace(x, y, CURVE_SAMPLES // 2 + 1) for x, y in zip(bp[:-1], bp[1:])])
        q = c.points(t)
        out.append((k, t, _trim_space(face, q[:, 0], q[:, 1])[0]))
    return out


def _edge_points(face: TrimmedFace) -> np.ndarray:
    """Points along the face's trimming curves (where a removed fillet or a moved edge shows)."""
    pts = [p for _, _, p in _curve_samples(face)]
    return np.concatenate(pts) if pts else np.empty((0, 3))
