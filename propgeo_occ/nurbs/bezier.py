"""Bezier form of NURBS curves and batched Bernstein-polynomial tools.

A NURBS curve of degree p is, span by span, a rational Bezier curve. Extracting those pieces
(knot insertion to multiplicity p, A5.1: exact affine combinations) turns every question about
the curve into one about Bernstein polynomials on [0, 1]: evaluation for quadrature, and roots
(where the curve meets a line, where it is extreme in a direction) found exactly, up to round-off,
instead of by sampling.
"""

from __future__ import annotations

from functools import lru_cache
from math import comb

import numpy as np

from .curve import NurbsCurve


def _homogeneous(curve: NurbsCurve) -> np.ndarray:
    return np.column_stack([curve.ctrl * curve.weights[:, None], curve.weights])


def bezier_segments(curve: NurbsCurve) -> tuple[np.ndarray, np.ndarray]:
    """The curve's rational Bezier pieces.

    Returns
    -------
    pw : (m, p+1, dim+1) homogeneous control points ``(w x, w y[, w z], w)`` of the m pieces
    params : (m + 1,) the curve parameter at the piece boundaries (the breakpoints)
    """
    pw, breaks = bezier_segments_stacked(curve.degree, curve.knots, _homogeneous(curve)[None])
    return pw[0], breaks


def bezier_segments_stacked(p: int, knots: np.ndarray, pw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bezier pieces of k curves sharing degree and knot vector, all at once: homogeneous
    control (k, n, d) → pieces (k, m, p+1, d) and the breakpoints (m + 1,)."""
    k, n, d = pw.shape
    spans, breaks = bezier_spans(knots, p, pw.transpose(1, 0, 2).reshape(n, k * d))
    m = spans.shape[0]
    return spans.reshape(m, p + 1, k, d).transpose(2, 0, 1, 3), breaks


def evaluate_patches(pw: np.ndarray, bu: np.ndarray, bv: np.ndarray, u: np.ndarray, v: np.ndarray):
    """Points and first derivatives (n, 3) each of a surface given by its Bezier patches
    (:func:`bezier_patches`) at scattered parameters: each point is evaluated on its own patch."""
    iu = np.clip(np.searchsorted(bu, u, side="right") - 1, 0, bu.size - 2)
    iv = np.clip(np.searchsorted(bv, v, side="right") - 1, 0, bv.size - 2)
    hu, hv = bu[iu + 1] - bu[iu], bv[iv + 1] - bv[iv]
    s, t = (u - bu[iu]) / hu, (v - bv[iv]) / hv
    pu, pv = pw.shape[1] - 1, pw.shape[2] - 1
    b_u, db_u = bernstein_ders(pu, s)
    b_v, db_v = bernstein_ders(pv, t)
    n, k = u.size, (pu + 1) * (pv + 1)
    basis = np.stack([(b_u[:, :, None] * b_v[:, None, :]).reshape(n, k),
                      (db_u[:, :, None] * b_v[:, None, :]).reshape(n, k),
                      (b_u[:, :, None] * db_v[:, None, :]).reshape(n, k)], axis=1)  # (n, 3, k)
    if pw.shape[0] == 1:  # one patch (planes, most analytic faces): a single matrix product
        hh = basis @ pw[0].reshape(k, 4)
    else:
        hh = np.matmul(basis, pw.reshape(-1, k, 4)[iu * (bv.size - 1) + iv])
    h, h_u, h_v = hh[:, 0], hh[:, 1], hh[:, 2]
    w = h[:, 3:]
    x = h[:, :3] / w
    xu = (h_u[:, :3] - x * h_u[:, 3:]) / (w * hu[:, None])
    xv = (h_v[:, :3] - x * h_v[:, 3:]) / (w * hv[:, None])
    return x, xu, xv


@lru_cache(maxsize=64)
def _binomials(p: int) -> np.ndarray:
    return np.array([comb(p, i) for i in range(p + 1)], dtype=np.float64)


def _powers(t: np.ndarray, p: int) -> np.ndarray:
    """t^0 … t^p along a new last axis, by repeated products (no pow)."""
    out = np.empty(t.shape + (p + 1,))
    out[..., 0] = 1.0
    for i in range(1, p + 1):  # over the degree
        np.multiply(out[..., i - 1], t, out=out[..., i])
    return out


def bernstein(p: int, t: np.ndarray) -> np.ndarray:
    """Bernstein basis ``B_{i,p}(t) = C(p, i) t^i (1 − t)^(p − i)``: t (...) → (..., p+1)."""
    t = np.asarray(t, dtype=np.float64)
    return _binomials(p) * _powers(t, p) * _powers(1.0 - t, p)[..., ::-1]


def bernstein_ders(p: int, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bernstein basis and its first derivative: t (...) → two (..., p+1) arrays, both from the
    degree p − 1 basis (``B_{i,p} = (1 − t) B_{i,p-1} + t B_{i-1,p-1}``,
    ``dB_{i,p} = p (B_{i-1,p-1} − B_{i,p-1})``)."""
    t = np.asarray(t, dtype=np.float64)
    if p == 0:
        return np.ones(t.shape + (1,)), np.zeros(t.shape + (1,))
    lower = bernstein(p - 1, t)
    b = np.empty(t.shape + (p + 1,))
    d = np.empty(t.shape + (p + 1,))
    tt = t[..., None]
    b[..., :p] = lower * (1.0 - tt)
    b[..., p] = 0.0
    b[..., 1:] += lower * tt
    d[..., 0] = 0.0
    d[..., 1:] = lower
    d[..., :p] -= lower
    d *= p
    return b, d


def bernstein_eval(coef: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Values of Bernstein polynomials with coefficients ``coef`` (m, p+1[, d]) at ``t`` (m, n)
    (one row of parameters per polynomial): → (m, n[, d])."""
    b = bernstein(coef.shape[1] - 1, t)  # (m, n, p+1)
    if coef.ndim == 2:
        return np.einsum("mnp,mp->mn", b, coef)
    return np.einsum("mnp,mpd->mnd", b, coef)


def bernstein_derivative(coef: np.ndarray) -> np.ndarray:
    """Coefficients (degree p - 1) of d/dt of Bernstein polynomials (m, p+1[, d])."""
    p = coef.shape[1] - 1
    return p * (coef[:, 1:] - coef[:, :-1])


@lru_cache(maxsize=64)
def _product_tensor(p: int, q: int) -> np.ndarray:
    t = np.zeros((p + 1, q + 1, p + q + 1))
    for i in range(p + 1):  # over polynomial degrees, not data
        for j in range(q + 1):
            t[i, j, i + j] = comb(p, i) * comb(q, j) / comb(p + q, i + j)
    return t


def bernstein_product(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Coefficients of the products of Bernstein polynomials a (m, p+1) and b (m, q+1)."""
    return np.einsum("mi,mj,ijk->mk", a, b, _product_tensor(a.shape[1] - 1, b.shape[1] - 1))


ROOT_SAMPLES = 32  # sign-change search per polynomial for degree >= 3


def _bracketed_roots(c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Roots of degree >= 3 Bernstein polynomials (m, k+1), all at once: sign changes on a
    sample, then bisection to round-off. A double root (a touch without a sign change) is not
    a crossing and is not reported."""
    grid = np.linspace(0.0, 1.0, ROOT_SAMPLES + 1)
    f = bernstein(c.shape[1] - 1, grid) @ c.T  # (samples, m)
    j, rows = np.nonzero(np.sign(f[:-1]) * np.sign(f[1:]) < 0)
    exact = np.nonzero(f[1:-1] == 0.0)  # a sample that is itself a root
    lo, hi = grid[j], grid[j + 1]
    flo = f[j, rows]
    for _ in range(55):  # bisection over all brackets together
        mid = 0.5 * (lo + hi)
        fm = bernstein_eval(c[rows], mid[:, None])[:, 0]
        left = np.sign(fm) == np.sign(flo)
        lo, hi = np.where(left, mid, lo), np.where(left, hi, mid)
        flo = np.where(left, fm, flo)
    return np.concatenate([rows, exact[1]]), np.concatenate([0.5 * (lo + hi), grid[1:-1][exact[0]]])


def _polish(coef: np.ndarray, rows: np.ndarray, t: np.ndarray, steps: int = 3) -> np.ndarray:
    d = bernstein_derivative(coef[rows])
    for _ in range(steps):
        f = bernstein_eval(coef[rows], t[:, None])[:, 0]
        df = bernstein_eval(d, t[:, None])[:, 0]
        ok = np.abs(df) > 0
        step = np.where(ok, f / np.where(ok, df, 1.0), 0.0)
        t = np.clip(t - step, 0.0, 1.0)
    return t


def bernstein_roots(coef: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Roots in the open interval (0, 1) of Bernstein polynomials ``coef`` (m, k+1).

    A polynomial whose coefficients all have one strict sign has no root there (convex hull);
    the rest are solved exactly: in closed form for k <= 2, by the companion matrix for higher k,
    then polished by Newton steps.

    Returns
    -------
    rows : (r,) int, which polynomial each root belongs to; t : (r,) float; sorted by (row, t).
    """
    coef = np.asarray(coef, dtype=np.float64)
    k = coef.shape[1] - 1
    if k == 0:
        return np.zeros(0, int), np.zeros(0)
    scale = np.max(np.abs(coef), axis=1)
    lo, hi = coef.min(axis=1), coef.max(axis=1)
    cand = np.flatnonzero((lo < 0) & (hi > 0) & (scale > 0))
    if cand.size == 0:
        return np.zeros(0, int), np.zeros(0)
    c = coef[cand] / scale[cand, None]
    rows_out, t_out = [], []
    if k == 1:
        rows_out.append(cand)
        t_out.append(c[:, 0] / (c[:, 0] - c[:, 1]))
    elif k == 2:
        a2 = c[:, 0] - 2 * c[:, 1] + c[:, 2]
        a1 = 2 * (c[:, 1] - c[:, 0])
        a0 = c[:, 0]
        disc = a1 * a1 - 4 * a2 * a0
        real = disc >= 0
        sq = np.sqrt(np.where(real, disc, 0.0))
        q = -0.5 * (a1 + np.copysign(sq, a1))
        with np.errstate(divide="ignore", invalid="ignore"):
            r1 = np.where(q != 0, a0 / q, np.nan)
            r2 = np.where(a2 != 0, q / a2, np.where(a1 != 0, -a0 / a1, np.nan))
        for r in (r1, r2):
            rows_out.append(cand[real])
            t_out.append(r[real])
    else:
        r, t = _bracketed_roots(c)
        rows_out.append(cand[r])
        t_out.append(t)
    rows = np.concatenate(rows_out).astype(int)
    t = np.concatenate(t_out)
    keep = np.isfinite(t) & (t > -1e-9) & (t < 1 + 1e-9)
    rows, t = rows[keep], np.clip(t[keep], 0.0, 1.0)
    if rows.size:
        t = _polish(coef, rows, t)
    keep = (t > 0.0) & (t < 1.0)
    rows, t = rows[keep], t[keep]
    order = np.lexsort((t, rows))
    rows, t = rows[order], t[order]
    if rows.size > 1:  # drop double roots found twice
        dup = (np.diff(rows) == 0) & (np.diff(t) <= 1e-12)
        keep = np.concatenate([[True], ~dup])
        rows, t = rows[keep], t[keep]
    return rows, t


def split_intervals(m: int, rows: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cut the parameter intervals [0, 1] of m pieces at the points ``t`` of pieces ``rows``:
    (owner piece, t0, t1) of every non-empty sub-interval, ordered by piece and parameter."""
    owner = np.concatenate([np.arange(m), rows])
    starts = np.concatenate([np.zeros(m), t])
    order = np.lexsort((starts, owner))
    owner, starts = owner[order], starts[order]
    ends = np.append(starts[1:], 1.0)
    ends[np.append(owner[1:] != owner[:-1], True)] = 1.0
    keep = ends > starts
    return owner[keep], starts[keep], ends[keep]


def split_bezier(pw: np.ndarray, t: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """de Casteljau split of Bezier pieces pw (m, p+1, d) at ``t``: left and right halves."""
    p = pw.shape[1] - 1
    left = np.empty_like(pw)
    right = np.empty_like(pw)
    work = pw.copy()
    left[:, 0] = work[:, 0]
    right[:, p] = work[:, p]
    for r in range(1, p + 1):  # over the degree
        work = (1 - t) * work[:, :-1] + t * work[:, 1:]
        left[:, r] = work[:, 0]
        right[:, p - r] = work[:, -1]
    return left, right


def _is_bezier_form(knots: np.ndarray, p: int) -> bool:
    """Clamped, with every interior knot of multiplicity p: the control points are already the
    Bezier pieces' (arcs from make_arc, extrusions and revolutions of them)."""
    if knots[0] != knots[p] or knots[-1] != knots[-p - 1]:
        return False
    inner = knots[p + 1 : knots.size - p - 1]
    if inner.size == 0:
        return True
    if inner.size % p:
        return False
    g = inner.reshape(-1, p)
    firsts = np.concatenate([[knots[0]], g[:, 0], [knots[-1]]])
    return bool(np.all(g == g[:, :1]) and np.all(np.diff(firsts) > 0))


def bezier_spans(knots: np.ndarray, p: int, pw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The Bezier control points of every non-empty span of a B-spline with control rows
    pw (n, cols): (m, p+1, cols) and the breakpoints (m + 1,).

    Bezier point k of span [a, b] is the blossom ``P(a, …, a, b, …, b)`` (p − k a's, k b's),
    evaluated by the de Boor recursion with one argument per level (The NURBS Book §5.4 / A5.6
    in closed form), for all spans at once. Clamped or not: only the spans inside the domain
    [t_p, t_n] are used, so periodic and unclamped knot vectors need no clamping first.
    """
    n = pw.shape[0]
    if _is_bezier_form(knots, p):
        m = (n - 1) // p
        return pw[p * np.arange(m)[:, None] + np.arange(p + 1)], knots[p::p][: m + 1]
    span = np.flatnonzero(knots[p:n] < knots[p + 1 : n + 1]) + p
    a, b = knots[span], knots[span + 1]
    local = pw[span[:, None] - p + np.arange(p + 1)]  # (m, p+1, cols)
    alphas = []
    for r in range(1, p + 1):  # over the degree: the recursion's levels
        ell = np.arange(r, p + 1)
        ti = knots[span[:, None] - p + ell]
        tj = knots[span[:, None] + 1 + ell - r]
        alphas.append(((a[:, None] - ti) / (tj - ti), (b[:, None] - ti) / (tj - ti)))
    out = np.empty((span.size, p + 1) + pw.shape[1:])
    for k in range(p + 1):  # over the Bezier points of a span
        d = local
        for r in range(1, p + 1):
            al = alphas[r - 1][0 if r <= p - k else 1][..., None]
            d = np.concatenate([d[:, :r], (1.0 - al) * d[:, r - 1 : -1] + al * d[:, r:]], axis=1)
        out[:, k] = d[:, p]
    return out, np.append(a, b[-1])


def bezier_patches(surface) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A NURBS surface's rational Bezier patches.

    Returns
    -------
    pw : (mu·mv, pu+1, pv+1, 4) homogeneous control points, patch (i, j) at row i·mv + j
    breaks_u, breaks_v : the knot values bounding the patches
    """
    w = surface.weights[..., None]
    net = np.concatenate([surface.ctrl * w, w], axis=2)[None]
    pw, bu, bv = bezier_patches_stacked(surface.degree_u, surface.degree_v, surface.knots_u, surface.knots_v, net)
    return pw[0], bu, bv


def bezier_patches_stacked(pu: int, pv: int, knots_u, knots_v, net: np.ndarray):
    """Bezier patches of k surfaces sharing degrees and knot vectors, all at once: homogeneous
    nets (k, nu, nv, 4) → patches (k, mu·mv, pu+1, pv+1, 4), breaks_u, breaks_v."""
    k, nu, nv, _ = net.shape
    su, bu = bezier_spans(knots_u, pu, net.transpose(1, 0, 2, 3).reshape(nu, k * nv * 4))  # (mu, pu+1, k·nv·4)
    mu = su.shape[0]
    x = su.reshape(mu, pu + 1, k, nv, 4).transpose(3, 2, 0, 1, 4)  # (nv, k, mu, pu+1, 4)
    sv, bv = bezier_spans(knots_v, pv, x.reshape(nv, -1))  # (mv, pv+1, k·mu·(pu+1)·4)
    mv = sv.shape[0]
    patches = sv.reshape(mv, pv + 1, k, mu, pu + 1, 4).transpose(2, 3, 0, 4, 1, 5)  # (k, mu, mv, pu+1, pv+1, 4)
    return patches.reshape(k, mu * mv, pu + 1, pv + 1, 4), bu, bv


def split_patches(pw: np.ndarray) -> np.ndarray:
    """Each Bezier patch (m, pu+1, pv+1, d) split in half in both directions: (4m, ...)."""
    m, a, b, d = pw.shape
    left, right = split_bezier(pw.reshape(m, a, b * d))
    halves = np.concatenate([left, right]).reshape(2 * m, a, b, d).transpose(0, 2, 1, 3)
    lo, hi = split_bezier(halves.reshape(2 * m, b, a * d))
    return np.concatenate([lo, hi]).reshape(4 * m, b, a, d).transpose(0, 2, 1, 3)
