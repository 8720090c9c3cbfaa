"""Quadrature over one face, for any vectorised integrand ``terms(x, normal) -> (rows, n)``.

* Untrimmed faces: a tensor Gauss-Legendre rule on every knot span (paper eq. 36-37).
* Trimmed faces: the 2D Radial Integration Method in the (u, v) domain (paper eq. 48-52).
  For a region D with boundary q(τ) and any point o,

      ∫_D g du dv = ∮ ((q - o) × q'(τ)) [∫₀¹ g(o + t (q - o)) t dt] dτ,

  which is Green's theorem for the field (q - o) ∫₀¹ g(o + t(q - o)) t dt. The outer integral
  runs over the trimming curves, span by span; each radial line is split where it crosses a
  knot line of the surface, so the integrand is smooth (polynomial for a non-rational surface)
  on every piece. o is the centre of the trimming loops' box, clipped to the surface's domain,
  so every radial segment stays inside the (convex) parameter rectangle.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import ceil
from typing import Callable

import numpy as np

from ..nurbs import NurbsCurve
from ..nurbs.surface import affine_map
from ..nurbs.bezier import (
    bernstein_derivative, bernstein_eval, bernstein_roots, bezier_patches, bezier_segments, bezier_segments_stacked,
    evaluate_patches,
    split_intervals,
)
from ..solids import TrimmedFace
from .rules import gauss_legendre

Terms = Callable[[np.ndarray, np.ndarray], np.ndarray]

# Gauss points per span for a rational (or curved, non-polynomial) direction. Measured: the
# second moments of 90° rational arcs reach round-off at 14-16 points per span.
RATIONAL_ORDER = 16
MAX_DEFAULT_ORDER = 24
CHUNK_POINTS = 1 << 18  # surface evaluations per batch (memory bound: ~100 MB)
MAX_FACE_POINTS = 6_000_000  # evaluations one trimmed face may use (time bound: a few seconds)  # beyond this, high-degree faces are left to the a-posteriori check
MOMENT_DEGREE = 2  # highest monomial degree among the moments (second moments)


@dataclass(frozen=True, slots=True)
class FaceRule:
    """Quadrature orders for one face: ``(a, b)`` are (u, v) points per span for an untrimmed
    face, (boundary, radial) points per span for a trimmed one; ``pieces`` splits every span."""

    a: int
    b: int
    pieces: int = 1
    exact: tuple[bool, bool] = (False, False)  # the rule is exact in that direction

    def raised(self) -> "FaceRule":
        """A higher rule for the a-posteriori estimate (4 or a quarter more points: enough for
        the difference to bound the higher rule's error once convergence is geometric); a
        direction where the rule is already exact keeps its points."""
        a = self.a if self.exact[0] else self.a + max(4, self.a // 4)
        b = self.b if self.exact[1] else self.b + max(4, self.b // 4)
        return FaceRule(a, b, self.pieces, self.exact)

    @property
    def is_exact(self) -> bool:
        return all(self.exact)

    def refined(self) -> "FaceRule":
        return FaceRule(self.a, self.b, self.pieces * 2, self.exact)

    def inexact(self) -> "FaceRule":
        """The same orders with no exactness claim (for integrands that are not polynomial)."""
        return FaceRule(self.a, self.b, self.pieces)


def _poly_order(total_degree: int) -> int:
    """Gauss points that integrate a polynomial of this degree exactly."""
    return max(1, ceil((total_degree + 1) / 2))


def default_rule(face: TrimmedFace, rational_order: int = RATIONAL_ORDER, moment_degree: int = MOMENT_DEGREE) -> FaceRule:
    """Orders from the integrand's polynomial degree, raised where it is rational.

    For a moment of degree k the integrand x^k (x · (S_u × S_v)) has degree (k+3)p − 1 in a
    polynomial direction of degree p; a rational direction (or a curved one, for the area
    element) gets at least ``rational_order`` points. Orders are capped at
    ``MAX_DEFAULT_ORDER`` (high-degree CAD surfaces): the a-posteriori check then decides.
    """
    s = face.surface
    k3 = moment_degree + 3
    cap = max(MAX_DEFAULT_ORDER, rational_order)
    if not face.is_trimmed:
        # straight and translational directions are exact: the moments are polynomial and the
        # area element is constant along them
        return untrimmed_rules((s.degree_u, s.degree_v), s.ctrl[None], s.weights[None], rational_order, moment_degree)[0]
    affine = affine_map(s) is not None
    pq = 1 if affine else s.degree_u + s.degree_v  # a plane patch is of total degree 1
    n_rad = _poly_order(k3 * pq - 2 + 1)
    if s.is_rational or pq > 2:
        n_rad = max(n_rad, rational_order)
    p_c = max(c.degree for loop in face.loops for c in loop)
    rational_trim = any(c.is_rational for loop in face.loops for c in loop)
    n_bnd = _poly_order(p_c * k3 * pq - 1)
    if rational_trim or s.is_rational:
        n_bnd = max(n_bnd, rational_order)
    exact = (affine and not rational_trim and n_bnd <= cap, affine)
    return FaceRule(min(n_bnd, cap), min(n_rad, cap), exact=exact)


def untrimmed_rules(degrees: tuple[int, int], ctrl: np.ndarray, weights: np.ndarray,
                    rational_order: int = RATIONAL_ORDER, moment_degree: int = MOMENT_DEGREE) -> list[FaceRule]:
    """:func:`default_rule` for k untrimmed surfaces of equal degrees and net shape at once:
    ctrl (k, nu, nv, 3), weights (k, nu, nv)."""
    k3 = moment_degree + 3
    cap = max(MAX_DEFAULT_ORDER, rational_order)
    tol = 1e-14 * weights.max(axis=(1, 2))
    size = np.abs(ctrl).max(axis=(1, 2, 3))
    size = np.where(size > 0, size, 1.0)
    orders, exact = [], []
    for d, p in enumerate(degrees):
        rational = np.ptp(weights, axis=1 + d).max(axis=1) > tol
        n = _poly_order(k3 * p - 1)
        n_d = np.where(rational | (p >= 2), max(n, rational_order), n)
        orders.append(np.minimum(n_d, cap))
        if p == 1:
            c = ctrl if d == 1 else ctrl.transpose(0, 2, 1, 3)
            diff = c[:, :, 1:] - c[:, :, :-1]
            trans = np.abs(diff - diff[:, :1]).max(axis=(1, 2, 3)) <= 1e-14 * size
            exact.append(~rational & trans)
        else:
            exact.append(np.zeros(len(ctrl), bool))
    return [FaceRule(int(a), int(b), exact=(bool(ea), bool(eb)))
            for a, b, ea, eb in zip(orders[0], orders[1], exact[0], exact[1])]


def fixed_rule(n: int) -> FaceRule:
    """The paper's setting: the same number of points per span everywhere."""
    return FaceRule(n, n)


def face_sums(face: TrimmedFace, origin: np.ndarray, terms: Terms, rule: FaceRule,
              plan: "TrimPlan | None" = None) -> tuple[np.ndarray, np.ndarray]:
    """Integrate ``terms`` over one face (``plan``: its prepared boundary, for trimmed faces).

    Returns the integral (rows,) and the sum of absolute contributions (rows,), which bounds the
    round-off.
    """
    if face.is_trimmed:
        return _trimmed_sums(face, origin, terms, rule, plan or trim_plan(face))
    from .patches import patch_sums, refine, untrimmed_stacks  # the one untrimmed-face path

    (stack,) = untrimmed_stacks((face,), [0], lambda degrees, ctrl, w: [rule] * len(ctrl)).values()
    for _ in range(max(rule.pieces, 1).bit_length() - 1):  # pieces = 2^k: k halvings of every patch
        stack = refine(stack, np.ones(stack.owner.size, bool))
    total, total_abs = patch_sums(stack, rule.a, rule.b, origin, terms)
    return total.sum(axis=1), total_abs.sum(axis=1)


def piece_crossings(pw: np.ndarray, knots_u: np.ndarray, knots_v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Where rational Bezier pieces pw (m, p+1, 3) of 2D curves cross the lines u = κ and v = κ:
    (piece index, local parameter) of every crossing, exact (roots of ``u·w − κ w`` in
    Bernstein form), for all pieces and lines at once. Tangential touches need no split."""
    rows_out, t_out = [np.zeros(0, int)], [np.zeros(0)]
    for axis, levels in ((0, knots_u), (1, knots_v)):
        if levels.size == 0:
            continue
        coord = pw[..., axis] / pw[..., 2]
        lo, hi = coord.min(axis=1), coord.max(axis=1)
        i, k = np.nonzero((lo[:, None] < levels[None, :]) & (levels[None, :] < hi[:, None]))
        if i.size == 0:
            continue
        polys = pw[i, :, axis] - levels[k, None] * pw[i, :, 2]
        rows, t = bernstein_roots(polys)
        rows_out.append(i[rows])
        t_out.append(t)
    return np.concatenate(rows_out), np.concatenate(t_out)


def knot_crossings(curve: NurbsCurve, knots_u: np.ndarray, knots_v: np.ndarray) -> np.ndarray:
    """Curve parameters where a 2D trimming curve crosses the given knot lines (sorted)."""
    pw, breaks = bezier_segments(curve)
    rows, t = piece_crossings(pw, np.asarray(knots_u, float), np.asarray(knots_v, float))
    return np.unique(breaks[rows] + t * np.diff(breaks)[rows])


@dataclass(frozen=True, slots=True)
class TrimPlan:
    """A trimmed face's boundary prepared once for every rule: per curve degree, rational
    Bezier pieces (m, p+1, 3) and the sub-intervals [t0, t1] of them (split where the curve
    crosses a knot line of the surface) with their owning piece; and the RIM origin in (u, v)."""

    groups: tuple[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray], ...]
    origin: np.ndarray
    orders: tuple[int | None, ...]  # per group: an exact boundary order (polynomial pieces on a plane), else None
    patches: tuple[np.ndarray, np.ndarray, np.ndarray]  # the surface's Bezier patches, breaks
    affine: tuple[np.ndarray, np.ndarray] | None  # (o, A): S = o + A (u, v) for a plane patch

    def surface_derivatives(self, u: np.ndarray, v: np.ndarray):
        """Points and first derivatives on the Bezier patches (each point on its own patch);
        a plane patch is o + A (u, v) with constant derivatives."""
        if self.affine is not None:
            o, a = self.affine
            pts = o + u[:, None] * a[:, 0] + v[:, None] * a[:, 1]
            return pts, np.broadcast_to(a[:, 0], pts.shape), np.broadcast_to(a[:, 1], pts.shape)
        return evaluate_patches(*self.patches, u, v)


def trim_plan(face: TrimmedFace, polynomial: bool = False, moment_degree: int = MOMENT_DEGREE) -> TrimPlan:
    """``polynomial``: the integrand is the moments' (or the area's), so on a plane a polynomial
    trimming piece of degree p is integrated exactly by ``(p (k+3)) / 2`` points, whatever the
    face's rule; only the rational pieces take the face's (checked) boundary rule."""
    ku, kv = face.trim_knots()
    same: dict[tuple, list] = {}
    for loop in face.loops:
        for c in loop:  # bookkeeping over trimming curves; extraction below, by group
            same.setdefault((c.degree, c.ctrl.shape[0], c.knots.tobytes()), []).append(c)
    by_degree: dict[int, list[np.ndarray]] = {}
    for (p, _, _), curves in same.items():
        w = np.stack([c.weights for c in curves])[..., None]
        hom = np.concatenate([np.stack([c.ctrl for c in curves]) * w, w], axis=2)
        pw, _ = bezier_segments_stacked(p, curves[0].knots, hom)
        by_degree.setdefault(p, []).append(pw.reshape(-1, p + 1, 3))
    groups, orders = [], []
    s = face.surface
    plane = affine_map(s)
    for p in sorted(by_degree):
        pw = np.concatenate(by_degree[p])
        rows, t = piece_crossings(pw, ku, kv)
        groups.append((pw, *split_intervals(pw.shape[0], rows, t)))
        w = pw[..., 2]
        rational = bool(np.any(np.ptp(w, axis=1) > 1e-14 * w.max(axis=1)))
        orders.append(_poly_order(p * (moment_degree + 3) - 1) if polynomial and plane is not None and not rational else None)
    affine = plane if face.param_map == (None, None) else None
    return TrimPlan(tuple(groups), uv_origin(face), tuple(orders), bezier_patches(s), affine)


def boundary_points(plan: TrimPlan, n: int, pieces: int = 1, select: str = "all"):
    """Gauss points on the trimming boundary: points (m, 2), tangents (m, 2), weights (m,).
    ``select``: "all", or only the groups integrated at their own exact order ("exact") or at
    the rule's ``n`` ("checked")."""
    q, dq, wt = [np.zeros((0, 2))], [np.zeros((0, 2))], [np.zeros(0)]
    for (pw, owner, t0, t1), exact in zip(plan.groups, plan.orders):
        if (select == "exact" and not exact) or (select == "checked" and exact):
            continue
        x, w = gauss_legendre(exact or n)
        if pieces > 1:
            f = np.arange(pieces) / pieces
            h = (t1 - t0)[:, None] / pieces
            t0, t1 = (t0[:, None] + (t1 - t0)[:, None] * f).ravel(), (t0[:, None] + (t1 - t0)[:, None] * f + h).ravel()
            owner = np.repeat(owner, pieces)
        tt = t0[:, None] + (t1 - t0)[:, None] * x
        hv = bernstein_eval(pw[owner], tt)
        dh = bernstein_eval(bernstein_derivative(pw)[owner], tt)
        pt = hv[..., :2] / hv[..., 2:]
        q.append(pt.reshape(-1, 2))
        dq.append(((dh[..., :2] - pt * dh[..., 2:]) / hv[..., 2:]).reshape(-1, 2))
        wt.append(((t1 - t0)[:, None] * w).ravel())
    return np.concatenate(q), np.concatenate(dq), np.concatenate(wt)


def is_plain_plane(face: TrimmedFace, plan: TrimPlan) -> bool:
    """A trimmed plane patch with no interior knot lines: its radial lines are single pieces,
    so many such faces can be integrated in one pass (:func:`plane_sums`)."""
    ku, kv = face.trim_knots()
    return plan.affine is not None and ku.size == 0 and kv.size == 0


def plane_sums(faces, plans, rule: FaceRule, origin, terms):
    """lo, hi and |hi| sums (k, rows) of k plain plane faces sharing ``rule`` (one piece each),
    all in one evaluation pass per chunk: every face's boundary points for both rules are
    stacked, the radial Gauss points mapped through each face's affine map, and ``terms``
    called once; sums go back to (face, rule) by contiguous blocks."""
    # blocks per face: 0 = pieces at their own exact order (the same in both rules), 1 = the
    # checked pieces at the raised rule, 2 = at the rule itself (when it is not exact)
    parts = [("exact", None), ("checked", rule.raised().a)] + ([] if rule.is_exact else [("checked", rule.a)])
    x, wr = gauss_legendre(rule.b)
    blocks, total = [], 0
    results: list = [None] * len(faces)

    def flush():
        nonlocal blocks, total
        if not blocks:
            return
        q = np.concatenate([b[1] for b in blocks])
        dq = np.concatenate([b[2] for b in blocks])
        w = np.concatenate([b[3] for b in blocks])
        o_uv = np.concatenate([np.broadcast_to(b[4], (len(b[3]), 2)) for b in blocks])
        o3 = np.concatenate([np.broadcast_to(b[5], (len(b[3]), 3)) for b in blocks])
        au = np.concatenate([np.broadcast_to(b[6], (len(b[3]), 3)) for b in blocks])
        av = np.concatenate([np.broadcast_to(b[7], (len(b[3]), 3)) for b in blocks])
        nrm = np.concatenate([np.broadcast_to(b[8], (len(b[3]), 3)) for b in blocks])
        p = q - o_uv
        jac = p[:, 0] * dq[:, 1] - p[:, 1] * dq[:, 0]
        uv = o_uv[:, None, :] + x[None, :, None] * p[:, None, :]  # (m, b, 2)
        pts = o3[:, None, :] + uv[..., :1] * au[:, None, :] + uv[..., 1:] * av[:, None, :]
        normal = np.broadcast_to(nrm[:, None, :], pts.shape)
        vals = terms((pts - origin).reshape(-1, 3), normal.reshape(-1, 3))
        contrib = (vals.reshape(vals.shape[0], -1, x.size) * ((w * jac)[:, None] * x * wr)).sum(axis=2)
        starts = np.cumsum([0] + [len(b[3]) for b in blocks[:-1]])
        sums = np.add.reduceat(contrib, starts, axis=1)
        abss = np.add.reduceat(np.abs(contrib), starts, axis=1)
        for k, b in enumerate(blocks):
            fi, ri = b[0]
            results[fi][ri] = (sums[:, k], abss[:, k])
        blocks, total = [], 0

    for fi, (face, plan) in enumerate(zip(faces, plans)):  # over faces: gathering their boundary points
        o3, a = plan.affine
        nrm = face.sign * np.cross(a[:, 0], a[:, 1])
        results[fi] = [None] * len(parts)
        for ri, (select, n) in enumerate(parts):
            q, dq, w = boundary_points(plan, n or 1, select=select)
            if len(w):  # an empty block (no such pieces) adds nothing
                blocks.append(((fi, ri), q, dq, w, plan.origin, o3, a[:, 0], a[:, 1], nrm))
                total += len(w) * x.size
        if total > CHUNK_POINTS:
            flush()
    flush()
    rows = next(b for r in results for b in r if b is not None)[0].size
    zero = (np.zeros(rows), np.zeros(rows))
    res = [[b or zero for b in r] for r in results]
    hi = np.array([r[0][0] + r[1][0] for r in res])
    lo = np.array([r[0][0] + r[-1][0] for r in res])
    ab = np.array([r[0][1] + r[1][1] for r in res])
    return lo, hi, ab


def radial_breaks(o: np.ndarray, p: np.ndarray, knots_u: np.ndarray, knots_v: np.ndarray) -> np.ndarray:
    """Parameters t in [0, 1] where the segments ``o + t p`` cross the given knot lines.

    p : (m, 2) → (m, 2 + len(knots_u) + len(knots_v)) sorted, padded with 1.0 (zero-length
    pieces, weight zero).
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        tu = (knots_u[None, :] - o[0]) / p[:, :1]
        tv = (knots_v[None, :] - o[1]) / p[:, 1:]
    t = np.concatenate([np.zeros((len(p), 1)), np.ones((len(p), 1)), tu, tv], axis=1)
    t = np.where(np.isfinite(t) & (t > 0) & (t < 1), t, 1.0)
    t[:, 0] = 0.0
    return np.sort(t, axis=1)


def uv_origin(face: TrimmedFace) -> np.ndarray:
    """Centre of the trimming loops' control box, clipped into the surface's domain."""
    pts = np.concatenate([c.ctrl for loop in face.loops for c in loop])
    o = 0.5 * (pts.min(0) + pts.max(0))
    (u0, u1), (v0, v1) = face.trim_domain()
    return np.clip(o, [u0, v0], [u1, v1])


def _trimmed_sums(face: TrimmedFace, origin, terms: Terms, rule: FaceRule, plan: TrimPlan):
    ku, kv = face.trim_knots()
    q, dq, wq = boundary_points(plan, rule.a, rule.pieces)
    o = plan.origin
    p = q - o
    jac = p[:, 0] * dq[:, 1] - p[:, 1] * dq[:, 0]
    br = radial_breaks(o, p, ku, kv)
    if rule.pieces > 1:
        br = np.sort(np.concatenate([br, (br[:, :-1, None] + np.diff(br, axis=1)[..., None] * (np.arange(1, rule.pieces) / rule.pieces)).reshape(len(br), -1)], axis=1), axis=1)
    h_all = np.diff(br, axis=1)
    n_pieces = int(np.count_nonzero(h_all > 0))
    if n_pieces * rule.b > MAX_FACE_POINTS and rule.a > 4:
        # Dense trims on a many-knot surface: a lighter rule (the a-posteriori estimate shows
        # what it costs in accuracy) instead of an unbounded one.
        f = (MAX_FACE_POINTS / (n_pieces * rule.b)) ** 0.5
        return _trimmed_sums(face, origin, terms, FaceRule(max(4, int(rule.a * f)), max(4, int(rule.b * f)), rule.pieces), plan)
    x, w = gauss_legendre(rule.b)
    keep = h_all > 0  # only the pieces a radial line really has (the padding has length 0)
    line = np.nonzero(keep)[0]
    t0_all, h_all = br[:, :-1][keep], h_all[keep]
    total, total_abs = 0.0, 0.0
    step = max(1, CHUNK_POINTS // rule.b)
    for k in range(0, line.size, step):  # chunks of radial pieces bound the memory, not a point loop
        sl = slice(k, k + step)
        t = t0_all[sl, None] + h_all[sl, None] * x  # (pieces, n_rad)
        wt = h_all[sl, None] * w
        uv = o + t[..., None] * p[line[sl]][:, None, :]
        pts, normal = face.evaluate(uv[..., 0].ravel(), uv[..., 1].ravel(), plan.surface_derivatives)
        vals = terms(pts - origin, normal)  # (rows, pieces·n_rad)
        contrib = vals * ((wq * jac)[line[sl]][:, None] * t * wt).ravel()
        total = total + contrib.sum(axis=1)
        total_abs = total_abs + np.abs(contrib).sum(axis=1)
    return total, total_abs
