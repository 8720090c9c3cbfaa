"""Isogeometric Nyström boundary elements for Laplace's equation in a plane figure.

The boundary is the figure's exact NURBS loops, cut into panels (pieces of its rational Bezier
pieces, so every panel is one smooth curve); each panel carries a Gauss-Legendre rule. For the
interior Neumann problem ``Δu = 0`` in the figure, ``∂u/∂n = g`` on its boundary, the direct
boundary integral equation at a boundary point x is

    ½ u(x) + ∫ u(y) ∂G/∂n_y(x, y) ds_y = ∫ G(x, y) g(y) ds_y,    G = −ln|x − y| / 2π,

collocated at the Gauss nodes (Nyström). The kernels are integrated accurately everywhere:

* on a panel's own nodes the double-layer kernel is smooth (its diagonal is ``−κ/4π``); the
  logarithm of the single layer is split at the target and integrated with Gauss rules for
  ``ln`` (:func:`gauss_log`) plus Gauss-Legendre for the smooth rest;
* on the two neighbouring panels (which share an end with the target's panel, across a corner
  too) both kernels are integrated on nodes graded dyadically towards the shared end, the
  density interpolated from the panel's own nodes;
* every other panel is at least half its own length away from every target (the panels are
  refined until it is), where Gauss-Legendre with 16 nodes is exact to round-off.

Panels are graded dyadically into every corner, as deep as the corner's singularity needs
(the solution behaves like r^(π/α) at a corner of interior angle α).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..errors import SectionError
from ..nurbs.bezier import bernstein, bezier_segments
from ..quadrature.rules import gauss_legendre
from .figure import PlaneFigure

INV_2PI = 1.0 / (2.0 * math.pi)
NEAR = 1.0         # a panel is integrated by its own rule at targets farther than NEAR × its length
NEAR_MIN = 1 / 32  # closer than this (× its length) it is refined; in between it is subdivided
GRADED_LEVELS = 12  # dyadic levels of the neighbour rule (its last interval is 2^-12 of the panel)
MAX_TURN = math.pi / 4  # a panel turns through at most this angle
MAX_REFINE_ROUNDS = 60
MAX_UNKNOWNS = 9000  # nodes of one solve (its dense matrix: 650 MB)
MIN_ORDER = 8        # the fewest nodes a panel carries (the check solve's)
GRADING = 0.25  # each graded panel is this fraction of the next (hp meshes: 0.15-0.25 is best)
BALANCE = 4.0   # neighbouring panels differ in length by at most this factor
SMOOTH_JOINT_EXPONENT = 8.0  # a joint where only the curvature jumps: graded as if the error fell like h^8


# --- rules on [0, 1] ------------------------------------------------------------------------------
@lru_cache(maxsize=16)
def gauss_log(n: int) -> tuple[np.ndarray, np.ndarray]:
    """``n``-point Gauss rule for ``∫₀¹ −ln(x) f(x) dx`` (exact for polynomials f of degree
    2n − 1): the modified Chebyshev algorithm from the modified moments of −ln x against the
    monic shifted Legendre polynomials, ``(−1)^k / (k (k+1) C(2k, k))``, then Golub-Welsch."""
    m2 = 2 * n
    mom = np.array([1.0] + [(-1) ** k / (k * (k + 1) * math.comb(2 * k, k)) for k in range(1, m2)])
    a = np.full(m2, 0.5)
    b = np.array([0.0] + [k * k / (4.0 * (4.0 * k * k - 1.0)) for k in range(1, m2)])
    alpha, beta = np.zeros(n), np.zeros(n)
    sig_prev = np.zeros(m2 + 1)
    sig = np.zeros(m2 + 1)
    sig[:m2] = mom
    alpha[0] = a[0] + mom[1] / mom[0]
    beta[0] = mom[0]
    for k in range(1, n):  # over the recurrence (2n moments), not over quadrature points
        new = np.zeros(m2 + 1)
        ls = np.arange(k, m2 - k)
        new[ls] = (sig[ls + 1] - (alpha[k - 1] - a[ls]) * sig[ls] - beta[k - 1] * sig_prev[ls]
                   + b[ls] * sig[ls - 1])
        alpha[k] = a[k] + new[k + 1] / new[k] - sig[k] / sig[k - 1]
        beta[k] = new[k] / sig[k - 1]
        sig_prev, sig = sig, new
    off = np.sqrt(beta[1:])
    x, v = np.linalg.eigh(np.diag(alpha) + np.diag(off, 1) + np.diag(off, -1))
    w = beta[0] * v[0] ** 2
    return x, w


def lagrange_matrix(nodes: np.ndarray, at: np.ndarray) -> np.ndarray:
    """(len(at), len(nodes)) matrix interpolating values at ``nodes`` to the points ``at``
    (barycentric form; a point on a node takes its value)."""
    diff = nodes[:, None] - nodes[None, :]
    np.fill_diagonal(diff, 1.0)
    bw = 1.0 / diff.prod(axis=1)
    d = at[:, None] - nodes[None, :]
    hit = d == 0.0
    d[hit] = 1.0
    m = bw / d
    m /= m.sum(axis=1, keepdims=True)
    rows = hit.any(axis=1)
    m[rows] = hit[rows].astype(float)
    return m


@lru_cache(maxsize=16)
def cumulative_matrix(n: int) -> np.ndarray:
    """(n, n) matrix C with ``C @ f(x) ≈ ∫₀^{x_i} f`` at the n Gauss-Legendre nodes x of [0, 1]."""
    x, _ = gauss_legendre(n)
    v = np.polynomial.legendre.legvander(2 * x - 1, n - 1)  # (n, n): P_k(2x − 1)
    out = np.empty((n, n))
    for k in range(n):  # antiderivative of each Legendre polynomial: n terms
        e = np.zeros(n)
        e[k] = 1.0
        anti = np.polynomial.legendre.legint(e, lbnd=-1)
        out[:, k] = 0.5 * np.polynomial.legendre.legval(2 * x - 1, anti)
    return out @ np.linalg.inv(v)


@lru_cache(maxsize=16)
def _graded_rule(n: int, levels: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre on the dyadic intervals [2^-(k+1), 2^-k] (k < levels) and [0, 2^-levels]:
    a rule on [0, 1] for integrands nearly singular at 0."""
    x, w = gauss_legendre(n)
    lo = np.concatenate([2.0 ** -(np.arange(levels) + 1.0), [0.0]])
    hi = np.concatenate([2.0 ** -np.arange(levels, dtype=float), [2.0 ** -levels]])
    nodes = (lo[:, None] + (hi - lo)[:, None] * x).ravel()
    weights = ((hi - lo)[:, None] * w).ravel()
    return nodes, weights


@lru_cache(maxsize=16)
def _self_rules(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """For each Gauss node τ_a as target: nodes u (n, 4n) on [0, 1], the weights of the smooth
    part (n, 4n), the weights of the ln|u − τ| part (n, 4n) and the interpolation (n, 4n, n).

    Each half [τ, 1] and [0, τ] has n Gauss-Legendre nodes (for ``ln(len) f + R f``) and n
    Gauss-log nodes (for ``ln(v) f``), with ``u = τ ± len·v``."""
    x, w = gauss_legendre(n)
    xl, wl = gauss_log(n)
    u = np.empty((n, 4 * n))
    smooth = np.zeros((n, 4 * n))
    logw = np.zeros((n, 4 * n))
    for a, tau in enumerate(x):  # n targets
        for h, (length, sign) in enumerate(((1.0 - tau, 1.0), (tau, -1.0))):
            s = slice(2 * n * h, 2 * n * h + n)
            t = slice(2 * n * h + n, 2 * n * (h + 1))
            u[a, s] = tau + sign * length * x
            u[a, t] = tau + sign * length * xl
            smooth[a, s] = length * w
            logw[a, s] = length * w * math.log(length)
            logw[a, t] = -length * wl
    interp = np.stack([lagrange_matrix(x, u[a]) for a in range(n)])
    return u, smooth, logw, interp


# --- panels ----------------------------------------------------------------------------------
def _elevated(pw: np.ndarray, degree: int) -> np.ndarray:
    """Bezier pieces (m, p+1, 3) raised to ``degree`` (exact in homogeneous coordinates)."""
    while pw.shape[1] - 1 < degree:
        p = pw.shape[1] - 1
        i = np.arange(1, p + 1)[:, None] / (p + 1)
        mid = i * pw[:, :-1] + (1 - i) * pw[:, 1:]
        pw = np.concatenate([pw[:, :1], mid, pw[:, -1:]], axis=1)
    return pw


def _split(pw: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """de Casteljau split of each piece at its own parameter t (m,)."""
    p = pw.shape[1] - 1
    left, right = np.empty_like(pw), np.empty_like(pw)
    work = pw.copy()
    tt = t[:, None, None]
    left[:, 0], right[:, p] = work[:, 0], work[:, p]
    for r in range(1, p + 1):  # over the degree
        work = (1 - tt) * work[:, :-1] + tt * work[:, 1:]
        left[:, r], right[:, p - r] = work[:, 0], work[:, -1]
    return left, right


def evaluate(pw: np.ndarray, u: np.ndarray):
    """Points, first and second derivatives (m, n, 2) of rational Bezier pieces (m, p+1, 3) at
    parameters u (n,) or (m, n)."""
    m, p1, _ = pw.shape
    p = p1 - 1
    u = np.broadcast_to(u, (m, u.shape[-1]))
    d1 = p * (pw[:, 1:] - pw[:, :-1])
    h = np.einsum("mnp,mpd->mnd", bernstein(p, u), pw)
    dh = np.einsum("mnp,mpd->mnd", bernstein(p - 1, u), d1)
    if p >= 2:
        d2 = (p - 1) * (d1[:, 1:] - d1[:, :-1])
        ddh = np.einsum("mnp,mpd->mnd", bernstein(p - 2, u), d2)
    else:
        ddh = np.zeros_like(h)
    w, dw, ddw = h[..., 2:], dh[..., 2:], ddh[..., 2:]
    x = h[..., :2] / w
    dx = (dh[..., :2] - x * dw) / w
    ddx = (ddh[..., :2] - 2 * dx * dw - x * ddw) / w
    return x, dx, ddx


@dataclass(frozen=True, slots=True)
class Panels:
    """The boundary as panels in loop order: each a rational Bezier piece on [0, 1].

    ``pw`` (M, p+1, 3) homogeneous control points; ``loop`` (M,) the loop of each panel;
    ``prev``/``next`` (M,) its neighbours along the loop; ``turn`` (M,) the signed angle the
    boundary turns through at the panel's start (0 at a smooth joint, > 0 at a convex corner);
    ``jump`` (M,) the jump of the curvature there, times the panel's length; ``length`` (M,).
    """

    pw: np.ndarray
    loop: np.ndarray
    prev: np.ndarray
    next: np.ndarray
    turn: np.ndarray
    jump: np.ndarray
    length: np.ndarray

    @property
    def count(self) -> int:
        return int(self.pw.shape[0])


def _neighbours(loop: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    idx = np.arange(loop.size)
    first = np.r_[True, loop[1:] != loop[:-1]]
    last = np.r_[loop[1:] != loop[:-1], True]
    starts = np.maximum.accumulate(np.where(first, idx, 0))
    ends = np.minimum.accumulate(np.where(last, idx, loop.size)[::-1])[::-1]
    prev = np.where(first, ends, idx - 1)
    nxt = np.where(last, starts, idx + 1)
    return prev, nxt


def _with(pw: np.ndarray, loop: np.ndarray) -> Panels:
    prev, nxt = _neighbours(loop)
    _, d_end, dd_end = evaluate(pw[prev], np.array([1.0]))
    _, d_start, dd_start = evaluate(pw, np.array([0.0]))
    a, b = d_end[:, 0], d_start[:, 0]
    turn = np.arctan2(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0], (a * b).sum(1))
    k_end = (a[:, 0] * dd_end[:, 0, 1] - a[:, 1] * dd_end[:, 0, 0]) / np.hypot(*a.T) ** 3
    k_start = (b[:, 0] * dd_start[:, 0, 1] - b[:, 1] * dd_start[:, 0, 0]) / np.hypot(*b.T) ** 3
    length = _lengths(pw)
    return Panels(pw, loop, prev, nxt, turn, np.abs(k_end - k_start) * length, length)


def _refined(panels: Panels, cut: np.ndarray) -> Panels:
    """Panels with those marked in ``cut`` bisected, order kept."""
    if not cut.any():
        return panels
    left, right = _split(panels.pw[cut], np.full(int(cut.sum()), 0.5))
    counts = np.where(cut, 2, 1)
    pw = np.repeat(panels.pw, counts, axis=0)
    loop = np.repeat(panels.loop, counts)
    pos = np.cumsum(counts) - counts  # first slot of each old panel
    pw[pos[cut]] = left
    pw[pos[cut] + 1] = right
    return _with(pw, loop)


def _restrict(pw: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Each piece restricted to its own [a, b] ⊂ [0, 1], reparametrised to [0, 1]."""
    left, _ = _split(pw, b)
    _, right = _split(left, a / b)
    return right


def _graded(panels: Panels, at_start: np.ndarray, at_end: np.ndarray) -> Panels:
    """Each panel graded dyadically towards its start by ``at_start[i]`` halvings and towards
    its end by ``at_end[i]`` (cuts at 2^-k and 1 − 2^-k), order kept."""
    rows, lo, hi = [], [], []
    for i in range(panels.count):  # per panel: its cut list (a few dozen fractions)
        cuts = {0.0, 1.0}
        cuts.update(GRADING ** k for k in range(1, int(at_start[i]) + 1))
        cuts.update(1.0 - GRADING ** k for k in range(1, int(at_end[i]) + 1))
        c = sorted(cuts)
        rows.extend([i] * (len(c) - 1))
        lo.extend(c[:-1])
        hi.extend(c[1:])
    r = np.array(rows)
    return _with(_restrict(panels.pw[r], np.array(lo), np.array(hi)), panels.loop[r])


def _lengths(pw: np.ndarray) -> np.ndarray:
    x, w = gauss_legendre(8)
    _, dx, _ = evaluate(pw, x)
    return np.hypot(dx[..., 0], dx[..., 1]) @ w


def _turning(pw: np.ndarray) -> np.ndarray:
    """Angle between the tangents at a panel's ends and its middle (a bound on small turns)."""
    _, dx, _ = evaluate(pw, np.array([0.0, 0.5, 1.0]))
    ang = np.arctan2(dx[..., 1], dx[..., 0])
    d1 = np.abs(np.angle(np.exp(1j * (ang[:, 1] - ang[:, 0]))))
    d2 = np.abs(np.angle(np.exp(1j * (ang[:, 2] - ang[:, 1]))))
    return d1 + d2


def corner_levels(turn: np.ndarray, jump: np.ndarray, rtol: float) -> np.ndarray:
    """Grading levels at a joint that turns through ``turn``: the solution behaves like r^λ with
    λ = π/α (α the interior angle), so the last panel's share of the error falls like
    (θ/π)·h^(1+λ) for a turn θ; tangent joints where the curvature jumps get a few levels,
    joints without a jump none."""
    alpha = np.pi - turn
    lam = np.pi / np.clip(alpha, 1e-3, 2 * np.pi)
    # the singular part's amplitude grows with the turn (none at θ = 0): a slight corner (a
    # polygon's vertex on an arc) needs fewer levels
    strength = np.minimum(1.0, np.abs(turn) / np.pi)
    with np.errstate(divide="ignore"):
        digits = np.maximum(math.log(1.0 / rtol) + np.log(strength), 0.0)
    levels = np.maximum(1, np.ceil(digits / ((1.0 + lam) * math.log(1.0 / GRADING))))
    smooth_levels = max(2, math.ceil(math.log(1.0 / rtol) / (SMOOTH_JOINT_EXPONENT * math.log(1.0 / GRADING))))
    smooth = np.where(jump > 1e-9, smooth_levels, 0)
    return np.where(np.abs(turn) > 1e-9, levels, smooth).astype(int)


def build_panels(figure: PlaneFigure, origin: np.ndarray, scale_exp: int, *, rtol: float, size: float) -> Panels:
    """Panels of a figure's loops, coordinates ``(x − origin)·2^scale_exp``: resolved (turning
    at most MAX_TURN, at most a quarter of the size long), graded into every corner, 2:1
    balanced with their neighbours and admissible (every target at least NEAR × a panel's
    length away from it, unless the two are neighbours)."""
    pws, loops = [], []
    degree = max(c.degree for c in figure.curves)
    for li, lp in enumerate(figure.loops):
        for c in lp.curves:
            pw = bezier_segments(c)[0].copy()
            pw[..., :2] -= origin * pw[..., 2:3]
            pw[..., :2] = np.ldexp(pw[..., :2], scale_exp)
            pws.append(_elevated(pw, max(degree, 2)))
            loops.append(np.full(pw.shape[0], li))
    panels = _with(_too_many(np.concatenate(pws)), np.concatenate(loops))
    # grade the pieces into each joint from both sides, then resolve
    lv = corner_levels(panels.turn, panels.jump, rtol)
    ln = panels.length
    shorter = np.minimum(ln, ln[panels.prev])  # both sides of a joint end at the same size
    extra = lambda side: np.round(np.log(side / shorter) / math.log(1.0 / GRADING))  # noqa: E731
    at_start = np.where(lv > 0, lv + extra(ln), 0).astype(int)
    at_end_of_prev = np.where(lv > 0, lv + extra(ln[panels.prev]), 0).astype(int)
    at_end = np.zeros_like(at_start)
    at_end[panels.prev] = at_end_of_prev
    panels = _graded(panels, at_start, at_end)
    for _ in range(MAX_REFINE_ROUNDS):
        counts = np.bincount(panels.loop)
        few = counts[panels.loop] < 4
        cut = (_turning(panels.pw) > MAX_TURN) | (panels.length > 0.25 * size) | few
        if not cut.any():
            break
        panels = _refined(panels, cut)
        _too_many(panels.pw)
    for _ in range(MAX_REFINE_ROUNDS):  # balance (cheap) to a fixed point, then admissibility
        cut = _balance(panels)
        if not cut.any():
            cut = _inadmissible(panels)
            if not cut.any():
                return panels
        panels = _refined(panels, cut)
        _too_many(panels.pw)
    raise SectionError("the section's boundary could not be resolved into boundary elements "
                       "(loops that nearly touch?)")




def _too_many(pw: np.ndarray) -> np.ndarray:
    if pw.shape[0] * MIN_ORDER > MAX_UNKNOWNS:
        raise SectionError(f"the boundary needs more than {pw.shape[0]} boundary elements, more than the "
                           f"{MAX_UNKNOWNS // MIN_ORDER} this solver holds in memory")
    return pw


def _balance(panels: Panels) -> np.ndarray:
    """Panels more than twice as long as a neighbour."""
    ln = panels.length
    return (ln > BALANCE * ln[panels.prev]) | (ln > BALANCE * ln[panels.next])


SAMPLES = 17  # points per panel for the distance test


def near_pairs(panels: Panels) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pairs (target panel P, source panel Q), not the same or neighbours, where some point of P
    is closer to Q than NEAR × len(Q): the indices and that distance over len(Q). A bounding-ball
    test first, then distances between sampled points."""
    u = np.linspace(0.0, 1.0, SAMPLES)
    pts, _, _ = evaluate(panels.pw, u)  # (M, S, 2)
    ln = panels.length
    centre = pts[:, SAMPLES // 2]
    radius = np.linalg.norm(pts - centre[:, None], axis=2).max(axis=1)
    gap = np.linalg.norm(centre[:, None] - centre[None], axis=2) - radius[:, None] - radius[None]
    m = panels.count
    idx = np.arange(m)
    cand = gap < NEAR * ln[None, :]  # [target P, source Q]
    cand[idx, idx] = False
    cand[idx, panels.prev] = False
    cand[idx, panels.next] = False
    tp, sq = np.nonzero(cand)
    rel = np.empty(tp.size)
    for s0 in range(0, tp.size, 4096):  # chunks of candidate pairs
        a, b = tp[s0:s0 + 4096], sq[s0:s0 + 4096]
        d = np.linalg.norm(pts[a][:, :, None] - pts[b][:, None], axis=3).min(axis=(1, 2))
        rel[s0:s0 + 4096] = d / ln[b]
    near = rel < NEAR
    return tp[near], sq[near], rel[near]


def _inadmissible(panels: Panels) -> np.ndarray:
    """Source panels closer to some target than NEAR_MIN × their length: refined (the pairs
    between NEAR_MIN and NEAR are integrated on subdivided panels instead)."""
    _, sq, rel = near_pairs(panels)
    bad = np.zeros(panels.count, dtype=bool)
    bad[sq[rel < NEAR_MIN]] = True
    return bad


# --- discretisation and operators ---------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class Boundary:
    """Nyström nodes of the panels: ``x`` points, ``t`` unit tangents, ``n`` outward unit normals
    (N, 2); ``w`` weights (ds, N); ``speed`` |dx/du| and ``kappa`` curvature (N,); ``loop`` (N,);
    ``order`` nodes per panel (node k·order + a is panel k's a-th node)."""

    panels: Panels
    order: int
    x: np.ndarray
    t: np.ndarray
    n: np.ndarray
    w: np.ndarray
    speed: np.ndarray
    kappa: np.ndarray
    loop: np.ndarray

    @property
    def size(self) -> int:
        return int(self.x.shape[0])


def boundary(panels: Panels, order: int) -> Boundary:
    u, wq = gauss_legendre(order)
    x, dx, ddx = evaluate(panels.pw, u)
    speed = np.hypot(dx[..., 0], dx[..., 1])
    t = dx / speed[..., None]
    kappa = (dx[..., 0] * ddx[..., 1] - dx[..., 1] * ddx[..., 0]) / speed ** 3
    n = np.stack([t[..., 1], -t[..., 0]], axis=-1)
    flat = lambda a: a.reshape((-1,) + a.shape[2:])  # noqa: E731
    return Boundary(panels, order, flat(x), flat(t), flat(n), flat(speed * wq), flat(speed),
                    flat(kappa), np.repeat(panels.loop, order))


def rule_points(pw: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points (m, n, 2), speeds |dx/du| (m, n) and outward unit normals (m, n, 2) of panels at
    the parameters u."""
    y, dy, _ = evaluate(pw, u)
    sp = np.hypot(dy[..., 0], dy[..., 1])
    return y, sp, np.stack([dy[..., 1], -dy[..., 0]], axis=-1) / sp[..., None]


def _kernels(x: np.ndarray, y: np.ndarray, ny: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """G(x, y) and ∂G/∂n_y for targets x (..., 2) against sources y, ny (..., 2), broadcast."""
    dx = y[..., 0] - x[..., 0]
    dy = y[..., 1] - x[..., 1]
    r2 = dx * dx + dy * dy
    dot = dx * ny[..., 0]
    dot += dy * ny[..., 1]
    with np.errstate(divide="ignore", invalid="ignore"):  # the diagonal (r = 0) is replaced by the caller
        k = dot / r2
        k *= -INV_2PI
        g = np.log(r2)
        g *= -0.5 * INV_2PI
    return g, k


def operators(b: Boundary, data: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The Nyström matrix D (N, N) with ``(D u)_i = ∫ u(y) ∂G/∂n_y(x_i, y) ds_y`` for densities at
    the nodes, and the single layer of each column of ``data`` (N, k) at the nodes,
    ``∫ G(x_i, y) g(y) ds_y`` (k columns; the single-layer matrix itself is never stored)."""
    p, N, pan = b.order, b.size, b.panels
    if N > MAX_UNKNOWNS:
        raise SectionError(f"the boundary needs {N} boundary-element nodes, more than the {MAX_UNKNOWNS} "
                           "this solver holds in memory")
    wdata = np.ascontiguousarray(b.w[:, None] * data)
    D, single = _far_numpy(b, wdata)  # (a numba form of it: 1.9 s against 2.1 s on the C-beam's first call in a
    # process, warm cache; 3 s cold: not worth its load)
    M = pan.count
    blocks = lambda i: (i[:, None] * p + np.arange(p))  # noqa: E731  node indices of panels i
    xb = b.x.reshape(M, p, 2)
    wb = b.w.reshape(M, p)

    def replace(tp, sq, s_blk, d_blk) -> None:  # exact blocks in place of the plain Gauss ones
        r, c = blocks(tp), blocks(sq)
        g, _ = _kernels(xb[tp][:, :, None], xb[sq][:, None], b.n.reshape(M, p, 2)[sq][:, None])
        plain = g * wb[sq][:, None, :]
        if d_blk is None:  # own panel: the plain block has no diagonal
            plain[:, np.arange(p), np.arange(p)] = 0.0
        else:
            D[r[:, :, None], c[:, None, :]] = d_blk
        np.add.at(single, r, np.einsum("kaj,kjc->kac", s_blk - plain, data[c]))

    idx = np.arange(M)
    # own panel: the double layer is smooth (kept); the single layer by the split log rule
    replace(idx, idx, _self_single(b), None)
    # neighbours: both kernels on nodes graded towards the shared end
    for nb, towards_end in ((pan.next, False), (pan.prev, True)):
        replace(idx, nb, *_neighbour_blocks(b, nb, towards_end))
    # other panels that some target is close to: on 2^m equal sub-panels, the density interpolated
    tp, sq, rel = near_pairs(pan)
    levels = np.ceil(np.log2(NEAR / rel)).astype(int)
    for m in np.unique(levels):
        sel = levels == m
        replace(tp[sel], sq[sel], *_subdivided_blocks(b, tp[sel], sq[sel], int(m)))
    return D, single


def _far_numpy(b: Boundary, wdata: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every pair by the panels' Gauss rules: D (N, N) and the single layer of ``wdata`` (the
    data times the weights) at the nodes, the diagonal by its limits (D: −κ/4π; S: left out)."""
    N = b.size
    D = np.empty((N, N))
    single = np.empty((N, wdata.shape[1]))
    for r0 in range(0, N, 1024):  # row chunks bound the memory of the temporaries
        r1 = min(N, r0 + 1024)
        g, k = _kernels(b.x[r0:r1, None], b.x[None], b.n[None])
        rows = np.arange(r0, r1)
        g[rows - r0, rows] = 0.0
        k[rows - r0, rows] = -0.5 * INV_2PI * b.kappa[rows]
        single[r0:r1] = g @ wdata
        D[r0:r1] = k * b.w
    return D, single


@lru_cache(maxsize=32)
def _subdivided_rule(p: int, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    x, w = gauss_legendre(p)
    k = 2 ** m
    u = ((np.arange(k)[:, None] + x) / k).ravel()
    return u, np.tile(w / k, k), lagrange_matrix(x, u)


def _subdivided_blocks(b: Boundary, tp: np.ndarray, sq: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray]:
    """(K, p, p) single- and double-layer blocks of targets on panels tp against sources sq."""
    return _rule_blocks(b, tp, sq, *_subdivided_rule(b.order, m))


def _rule_blocks(b: Boundary, tp: np.ndarray, sq: np.ndarray, u: np.ndarray, w: np.ndarray,
                 interp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(K, p, p) single- and double-layer blocks of the nodes of panels tp against panels sq,
    integrated by the rule (u, w) on [0, 1] of each source, its density interpolated from the
    source's nodes (``interp``: (len(u), p))."""
    p = b.order
    out_s, out_d = [], []
    step = max(1, 2 ** 22 // (p * u.size))
    for s0 in range(0, tp.size, step):  # chunks bound the temporaries
        a, q = tp[s0:s0 + step], sq[s0:s0 + step]
        y, sp, ny = rule_points(b.panels.pw[q], u)
        x = b.x.reshape(-1, p, 2)[a][:, :, None]
        g, k = _kernels(x, y[:, None], ny[:, None])
        ws = (w * sp)[:, None, :]
        out_s.append(np.einsum("mag,gj->maj", g * ws, interp))
        out_d.append(np.einsum("mag,gj->maj", k * ws, interp))
    if not out_s:
        return np.zeros((0, p, p)), np.zeros((0, p, p))
    return np.concatenate(out_s), np.concatenate(out_d)


def _self_single(b: Boundary) -> np.ndarray:
    """(M, p, p) single-layer blocks of each panel on its own nodes."""
    p, pan = b.order, b.panels
    u, smooth, logw, interp = _self_rules(p)
    xg, _ = gauss_legendre(p)
    M = pan.count
    y, dy, _ = evaluate(pan.pw, u.reshape(1, -1))  # (M, p·4p, 2)
    y = y.reshape(M, p, 4 * p, 2)
    sp = np.hypot(dy[..., 0], dy[..., 1]).reshape(M, p, 4 * p)
    x = b.x.reshape(M, p, 1, 2)
    dist = np.linalg.norm(y - x, axis=-1)
    gap = np.abs(u - xg[:, None])  # |u − τ|
    rest = np.log(dist / gap)      # smooth: ln(|x − y| / |u − τ|)
    wts = logw + smooth * rest     # ∫ ln|x − y| f du = Σ wts f
    coef = -INV_2PI * wts * sp     # (M, p, 4p)
    return np.einsum("mak,akj->maj", coef, interp)


@lru_cache(maxsize=16)
def _neighbour_rule(p: int, towards_end: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    u, w = _graded_rule(p, GRADED_LEVELS)
    if towards_end:
        u = 1.0 - u
    xg, _ = gauss_legendre(p)
    return u, w, lagrange_matrix(xg, u)


def _neighbour_blocks(b: Boundary, nb: np.ndarray, towards_end: bool) -> tuple[np.ndarray, np.ndarray]:
    """(M, p, p) single- and double-layer blocks of each panel's targets on neighbour ``nb[i]``,
    whose shared end is its start (``towards_end`` False) or its end."""
    return _rule_blocks(b, np.arange(b.panels.count), nb, *_neighbour_rule(b.order, towards_end))