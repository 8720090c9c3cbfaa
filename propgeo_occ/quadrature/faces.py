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

from ..nurbs import NurbsCurve, NurbsSurface, curve_derivatives, surface_grid_derivatives
from ..solids import TrimmedFace
from .rules import gauss_legendre, span_grid, subdivide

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

    def raised(self) -> "FaceRule":
        """A higher rule for the a-posteriori estimate (4 or a quarter more points: enough for
        the difference to bound the higher rule's error once convergence is geometric)."""
        return FaceRule(self.a + max(4, self.a // 4), self.b + max(4, self.b // 4), self.pieces)

    def refined(self) -> "FaceRule":
        return FaceRule(self.a, self.b, self.pieces * 2)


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
    if not face.is_trimmed:
        out = []
        for d, p in ((0, s.degree_u), (1, s.degree_v)):
            n = _poly_order(k3 * p - 1)
            if s.rational_in(d) or p >= 2:
                n = max(n, rational_order)
            out.append(min(n, max(MAX_DEFAULT_ORDER, rational_order)))
        return FaceRule(out[0], out[1])
    pq = s.degree_u + s.degree_v
    n_rad = _poly_order(k3 * pq - 2 + 1)
    if s.is_rational or pq > 2:
        n_rad = max(n_rad, rational_order)
    p_c = max(c.degree for loop in face.loops for c in loop)
    rational_trim = any(c.is_rational for loop in face.loops for c in loop)
    n_bnd = _poly_order(p_c * k3 * pq - 1)
    if rational_trim or s.is_rational:
        n_bnd = max(n_bnd, rational_order)
    cap = max(MAX_DEFAULT_ORDER, rational_order)
    return FaceRule(min(n_bnd, cap), min(n_rad, cap))


def fixed_rule(n: int) -> FaceRule:
    """The paper's setting: the same number of points per span everywhere."""
    return FaceRule(n, n)


def face_sums(face: TrimmedFace, origin: np.ndarray, terms: Terms, rule: FaceRule) -> tuple[np.ndarray, np.ndarray]:
    """Integrate ``terms`` over one face.

    Returns the integral (rows,) and the sum of absolute contributions (rows,), which bounds the
    round-off.
    """
    if face.is_trimmed:
        return _trimmed_sums(face, origin, terms, rule)
    return _tensor_sums(face.surface, face.sign, origin, terms, rule)


def _tensor_sums(s: NurbsSurface, sign: float, origin, terms: Terms, rule: FaceRule):
    u, wu = span_grid(subdivide(s.breakpoints_u(), rule.pieces), rule.a)
    v, wv = span_grid(subdivide(s.breakpoints_v(), rule.pieces), rule.b)
    pts, su, sv = surface_grid_derivatives(s, u, v)
    normal = sign * np.cross(su, sv).reshape(-1, 3)
    vals = terms(pts.reshape(-1, 3) - origin, normal)  # (rows, nu*nv)
    w = np.outer(wu, wv).ravel()
    contrib = vals * w
    return contrib.sum(axis=1), np.abs(contrib).sum(axis=1)


CROSSING_SAMPLES = 32  # sign-change search per span for knot-line crossings


def knot_crossings(curve: NurbsCurve, knots_u: np.ndarray, knots_v: np.ndarray) -> np.ndarray:
    """Parameters where a 2D trimming curve crosses the lines u = κ (κ in ``knots_u``) or
    v = κ (``knots_v``): sign changes on a sample of every span, then bisection to round-off,
    all brackets at once. Tangential touches (no sign change) need no split."""
    if knots_u.size == 0 and knots_v.size == 0:
        return np.empty(0)
    bp = curve.breakpoints()
    grid = (bp[:-1, None] + np.diff(bp)[:, None] * np.linspace(0.0, 1.0, CROSSING_SAMPLES + 1)[None, :]).ravel()
    pts = curve.points(grid)
    levels = np.concatenate([knots_u, knots_v])
    coord = np.concatenate([np.zeros(knots_u.size, int), np.ones(knots_v.size, int)])
    f = pts[:, coord] - levels  # (samples, levels)
    k, j = np.nonzero(np.sign(f[:-1]) * np.sign(f[1:]) < 0)
    if k.size == 0:
        return np.empty(0)
    lo, hi = grid[k], grid[k + 1]
    flo = f[k, j]
    for _ in range(60):  # bisection over all brackets together
        mid = 0.5 * (lo + hi)
        fm = curve.points(mid)[np.arange(mid.size), coord[j]] - levels[j]
        left = np.sign(fm) == np.sign(flo)
        lo, hi = np.where(left, mid, lo), np.where(left, hi, mid)
        flo = np.where(left, fm, flo)
    return np.unique(0.5 * (lo + hi))


def boundary_grid(curves: list[NurbsCurve], n: int, pieces: int = 1, knots_u=None, knots_v=None):
    """Gauss points on every span of a set of 2D curves (spans also split at crossings with the
    given knot lines): points (m, 2), tangents (m, 2), weights (m,)."""
    q, dq, w = [], [], []
    ku = np.empty(0) if knots_u is None else knots_u
    kv = np.empty(0) if knots_v is None else knots_v
    for c in curves:  # a loop over curves, not over points
        breaks = np.union1d(c.breakpoints(), knot_crossings(c, ku, kv))
        t, wt = span_grid(subdivide(breaks, pieces), n)
        d = curve_derivatives(c, t, 1)
        q.append(d[0])
        dq.append(d[1])
        w.append(wt)
    return np.concatenate(q), np.concatenate(dq), np.concatenate(w)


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


def _trimmed_sums(face: TrimmedFace, origin, terms: Terms, rule: FaceRule):
    curves = [c for loop in face.loops for c in loop]
    ku, kv = face.trim_knots()
    q, dq, wq = boundary_grid(curves, rule.a, rule.pieces, ku, kv)
    o = uv_origin(face)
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
        return _trimmed_sums(face, origin, terms, FaceRule(max(4, int(rule.a * f)), max(4, int(rule.b * f)), rule.pieces))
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
        pts, normal = face.evaluate(uv[..., 0].ravel(), uv[..., 1].ravel())
        vals = terms(pts - origin, normal)  # (rows, pieces·n_rad)
        contrib = vals * ((wq * jac)[line[sl]][:, None] * t * wt).ravel()
        total = total + contrib.sum(axis=1)
        total_abs = total_abs + np.abs(contrib).sum(axis=1)
    return total, total_abs
