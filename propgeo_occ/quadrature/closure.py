"""The gap closure: the surface that makes a B-rep's faces watertight, as quadrature points.

The faces of a CAD solid meet only within their tolerances: along an edge, the two faces'
boundary images (their p-curves mapped onto their surfaces) are two curves a small distance
δ(t) apart. An integral over a surface that does not close depends on the point it is taken
about. We integrate over a closed surface instead: the faces, plus

* a **ribbon** along every edge shared by two faces, ruled between the two boundary images at
  equal edge parameter, ``R(λ, s) = α(λ) + s (β(λ) − α(λ))``, oriented against both faces'
  boundaries (the p-curves of one edge share the 3D curve's parameter: OCCT's SameParameter);
* a **vertex patch** wherever the ribbons and the faces' own boundaries leave a hole around a
  vertex: the holes are the cycles of the graph whose nodes are the coedges' ends, linked by
  the ribbons' ends and by each face's corners; each cycle is fanned from its centroid.

The closed surface's integrals do not depend on the reference point, to round-off. What stays
uncertain is only the closing pieces' shape. Another admissible ribbon joins α(λ) to β(λ + σ)
instead (at closest points: σ = −d·α'/|α'|², d = β − α); to first order in σ that changes the
enclosed volume by ∫ σ [d', d, α'] / 6 dλ, so a gap that keeps its direction along the edge
(a face moved off its neighbours) costs nothing and only a twisting one does. A hole's fan is
one of its spanning surfaces; another differs by at most its area times how far the hole's
points leave their mean plane. Those volumes (three times the first-order ribbon term, for
what is not first order), placed where they are, are the closure's part of the error estimate
(:attr:`ClosureSurface.shape_weights`). The ribbons' area is reported beside the faces' area,
which stays the area (what OCCT and CAD systems report).

Along λ each ribbon is integrated by a composite Gauss rule on the union of both p-curves'
Bezier pieces and their crossings with their surfaces' knot lines (where the integrand is
analytic), with a higher rule beside it; intervals are bisected until the two agree to the
solid's tolerance (as its faces' blocks are judged). Across (s) the moment integrands are
polynomials of degree ≤ 4 (x and R_λ are linear in s), exact with 3 points. Ribbons whose two
faces meet to round-off at every node of the first rule (most edges of most files: one analytic
curve on both faces) keep that rule and are not integrated further. Edges used by one face only (open
shells, surface bodies) or by more than two stay open: the solid is then not closed by this
module and the closure policy of :mod:`propgeo_occ.properties.closure` decides.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..nurbs.bezier import bezier_segments_stacked
from ..nurbs.kernels import piece_points
from ..nurbs.parammap import forward_many, map_params
from .plan import PatchIndex, SolidPlan, face_points, patch_index
from .rules import gauss_legendre

RIBBON_RULE = (3, 5)  # Gauss points per λ-interval (between breaks, where the integrand is analytic): the rule and its check
ACROSS = (3, 3)  # Gauss points across a ribbon (exact for the moments: degree 4 in s; a ribbon is δ wide)
PATCH_RULE = 3  # collapsed Gauss points per direction on each fan triangle (exact for the moments, degree 3 on a flat triangle)
MAX_LEVELS = 8  # bisections of a ribbon interval at most
JUMP = 4  # bisections of an interval in one pass at most (16 parts)
SPLIT_AT_KNOTS = True
SPLIT_AT_PIECES = True
INITIAL_PARTS = 4
EPS = np.finfo(float).eps


@dataclass(frozen=True, slots=True)
class ClosureSurface:
    """Quadrature points of the closing pieces of a solid, under two rules.

    x, n : (3, m) points and oriented normals (R_s × R_λ or the triangle's normal, carrying the
        area element); w : (m,) weights; rule : (m,) 0 for the rule, 1 for its check (the
        check is the value kept), 2 for points of both (the patches' rule is exact)
    shape_points, shape_weights : (3, q), (q,): volumes (the ribbons' twist term, the patches'
        area × bend) and where they are; the closure's part of a row's error is
        Σ shape_weights · |density of that row at shape_points| (1 for the volume)
    ribbon_area : area of the ribbons and patches (the check rule)
    widest : the largest distance between two faces' boundary images (δ max)
    closed : every edge is shared by exactly two consistently oriented faces and every hole
        was closed: the faces with these pieces bound a closed surface
    open_edges : edges used by one face only (free edges of an open shell)
    bad_edges : edges used by more than two faces, or by two with the same orientation
    open_holes : vertex cycles that could not be closed (at free or bad edges)
    n_ribbons, n_patches : counts
    defects : the ribbons wider than the file allows (twice the larger tolerance of their edge
        and its vertices): gaps the file's precision cannot explain, bridged but not a tolerance
        gap, each as (face A, face B, widest, allowed, ribbon area), faces by their index
    """

    x: np.ndarray
    n: np.ndarray
    w: np.ndarray
    rule: np.ndarray
    shape_points: np.ndarray
    shape_weights: np.ndarray
    ribbon_area: float
    widest: float
    closed: bool
    open_edges: int
    bad_edges: int
    open_holes: int
    n_ribbons: int
    n_patches: int
    defects: tuple[tuple[int, int, float, float, float], ...] = ()

    @property
    def defect_area(self) -> float:
        return sum(d[4] for d in self.defects)

    @property
    def empty(self) -> bool:
        return self.w.size == 0

    def sums(self, origin: np.ndarray, terms) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(value, error, abs_sum) of ``terms`` over the closing pieces about ``origin``: the check
        rule's value, the two rules' difference, the sum of |contributions|."""
        if self.empty:
            z = np.zeros(terms(np.zeros((3, 1)), np.ones((3, 1))).shape[0])
            return z, z, z
        vals = terms(self.x - origin[:, None], self.n) * self.w
        both = vals[:, self.rule == 2].sum(axis=1)
        hi = vals[:, self.rule == 1].sum(axis=1) + both
        lo = vals[:, self.rule == 0].sum(axis=1) + both
        return hi, np.abs(hi - lo), np.abs(vals[:, self.rule >= 1]).sum(axis=1)


@dataclass(frozen=True, slots=True)
class _CoEdges:
    """All coedges of a solid's faces, as arrays."""

    face: np.ndarray
    edge: np.ndarray
    t0: np.ndarray
    t1: np.ndarray
    maps: np.ndarray  # (k, 3) map_params of the edge-parameter map
    same: np.ndarray
    forward: np.ndarray
    loop: np.ndarray
    position: np.ndarray
    degenerated: np.ndarray
    tau: np.ndarray  # +1: the face's outward boundary runs along the edge's direction
    curves: "_Curves"
    deviation: np.ndarray  # (k,) p-curve image to 3D curve (inf: unknown)
    length: np.ndarray  # (k,) edge length (inf: unknown)
    tolerance: np.ndarray  # (k,) what the file allows the image to stray by (inf: unknown)
    knots: list | None = None  # per face of the solid, its interior knot lines (u, v) in trimming space
    box: np.ndarray | None = None  # (faces, 2, 2) per face, the (u, v) ranges its coedges span


@dataclass(frozen=True, slots=True)
class _Curves:
    """The coedges' p-curves as rational Bezier pieces, stacked by degree: ``pieces[p]`` is
    (pw (m, p+1, 3), curve (m,), lo (m,), hi (m,)) with each piece's parameter interval; ``key``
    and ``order`` find the piece of (curve, parameter) by one sorted search."""

    pieces: dict
    key: np.ndarray
    order: np.ndarray  # (total,) (degree, index in its stack) of the sorted pieces
    start: np.ndarray  # (k,) curve domain start
    width: np.ndarray  # (k,) curve domain width

    def evaluate(self, curve: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Points (m, 2) and d/ds (m, 2) of curves ``curve`` at parameters ``s``."""
        q = 2.0 * curve + np.clip((s - self.start[curve]) / self.width[curve], 0.0, 1.0)
        i = np.clip(np.searchsorted(self.key, q, side="right") - 1, 0, self.key.size - 1)
        deg, idx = self.order[i, 0], self.order[i, 1]
        uv, duv = np.empty((s.size, 2)), np.empty((s.size, 2))
        for p in np.unique(deg):  # over degrees
            sel = np.flatnonzero(deg == p)
            pw, _, lo, hi = self.pieces[int(p)]
            j = idx[sel]
            h = hi[j] - lo[j]
            c, dc = piece_points(pw, j, (s[sel] - lo[j]) / h)
            pt = c[:, :2] / c[:, 2:]
            uv[sel] = pt
            duv[sel] = (dc[:, :2] - pt * dc[:, 2:]) / c[:, 2:] / h[:, None]
        return uv, duv


def _curve_set(curves) -> _Curves:
    same: dict[tuple, list[int]] = {}
    for k, c in enumerate(curves):  # bookkeeping over curves; extraction by group below
        same.setdefault((c.degree, c.ctrl.shape[0], c.knots.tobytes()), []).append(k)
    by_degree: dict[int, list] = {}
    for (p, _, _), members in same.items():
        cs = [curves[k] for k in members]
        w = np.stack([c.weights for c in cs])[..., None]
        hom = np.concatenate([np.stack([c.ctrl for c in cs]) * w, w], axis=2)
        pw, breaks = bezier_segments_stacked(p, cs[0].knots, hom)  # (g, m, p+1, 3)
        g, m = pw.shape[:2]
        owner = np.repeat(np.array(members), m)
        lo = np.tile(breaks[:-1], g)
        hi = np.tile(breaks[1:], g)
        by_degree.setdefault(p, []).append((pw.reshape(g * m, p + 1, 3), owner, lo, hi))
    pieces = {p: tuple(np.concatenate([v[i] for v in items]) for i in range(4)) for p, items in by_degree.items()}
    start = np.array([c.domain[0] for c in curves])
    width = np.array([c.domain[1] - c.domain[0] for c in curves])
    width = np.where(width > 0, width, 1.0)
    keys, order = [], []
    for p, (pw, owner, lo, hi) in pieces.items():
        keys.append(2.0 * owner + (lo - start[owner]) / width[owner])
        order.append(np.column_stack([np.full(owner.size, p), np.arange(owner.size)]))
    key, order_ = np.concatenate(keys), np.concatenate(order)
    srt = np.argsort(key, kind="stable")
    return _Curves(pieces, key[srt], order_[srt], start, width)


def _coedges(solid) -> _CoEdges | None:
    rows = [(fi, ce) for fi, f in enumerate(solid.faces) for ce in f.coedges]
    if not rows:
        return None
    face = np.array([fi for fi, _ in rows])
    ce = [c for _, c in rows]
    sign = np.array([solid.faces[fi].sign for fi, _ in rows])
    forward = np.array([c.forward for c in ce])
    knots = [f.trim_knots() for f in solid.faces]
    pts = [c.curve.ctrl for c in ce]
    box = np.zeros((len(solid.faces), 2, 2))
    box[:, :, 0], box[:, :, 1] = np.inf, -np.inf
    allp = np.concatenate(pts)
    fid = np.repeat(face, [p.shape[0] for p in pts])
    np.minimum.at(box[:, :, 0], fid, allp - 1.0)
    np.maximum.at(box[:, :, 1], fid, allp + 1.0)
    return _CoEdges(
        face, np.array([c.edge for c in ce], dtype=np.int64), np.array([c.t0 for c in ce]), np.array([c.t1 for c in ce]),
        np.array([map_params(c.pmap) for c in ce], dtype=float).reshape(-1, 3), np.array([c.same_parameter for c in ce]),
        forward, np.array([c.loop for c in ce]), np.array([c.position for c in ce]), np.array([c.degenerated for c in ce]),
        np.where(forward, 1.0, -1.0) * sign, _curve_set([c.curve for c in ce]),
        np.array([c.deviation for c in ce], dtype=float), np.array([c.length for c in ce], dtype=float),
        np.array([c.tolerance for c in ce], dtype=float), knots, box)


def _coedge_points(plan: PatchIndex, co: _CoEdges, k: np.ndarray, lam: np.ndarray):
    """Points (m, 3) and d/dλ (m, 3) of coedges ``k`` at normalised edge parameters λ."""
    t = co.t0[k] + lam * (co.t1[k] - co.t0[k])
    mp = co.maps[k]
    if np.any(mp[:, 2]):
        s, ds = forward_many(t, mp[:, 0], mp[:, 1], mp[:, 2])
    else:  # every curve parametrised by the edge parameter itself
        s, ds = t, np.ones_like(t)
    uv, duv = co.curves.evaluate(k, s)
    x, xu, xv = face_points(plan, co.face[k], uv[:, 0], uv[:, 1])  # plan: the faces' PatchIndex
    scale = ds * (co.t1[k] - co.t0[k])
    return x, (xu * duv[:, :1] + xv * duv[:, 1:]) * scale[:, None]


def _pairs(co: _CoEdges):
    """Ribbons (A, B coedge indices) and the counts of open and bad edges."""
    live = np.flatnonzero(~co.degenerated)
    order = live[np.argsort(co.edge[live], kind="stable")]
    e = co.edge[order]
    starts = np.flatnonzero(np.concatenate([[True], e[1:] != e[:-1]]))
    counts = np.diff(np.append(starts, e.size))
    two = starts[counts == 2]
    a, b = order[two], order[two + 1]
    consistent = co.tau[a] == -co.tau[b]
    return a[consistent], b[consistent], int(np.sum(counts == 1)), int(np.sum(counts > 2) + np.sum(~consistent))


def _ribbon_intervals(co: _CoEdges, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(ribbon, λ0, λ1) of every interval between the pieces' ends of both p-curves."""
    if not SPLIT_AT_PIECES:
        k = INITIAL_PARTS
        return np.arange(a.size).repeat(k), np.tile(np.arange(k) / k, a.size), np.tile(np.arange(1, k + 1) / k, a.size)
    rib, lam = [np.arange(a.size).repeat(2)], [np.tile([0.0, 1.0], a.size)]
    for side in (a, b):
        pos = np.full(co.face.size, -1)
        pos[side] = np.arange(side.size)
        for k, s in _breaks(co):
            # breaks of the curves of this side (piece ends, knot lines of their faces),
            # mapped to the edge parameter and λ
            sel = np.flatnonzero(pos[k] >= 0)
            if not sel.size:
                continue
            k, s = k[sel], s[sel]
            mp = co.maps[k]
            t = np.where(mp[:, 2] > 0, _inverse_many(s, mp), s)
            width = co.t1[k] - co.t0[k]
            lam.append((t - co.t0[k]) / np.where(width != 0, width, 1.0))
            rib.append(pos[k])
    r, lm = np.concatenate(rib), np.clip(np.concatenate(lam), 0.0, 1.0)
    srt = np.lexsort((lm, r))
    r, lm = r[srt], lm[srt]
    keep = np.concatenate([[True], (r[1:] != r[:-1]) | (lm[1:] - lm[:-1] > 1e-12)])
    r, lm = r[keep], lm[keep]
    nxt = np.flatnonzero(r[1:] == r[:-1])
    return r[nxt], lm[nxt], lm[nxt + 1]


def _breaks(co: _CoEdges):
    """(coedge, curve parameter) of every point where a coedge's integrand is not smooth: the
    ends of its p-curve's Bezier pieces and where those cross a knot line of its face's
    surface (exact roots, as the cells are cut): between them a ribbon's integrand is
    analytic and Gauss converges geometrically."""
    from .cells import _crossings, _grids

    plan_knots = co.knots if SPLIT_AT_KNOTS else None
    box = co.box
    out = []
    for p, (pw, owner, lo, hi) in co.curves.pieces.items():
        out.append((owner, lo))
        if plan_knots is None:
            continue
        f = co.face[owner]
        faces = np.unique(f)
        local = np.searchsorted(faces, f)
        assert box is not None  # set with the knots
        lo_uv, hi_uv = box[faces, :, 0], box[faces, :, 1]
        grids = []
        for d in range(2):
            knots = [plan_knots[int(fi)][d] for fi in faces]
            grids.append(_grids(lo_uv[:, d], hi_uv[:, d], knots, np.zeros(faces.size)))
        rows, t = _crossings(pw, local, (grids[0], grids[1]))
        if rows.size:
            out.append((owner[rows], lo[rows] + t * (hi[rows] - lo[rows])))
    return out


def _inverse_many(s: np.ndarray, mp: np.ndarray) -> np.ndarray:
    """Inverse of :func:`forward_many` for arc maps (theta0, span sweep, n_spans)."""
    theta0, delta, n = mp[:, 0], mp[:, 1], np.maximum(mp[:, 2], 1)
    x = s * n
    j = np.clip(np.floor(x), 0, n - 1)
    tau = x - j
    return theta0 + j * delta + 2 * np.arctan((2 * tau - 1) * np.tan(delta / 4)) + delta / 2


def _ribbon_points(plan, co, a, b, rib, l0, l1, n_along: int, n_across: int, closest: bool):
    """Quadrature points of the ribbon intervals under one rule: x, n (3, m), w (m,), the
    interval of each point, and per λ-node (δ, |α'|, midpoint, weight) for the shape measure."""
    g, gw = gauss_legendre(n_along)
    lam = (l0[:, None] + (l1 - l0)[:, None] * g[None, :]).ravel()
    wl = ((l1 - l0)[:, None] * gw[None, :]).ravel()
    ka, kb = a[rib].repeat(n_along), b[rib].repeat(n_along)
    alpha, da = _coedge_points(plan, co, ka, lam)
    if closest:
        mu, dmu = _closest(plan, co, ka, kb, lam, alpha)
        beta, db = _coedge_points(plan, co, kb, mu)
        db = db * dmu[:, None]
    else:
        beta, db = _coedge_points(plan, co, kb, lam)
    gs, gsw = gauss_legendre(n_across)
    d = beta - alpha  # R_s
    # R(λ, s) = α + s d, R_λ = α' + s (β' − α'); n = τ_A (R_s × R_λ)
    sgn = co.tau[ka]
    x = alpha[:, None, :] + gs[None, :, None] * d[:, None, :]
    r_l = da[:, None, :] + gs[None, :, None] * (db - da)[:, None, :]
    nrm = np.cross(np.broadcast_to(d[:, None, :], r_l.shape), r_l) * sgn[:, None, None]
    w = wl[:, None] * gsw[None, :]
    piece = np.repeat(rib, n_along)[:, None].repeat(n_across, axis=1)
    delta = np.linalg.norm(d, axis=1)
    # the closure's shape: sliding the ruling along β by σ changes the enclosed volume by
    # ∫ σ [d', d, α'] / 6 dλ to first order (a gap that keeps its direction costs nothing);
    # σ between 0 and the closest point's shift |d·α'| / |α'|², a factor 3 for what is not
    # first order
    speed2 = np.maximum(np.einsum("ij,ij->i", da, da), 1e-300)
    sigma = np.abs(np.einsum("ij,ij->i", d, da)) / speed2
    twist = np.abs(np.einsum("ij,ij->i", db - da, np.cross(d, da)))
    shape = (delta, 0.5 * sigma * twist * wl, 0.5 * (alpha + beta), wl)
    return x.reshape(-1, 3).T, nrm.reshape(-1, 3).T, w.ravel(), piece.ravel(), shape


def _project(plan, co, kb, guess, target, steps: int = 12):
    """Normalised parameters on coedges ``kb`` of the points closest to ``target`` (Gauss-Newton
    from ``guess``, kept in [0, 1]), all points at once."""
    mu = guess.copy()
    for _ in range(steps):  # Gauss-Newton iterations
        p, dp = _coedge_points(plan, co, kb, mu)
        step = np.einsum("ij,ij->i", target - p, dp) / np.maximum(np.einsum("ij,ij->i", dp, dp), 1e-300)
        mu = np.clip(mu + step, 0.0, 1.0)
    return mu


def _closest(plan, co, ka, kb, lam, alpha):
    """The other admissible ruling, for measuring how much the closure's shape matters: each
    point α(λ) of A joined to its closest point β(μ) of B, corrected linearly so that the ends
    stay joined end to end (μ(0) = 0, μ(1) = 1: the vertex patches close them), μ(λ) and dμ/dλ
    (central differences)."""
    def ruled(lv, guess):
        mu = _project(plan, co, kb, guess, _coedge_points(plan, co, ka, lv)[0])
        return mu

    zero, one = np.zeros_like(lam), np.ones_like(lam)
    m0, m1 = ruled(zero, zero), ruled(one, one)
    mu = ruled(lam, lam)
    h = 1e-5
    lp, lm = np.minimum(lam + h, 1.0), np.maximum(lam - h, 0.0)
    dmu = (ruled(lp, mu) - ruled(lm, mu)) / (lp - lm)
    mu = np.clip(mu - (1 - lam) * m0 + lam * (1 - m1), 0.0, 1.0)
    return mu, dmu + m0 + (1 - m1)


def _holes(plan, co: _CoEdges, a: np.ndarray, b: np.ndarray):
    """The holes left at vertices, as cycles of points: (points (h, 3) concatenated, cycle
    start offsets), and the number of cycles that could not be closed.

    Nodes are coedge ends (2 k + e, e = 0 at λ = 0). Directed links go against the closed
    surface's own boundary: at a face's corner, from the start of the next coedge in the loop
    to the end of the previous one (reversed for a face whose outward normal is −S_u × S_v);
    at a ribbon's end, the way its orientation leaves open."""
    k = co.face.size
    succ = np.full(2 * k, -1)
    # face corners: consecutive coedges of each loop (cyclic), in loop direction
    order = np.lexsort((co.position, co.loop, co.face))
    f, lp = co.face[order], co.loop[order]
    first = np.concatenate([[True], (f[1:] != f[:-1]) | (lp[1:] != lp[:-1])])
    start_of = np.maximum.accumulate(np.where(first, np.arange(k), 0))
    last = np.append(first[1:], True)
    nxt = np.where(last, start_of, np.arange(k) + 1)
    cj, cn = order, order[nxt]
    end_j = 2 * cj + co.forward[cj].astype(int)  # loop-direction end of c_j
    start_n = 2 * cn + (~co.forward[cn]).astype(int)  # loop-direction start of c_{j+1}
    fsign = co.tau * np.where(co.forward, 1.0, -1.0)  # the face's own orientation (±1)
    outward = fsign[cj]
    src = np.where(outward > 0, start_n, end_j)
    dst = np.where(outward > 0, end_j, start_n)
    succ[src] = dst
    # degenerated coedges: their own chord, against the face
    dg = np.flatnonzero(co.degenerated)
    if dg.size:
        sgn = fsign[dg]
        ls, le = 2 * dg + (~co.forward[dg]).astype(int), 2 * dg + co.forward[dg].astype(int)
        succ[np.where(sgn > 0, le, ls)] = np.where(sgn > 0, ls, le)
    # ribbon ends: σ = τ_A = +1: α(1) → β(1) and β(0) → α(0); σ = −1 the other way
    pos = co.tau[a] > 0
    succ[np.where(pos, 2 * a + 1, 2 * b + 1)] = np.where(pos, 2 * b + 1, 2 * a + 1)
    succ[np.where(pos, 2 * b, 2 * a)] = np.where(pos, 2 * a, 2 * b)
    # the points of every node
    lam = np.tile([0.0, 1.0], k)
    pts, _ = _coedge_points(plan, co, np.arange(k).repeat(2), lam)
    linked = succ >= 0
    if linked.all():  # faces that meet to round-off at every corner and ribbon end leave no hole to fill
        scale = float(np.abs(pts).max(initial=0.0)) + float(np.linalg.norm(np.ptp(pts, axis=0)))
        if np.linalg.norm(pts[succ] - pts, axis=1).max(initial=0.0) <= 8 * EPS * scale:
            return np.zeros((0, 3)), np.zeros(1, int), 0
    # cycles (a walk over the topology's nodes, not over quadrature points)
    seen = np.zeros(2 * k, bool)
    cycles, broken = [], 0
    for n0 in range(2 * k):
        if seen[n0]:
            continue
        cyc, n = [], n0
        while n >= 0 and not seen[n]:
            seen[n] = True
            cyc.append(n)
            n = succ[n]
        if n == n0 and len(cyc) >= 3:
            cycles.append(cyc)
        elif n != n0:
            broken += 1
    if not cycles:
        return np.zeros((0, 3)), np.zeros(1, int), broken
    flat = np.concatenate(cycles)
    offsets = np.concatenate([[0], np.cumsum([len(c) for c in cycles])])
    return pts[flat], offsets, broken


def _patch_points(points: np.ndarray, offsets: np.ndarray, n: int):
    """Fan triangles (centroid, p_i, p_{i+1}) of every cycle, with a collapsed Gauss rule of
    n × n points: x, normal (3, m), w (m,), and per triangle its area, diameter and centroid."""
    cyc = np.repeat(np.arange(offsets.size - 1), np.diff(offsets))
    cnt = np.bincount(cyc, minlength=offsets.size - 1)
    centre = np.zeros((offsets.size - 1, 3))
    np.add.at(centre, cyc, points)
    centre /= cnt[:, None]
    idx = np.arange(points.shape[0])
    nxt = np.where(idx + 1 == offsets[cyc + 1], offsets[cyc], idx + 1)
    c, p, q = centre[cyc], points, points[nxt]
    e1, e2 = p - c, q - c
    normal = np.cross(e1, e2)  # twice the area, oriented
    live = np.linalg.norm(normal, axis=1) > 0  # triangles of coincident points contribute nothing
    c, p, q, e1, e2 = c[live], p[live], q[live], e1[live], e2[live]
    normal_all, normal = normal, normal[live]
    g, gw = gauss_legendre(n)
    xi, eta = np.meshgrid(g, g, indexing="ij")
    wa, wb = np.meshgrid(gw, gw, indexing="ij")
    ca, cb = (xi * (1 - eta)).ravel(), (xi * eta).ravel()
    ww = (wa * wb * xi).ravel()  # Jacobian of the collapse, times the reference triangle's 2·area = 1
    x = c[:, None, :] + ca[None, :, None] * e1[:, None, :] + cb[None, :, None] * e2[:, None, :]
    nrm = np.broadcast_to(normal[:, None, :], x.shape)
    w = np.broadcast_to(ww[None, :], x.shape[:2])
    area = 0.5 * np.linalg.norm(normal, axis=1)
    # how far each hole's points leave its mean plane: a flat hole has one spanning fan, a bent
    # one is uncertain by its area times that
    vec = np.zeros((offsets.size - 1, 3))
    np.add.at(vec, cyc, normal_all)
    unit = vec / np.maximum(np.linalg.norm(vec, axis=1), 1e-300)[:, None]
    off = np.abs(np.einsum("ij,ij->i", points - centre[cyc], unit[cyc]))
    bend = np.zeros(offsets.size - 1)
    np.maximum.at(bend, cyc, off)
    return x.reshape(-1, 3).T, nrm.reshape(-1, 3).T, w.ravel(), (area, 2 * bend[cyc[live]], (c + p + q) / 3)


def _round_off_ribbons(rib, l0, l1, lo, per: int):
    """Split off the ribbons whose width at every node of the first rule is round-off of the
    coordinates (8 ulps): the faces meet there to round-off, so the first rule's points are
    kept as they are (their value and |value| enter the result and its round-off bound) and
    the ribbon is not integrated further. Returns the rest's intervals and points, and the
    round-off ribbons' points (x, n, w)."""
    x, nrm, w, piece, (delta, shp, mid, wl) = lo
    n_along = per // ACROSS[0]
    node_rib = rib.repeat(n_along)
    scale = np.abs(mid).max(axis=1) + np.linalg.norm(np.ptp(mid, axis=0))
    live = np.zeros(rib.max() + 1, bool)
    live[node_rib[delta > 8 * EPS * scale]] = True
    keep_iv = live[rib]
    keep_pt = keep_iv.repeat(per)
    keep_nd = keep_iv.repeat(n_along)
    rest = (x[:, keep_pt], nrm[:, keep_pt], w[keep_pt], piece[keep_pt],
            (delta[keep_nd], shp[keep_nd], mid[keep_nd], wl[keep_nd]))
    return rib[keep_iv], l0[keep_iv], l1[keep_iv], rest, (x[:, ~keep_pt], nrm[:, ~keep_pt], w[~keep_pt])


def closure_surface(solid, plan: SolidPlan, *, refine: int = 0, closest: bool = False,
                    tol: np.ndarray | None = None) -> ClosureSurface | None:
    """The closing pieces of ``solid`` (None when its faces carry no coedges: our own exact
    builders, whose faces meet exactly). ``closest``: rule the ribbons at closest points
    instead of equal edge parameter (the other admissible closure, to measure the first's
    shape dependence); ``refine``: every ribbon interval bisected that many times more;
    ``tol`` (14,): the absolute tolerance of each moment row (the solid's rtol times its row
    scales, as its faces' blocks are judged; default from its box), to which the two ribbon
    rules must agree on every interval."""
    co = _coedges(solid)
    if co is None:
        return None
    index = patch_index(plan)
    a, b, open_edges, bad_edges = _pairs(co)
    from .moments import moment_terms

    xs, ns, ws, rs = [], [], [], []
    shape_pts, shape_w = [np.zeros((0, 3))], [np.zeros(0)]
    widest, n_ribbons = 0.0, int(a.size)
    defects: tuple = ()
    if tol is None:  # no solid scale given: the box's, with the solid's rtol
        dims = np.array([2, 3, 4, 4, 4, 5, 5, 5, 5, 5, 5, 2, 2, 2])
        tol = 1e-15 * solid.size**dims
    tol = np.asarray(tol, dtype=float)
    all_a, all_b = a, b
    if a.size and not refine and not closest:  # edges whose two faces meet to round-off need no ribbon
        live = ~_meeting(index, co, a, b)
        a, b = a[live], b[live]
    if a.size:
        rib, l0, l1 = _ribbon_intervals(co, a, b)
        for _ in range(refine):
            mid = 0.5 * (l0 + l1)
            rib, l0, l1 = np.concatenate([rib, rib]), np.concatenate([l0, mid]), np.concatenate([mid, l1])
        done = []
        origin = np.zeros(3)
        prev = None
        depth = np.zeros(0, int)  # bisections of each interval so far (set once the round-off ribbons are out)
        for level in range(MAX_LEVELS + 1):  # bisect only the intervals whose two rules disagree
            lo = _ribbon_points(index, co, a, b, rib, l0, l1, RIBBON_RULE[0], ACROSS[0], closest)
            if level == 0:
                # ribbons whose faces meet to round-off at every node (most edges of most files:
                # the same analytic curve on both faces) are not integrated further
                rib, l0, l1, lo, tight = _round_off_ribbons(rib, l0, l1, lo, RIBBON_RULE[0] * ACROSS[0])
                depth = np.zeros(rib.size, int)
                xs.append(tight[0])
                ns.append(tight[1])
                ws.append(tight[2])
                rs.append(np.full(tight[2].size, 2))
                if not rib.size:
                    break
            hi = _ribbon_points(index, co, a, b, rib, l0, l1, RIBBON_RULE[1], ACROSS[1], closest)
            if level == 0:
                origin = 0.5 * (hi[0].min(axis=1) + hi[0].max(axis=1))
            m = rib.size
            iv_lo = np.repeat(np.arange(m), RIBBON_RULE[0] * ACROSS[0])
            iv_hi = np.repeat(np.arange(m), RIBBON_RULE[1] * ACROSS[1])
            v_lo = moment_terms(lo[0] - origin[:, None], lo[1]) * lo[2]
            v_hi = moment_terms(hi[0] - origin[:, None], hi[1]) * hi[2]
            # the points of each interval are contiguous: per-interval sums by reshaping
            s_lo = v_lo.reshape(-1, m, RIBBON_RULE[0] * ACROSS[0]).sum(axis=2)
            s_hi = v_hi.reshape(-1, m, RIBBON_RULE[1] * ACROSS[1]).sum(axis=2)
            a_hi = np.abs(v_hi).reshape(-1, m, RIBBON_RULE[1] * ACROSS[1]).sum(axis=2)
            # every interval to the solid's tolerance, as its faces' blocks are (round-off, 64
            # ulps of the interval's |contributions|, is not held against it)
            # The ribbons' own area (row 0, the integral of |n|) is not held to it: it is reported
            # beside the faces' area, never added to it, and |n| has a kink wherever the two
            # faces' boundaries cross in 3D (the gap passes through zero, as it does along most
            # edges whose faces are within tolerance), where Gauss converges only as h².
            err = np.abs(s_hi - s_lo)[1:]
            excess = (err / np.maximum(tol[1:, None], 64 * EPS * a_hi[1:] + 1e-300)).max(axis=0)
            bad = (excess > 1.0) & (depth < MAX_LEVELS)
            if prev is not None:  # bisections that no longer halve the difference have stalled
                bad &= (depth < 3) | (excess < 0.5 * prev)
            good = ~bad
            keep_lo, keep_hi = good[iv_lo], good[iv_hi]
            done.append((lo, hi, keep_lo, keep_hi, good, rib))
            if not bad.any():
                break
            # between breaks the integrand is analytic and the two rules' difference falls as
            # h^6 (or faster): an interval e times over the tolerance is cut at once into the
            # 2^j parts that should bring it under (j ≤ JUMP a pass), then checked again
            e = excess[bad]
            j = np.clip(np.ceil(np.log2(e) / 6), 1, np.minimum(JUMP, MAX_LEVELS - depth[bad])).astype(int)
            parts = 1 << j
            owner = np.repeat(np.arange(e.size), parts)
            k = np.arange(owner.size) - np.repeat(np.cumsum(parts) - parts, parts)
            a0, a1, n = l0[bad][owner], l1[bad][owner], parts[owner]
            l0 = a0 + (a1 - a0) * (k / n)
            l1 = np.where(k + 1 == n, a1, a0 + (a1 - a0) * ((k + 1) / n))
            rib, depth, prev = rib[bad][owner], depth[bad][owner] + j[owner], e[owner]
        widths, areas = np.zeros(a.size), np.zeros(a.size)
        for lo, hi, keep_lo, keep_hi, good, owner in done:
            for rule, (pts, keep) in enumerate(((lo, keep_lo), (hi, keep_hi))):
                xs.append(pts[0][:, keep])
                ns.append(pts[1][:, keep])
                ws.append(pts[2][keep])
                rs.append(np.full(int(keep.sum()), rule))
            delta, shp, mid, wl = hi[4]
            keep = np.repeat(good, RIBBON_RULE[1])
            widest = max(widest, float(delta.max(initial=0.0)))
            shape_pts.append(mid[keep])
            shape_w.append(shp[keep])
            np.maximum.at(widths, np.repeat(owner, RIBBON_RULE[1])[keep], delta[keep])
            np.add.at(areas, hi[3][keep_hi], np.linalg.norm(hi[1][:, keep_hi], axis=0) * hi[2][keep_hi])
        defects = _defects(index, co, a, b, widths, areas, solid.size)
    points, offsets, open_holes = _holes(index, co, all_a, all_b)
    n_patches = offsets.size - 1
    if n_patches:
        x, nrm, w, (area, bend, centre) = _patch_points(points, offsets, PATCH_RULE)
        xs.append(x)
        ns.append(nrm)
        ws.append(w)
        rs.append(np.full(w.size, 2))
        shape_pts.append(centre)
        shape_w.append(area * bend)
    if not xs:
        x, n, w, r = np.zeros((3, 0)), np.zeros((3, 0)), np.zeros(0), np.zeros(0, int)
    else:
        x, n, w, r = np.concatenate(xs, axis=1), np.concatenate(ns, axis=1), np.concatenate(ws), np.concatenate(rs)
    area = float((np.linalg.norm(n[:, r >= 1], axis=0) * w[r >= 1]).sum()) if w.size else 0.0
    closed = open_edges == 0 and bad_edges == 0 and open_holes == 0
    return ClosureSurface(x, n, w, r, np.concatenate(shape_pts).T, np.concatenate(shape_w), area, widest, closed,
                          open_edges, bad_edges, open_holes, n_ribbons, int(n_patches), defects)


MEETING_NODES = 9  # points along an edge at which its two images are compared before any ribbon is built


def _meeting(plan, co: _CoEdges, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(ribbons,) bool: the two faces' images of the edge coincide to round-off of the
    coordinates (8 ulps) at MEETING_NODES equally spaced edge parameters (most edges of most
    files: one analytic curve on both faces): such an edge is closed as it is."""
    lam = np.tile(np.linspace(0.0, 1.0, MEETING_NODES), a.size)
    alpha = _coedge_points(plan, co, np.repeat(a, MEETING_NODES), lam)[0]
    beta = _coedge_points(plan, co, np.repeat(b, MEETING_NODES), lam)[0]
    mid = 0.5 * (alpha + beta)
    scale = float(np.abs(mid).max(initial=0.0)) + float(np.linalg.norm(np.ptp(mid, axis=0)))
    width = np.linalg.norm(beta - alpha, axis=1).reshape(a.size, MEETING_NODES).max(axis=1)
    return width <= 8 * EPS * scale


DEFECT_NODES = 17  # points along a ribbon at which its two images' true distance is measured


def _defects(plan, co: _CoEdges, a: np.ndarray, b: np.ndarray, widths: np.ndarray, areas: np.ndarray, size: float):
    """The ribbons whose two faces' images are farther apart than twice what the file allows
    either to stray by (a valid B-rep keeps each image within its edge's and vertices' tolerance,
    so two within twice that): (face A, face B, gap, allowed, area) of each, widest first. The
    gap is the distance from A's image to B's (closest points, at DEFECT_NODES points): a
    ribbon's width at equal edge parameter is larger where the p-curves are not parametrised
    alike, which slides along the edge without opening it."""
    allowed = 2 * np.maximum(co.tolerance[a], co.tolerance[b])
    slack = allowed * (1 + 1e-9) + 64 * EPS * size
    cand = np.flatnonzero(widths > slack)
    if not cand.size:
        return ()
    lam = np.tile(np.linspace(0.0, 1.0, DEFECT_NODES), cand.size)
    ka, kb = np.repeat(a[cand], DEFECT_NODES), np.repeat(b[cand], DEFECT_NODES)
    alpha = _coedge_points(plan, co, ka, lam)[0]
    beta = _coedge_points(plan, co, kb, _project(plan, co, kb, lam, alpha))[0]
    gap = np.linalg.norm(beta - alpha, axis=1).reshape(cand.size, DEFECT_NODES).max(axis=1)
    bad = cand[gap > slack[cand]]
    gap = gap[gap > slack[cand]]
    order = np.argsort(-gap)
    return tuple((int(co.face[a[k]]), int(co.face[b[k]]), float(g), float(allowed[k]), float(areas[k]))
                 for k, g in zip(bad[order], gap[order]))
