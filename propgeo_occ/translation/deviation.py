"""Geometric deviation of body A from body B, on our own trimmed-NURBS faces (numpy and scipy).

* **Distances.** Each sample of A gets its distance to B from
  :class:`~propgeo_occ.translation.distance.DistanceField`. That distance is never below the true
  one, and it is *certain* when the projection that gave it converged and passed its test.
* **The max, never overstated.** The reported max is over distances that are certain. Before it
  is reported, each face's largest distance is checked by an independent exact method, if one is
  given (``exact``: OCCT's BRepExtrema from :func:`propgeo_occ.translation.pairs.compare`), until
  the method confirms it (a distance is the smaller of the two), and so are the uncertain ones
  beyond the tolerance. The worst points are then refined on A's faces, by quadratic fits over
  the face's parameters or along its boundary curves, up to the true local max, every refined
  distance checked the same way. So the max is a distance actually reached between a point of A
  and B (a lower bound of the true one), and it sits at the true one wherever the worst point is
  a smooth local max.
* **How far the true max can lie above it.** A distance to B is 1-Lipschitz, and every point of
  a face lies within the face's *cover* of one of its samples. So the true max is at most
  ``bound`` = max over faces of (the face's max + its cover), and the report says so.
* **RMS as a surface integral.** Per face of A, ``∫ d² dS`` and ``∫ dS`` come from our tensor
  Gauss rule on the face's knot-span cells (positive area weights, points inside the trim). The
  RMS is therefore the mean over the surface, not over a point cloud.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..brep import Solid
from .distance import DistanceField, FaceSamples, Trim, sample_face

CLOUD_POINTS = 20000
QUERY_POINTS = 16384  # samples of A asked about at once (a time budget is checked between such batches)
VERIFY_ROUNDS = 12  # rounds of checking each face's largest distance with the exact method
VERIFY_BEYOND = 512  # uncertain distances beyond the tolerance checked by the exact method, at most
REFINE_FACES = 6  # faces whose worst points are refined
REFINE_ROUNDS = 8
REFINE_RTOL = 1e-8  # a refinement round that raises the max by less than this (relative) counts as flat
ROUND_OFF = 1e-12  # distances below this, relative to the coordinates, are round-off

Exact = Callable[[np.ndarray], np.ndarray]  # points (n, 3) -> their exact distances to B (n,)


@dataclass(frozen=True, slots=True)
class FaceDeviation:
    """One face of A against body B: RMS (surface integral) and max of the distance, where the
    max is, and the faces of B its samples lie nearest to."""

    index: int
    name: str
    area: float
    rms: float
    max: float
    where: tuple[float, float, float]
    nearest_faces: tuple[tuple[int, float], ...]  # (face of B, share of this face's samples)
    beyond: float = 0.0  # share of the face's area farther from B than the tolerance given
    cover: float = 0.0  # every point of the face lies within this of a sample: its true max ≤ max + cover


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
    bound: float = 0.0  # the true max lies in [max, bound]
    uncertain: int = 0  # distances beyond the tolerance that no projection settled and nothing verified
    verified: int = 0  # distances checked by the exact method
    # A's sampled points and their distances to B (at most CLOUD_POINTS), for pictures
    cloud: tuple[np.ndarray, np.ndarray] | None = field(default=None, compare=False, repr=False)

    def worst(self, n: int = 5) -> tuple[FaceDeviation, ...]:
        return tuple(sorted(self.faces, key=lambda f: -f.max)[:n])


@dataclass
class _FaceRun:
    samples: FaceSamples
    trim: Trim
    d: np.ndarray
    near: np.ndarray
    certain: np.ndarray
    extra: list  # refined points: (distance, point)


def deviation(a: Solid | DistanceField, b: Solid | DistanceField, *, budget: float = math.inf, tol: float = 0.0,
              exact: Exact | None = None) -> Deviation:
    """Deviation of A's faces from body B (one direction; call it both ways for Hausdorff).

    ``budget``: seconds; faces not reached by then are left out and ``complete`` is False.
    ``tol``: each face records the share of its area farther than this from B.
    ``exact``: exact distances to B for the few points no projection settled (see the module
    docstring); without it they are counted in ``uncertain`` where they matter.
    """
    t0 = time.perf_counter()
    to_b = b if isinstance(b, DistanceField) else DistanceField(b)
    solid = a.solid if isinstance(a, DistanceField) else a
    runs: list[_FaceRun] = []
    complete = True
    pending: list[tuple[FaceSamples, Trim]] = []
    waiting = 0  # samples in pending

    def flush():  # one query for the samples of several faces: B's faces are visited once for all
        r = to_b.query(np.concatenate([s.points for s, _ in pending]))
        at = np.cumsum([0] + [len(s.points) for s, _ in pending])
        for k, (s, trim) in enumerate(pending):
            part = slice(at[k], at[k + 1])
            runs.append(_FaceRun(s, trim, r.distance[part], r.face[part], r.certain[part], []))
        pending.clear()

    for i, face in enumerate(solid.faces):
        if time.perf_counter() - t0 > budget:
            complete = False
            break
        pending.append((a.samples[i], a.trims[i]) if isinstance(a, DistanceField) else sample_face(face, i))
        waiting += len(pending[-1][0].points)
        if waiting >= QUERY_POINTS:
            flush()
            waiting = 0
    if pending:
        flush()
    verified = _verify(runs, exact, tol)
    _refine(solid, runs, to_b, exact)
    faces = [_face_result(solid, run, tol) for run in runs]
    n = sum(len(run.d) for run in runs)
    uncertain = sum(int(np.count_nonzero(~run.certain & (run.d > tol))) for run in runs)
    worst = max(faces, key=lambda f: f.max) if faces else None
    area = sum(f.area for f in faces)
    sq = sum(f.rms * f.rms * f.area for f in faces)
    cloud = None
    if runs:
        cp = np.concatenate([run.samples.points for run in runs])
        cd = np.concatenate([run.d for run in runs])
        step = max(1, len(cp) // CLOUD_POINTS)
        cloud = (cp[::step], cd[::step])
    bound = max((f.max + f.cover for f in faces), default=0.0)
    return Deviation(math.sqrt(sq / area) if area > 0 else 0.0, worst.max if worst else 0.0,
                     worst.where if worst else (math.nan,) * 3, tuple(faces), n, time.perf_counter() - t0, complete,
                     bound, uncertain, verified, cloud)


def _verify(runs: list[_FaceRun], exact: Exact | None, tol: float) -> int:
    """Check distances with the exact method: each face's largest, until it is one the exact
    method confirms (so no face's max, and no reported worst point, rests on our projection
    alone), and the uncertain ones beyond the tolerance (they decide which faces differ),
    largest first."""
    if exact is None or not runs:
        return 0
    d = np.concatenate([r.d for r in runs])
    certain = np.concatenate([r.certain for r in runs])
    pts = np.concatenate([r.samples.points for r in runs])
    start = np.cumsum([0] + [len(r.d) for r in runs])
    owner = np.repeat(np.arange(len(runs)), np.diff(start))
    checked = np.zeros(len(d), bool)
    done = 0

    def check(idx):
        nonlocal done
        e = np.asarray(exact(pts[idx]), float)
        d[idx] = np.minimum(d[idx], e)
        certain[idx] = True
        checked[idx] = True
        done += len(idx)

    for _ in range(VERIFY_ROUNDS):  # each face's top, until the exact method confirms it
        key = np.where(certain | ~checked, d, -np.inf)
        order = np.lexsort((-key, owner))
        top = order[np.searchsorted(owner[order], np.arange(len(runs)))]
        top = top[(np.diff(start) > 0) & ~checked[top] & (key[top] > 0)]
        if not len(top):
            break
        check(top)
    beyond = np.flatnonzero(~certain & (d > tol))
    if len(beyond):
        check(beyond[np.argsort(-d[beyond])][:VERIFY_BEYOND])
    for k, r in enumerate(runs):
        r.d, r.certain = d[start[k]:start[k + 1]], certain[start[k]:start[k + 1]]
    return done


def _refine(solid: Solid, runs: list[_FaceRun], to_b: DistanceField, exact: Exact | None) -> None:
    """Refine the worst points of the worst faces towards their local max on A: quadratic fits
    over a shrinking stencil in the face's (u, v), or along its boundary curve."""
    if not runs:
        return
    top = max((float(r.d.max()) for r in runs if len(r.d)), default=0.0)
    scale = max((float(np.abs(r.samples.points).max()) for r in runs if len(r.d)), default=0.0)
    if not top > ROUND_OFF * (1.0 + scale):  # coincident to round-off: nothing to refine
        return
    worst = sorted((r for r in runs if len(r.d)), key=lambda r: -float(r.d.max()))[:REFINE_FACES]
    for run in worst:
        s = run.samples
        face = solid.faces[s.index]
        for boundary in (False, True):
            sel = np.flatnonzero((s.curve >= 0) == boundary)
            if not len(sel):
                continue
            j = sel[int(np.argmax(run.d[sel]))]
            if run.d[j] < 0.5 * top:
                continue
            if boundary:
                got = _refine_curve(run.trim, int(s.curve[j]), s.t[j], run.d[j], to_b, exact)
            else:
                got = _refine_surface(face, run.trim, s.uv[j], s.step, run.d[j], to_b, exact)
            if got is not None:
                run.extra.append(got)


_STENCIL = np.array([(a, b) for a in (-1, 0, 1) for b in (-1, 0, 1)], float)
_FIT = np.linalg.pinv(np.c_[np.ones(9), _STENCIL[:, 0], _STENCIL[:, 1], _STENCIL[:, 0] ** 2,
                            _STENCIL[:, 0] * _STENCIL[:, 1], _STENCIL[:, 1] ** 2])


def _distance(pts: np.ndarray, to_b: DistanceField, exact: Exact | None) -> np.ndarray:
    r = to_b.query(pts)
    d = r.distance.copy()
    if exact is not None:  # a refined point may become the reported worst: confirm every one
        d = np.minimum(d, np.asarray(exact(pts), float))
    elif not np.all(r.certain):
        d[~r.certain] = -np.inf  # an unsettled distance is not used to raise the max
    return d


def _refine_surface(face, trim: Trim, uv0, step, d0, to_b, exact):
    (u0, u1), (v0, v1) = face.trim_domain()
    best_uv, best = np.array(uv0, float), float(d0)
    h = 0.5 * np.array(step, float)
    flat = 0
    for _ in range(REFINE_ROUNDS):
        if flat >= 2:  # two rounds that raised the max by less than REFINE_RTOL: it is found
            break
        before = best
        uv = best_uv + _STENCIL * h
        uv[:, 0] = np.clip(uv[:, 0], u0, u1)
        uv[:, 1] = np.clip(uv[:, 1], v0, v1)
        ok = trim.inside(uv)
        pts = trim.space(uv[:, 0], uv[:, 1])[0]
        d = np.full(9, -np.inf)
        if ok.any():
            d[ok] = _distance(pts[ok], to_b, exact)
        d[4] = best
        if not np.all(np.isfinite(d)):
            k = int(np.argmax(d))
            if d[k] > best:
                best, best_uv = float(d[k]), uv[k]
            h *= 0.5
            continue
        c = _FIT @ d
        hess = np.array([[2 * c[3], c[4]], [c[4], 2 * c[5]]])
        moved = False
        if np.all(np.linalg.eigvalsh(hess) < 0):
            x = np.clip(np.linalg.solve(hess, -c[1:3]), -2.0, 2.0)
            cand = best_uv + x * h
            if trim.inside(cand[None])[0]:
                dc = _distance(trim.space(cand[:1], cand[1:])[0], to_b, exact)[0]
                if dc > best:
                    best, best_uv, moved = float(dc), cand, True
        k = int(np.argmax(d))
        if d[k] > best:
            best, best_uv, moved = float(d[k]), uv[k], True
        if not moved:
            h *= 0.5
        flat = flat + 1 if best - before <= REFINE_RTOL * best else 0
    if best <= d0:
        return None
    return best, trim.space(best_uv[:1], best_uv[1:])[0][0]


def _refine_curve(trim: Trim, i: int, t0, d0, to_b, exact):
    c = trim.curves[i]
    a, b = c.domain
    bp = c.breakpoints()
    h = 0.5 * float(np.diff(bp).max()) / 24
    best_t, best = float(t0), float(d0)

    def pts_at(t):
        return trim.boundary(i, np.asarray(t, float))[0]

    flat = 0
    for _ in range(REFINE_ROUNDS):
        if flat >= 2:
            break
        before = best
        t = np.clip(best_t + np.array([-h, 0.0, h]), a, b)
        d = _distance(pts_at(t), to_b, exact)
        d[1] = best
        curv = d[0] - 2 * d[1] + d[2]
        moved = False
        if curv < 0 and np.all(np.isfinite(d)):
            x = float(np.clip(0.5 * (d[0] - d[2]) / curv, -2.0, 2.0))
            tc = float(np.clip(best_t + x * h, a, b))
            dc = _distance(pts_at([tc]), to_b, exact)[0]
            if dc > best:
                best, best_t, moved = float(dc), tc, True
        k = int(np.argmax(d))
        if d[k] > best:
            best, best_t, moved = float(d[k]), float(t[k]), True
        if not moved:
            h *= 0.5
        flat = flat + 1 if best - before <= REFINE_RTOL * best else 0
    if best <= d0:
        return None
    return best, pts_at([best_t])[0]


def _face_result(solid: Solid, run: _FaceRun, tol: float) -> FaceDeviation:
    s = run.samples
    d = run.d
    dq = d[: s.n_interior]
    area = float(s.weights.sum())
    sq = float(s.weights @ (dq * dq)) if s.n_interior else 0.0
    # the max: over certain distances (an unsettled one could be overstated) and refined points
    sure = np.where(run.certain, d, -np.inf)
    cand = [(float(v), p) for v, p in run.extra]
    if len(sure) and np.isfinite(sure).any():
        k = int(np.argmax(sure))
        cand.append((float(sure[k]), s.points[k]))
    if cand:
        mx, at = max(cand, key=lambda x: x[0])
        where = tuple(float(x) for x in at)
    else:
        mx, where = 0.0, (math.nan,) * 3
    near = run.near[: s.n_interior] if s.n_interior else run.near
    ids, counts = np.unique(near, return_counts=True)
    order = np.argsort(-counts)
    nearest = tuple((int(ids[k]), float(counts[k] / counts.sum())) for k in order[:3])
    share = float(s.weights @ (dq > tol)) / area if area > 0 else 0.0
    return FaceDeviation(s.index, solid.faces[s.index].name, area, math.sqrt(sq / area) if area > 0 else 0.0,
                         mx, where, nearest, share, s.cover)
