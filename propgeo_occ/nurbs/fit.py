"""Surfaces without an exact NURBS form (the offset ``S + d n`` of a B-spline), fitted by a
B-spline to a measured distance before anything is integrated on them.

The fit interpolates the true surface at the Greville abscissae of a knot vector that keeps
every knot line of the true surface's own pieces (with the continuity the true surface has
there) and cuts each piece into ``k`` equal spans, for k = 1, 2, 4, ... until the distance
bound meets the tolerance. The bound is measured, not assumed: the error ``e = fit − true`` is
sampled at four points inside every span of the fit in each direction (the interpolation nodes
lie between them), and what lies between the samples is bounded by their second differences:
on an interval of length h, ``max |e| ≤ max over the ends + h² max|e''| / 8``; the sum is
doubled. The same is done for the area element ``|S_u × S_v|``, whose relative error bounds the
area's. Everything is vectorised over the sample grid (design matrices, one direction at a time).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .basis import design_matrix, sparse_design_matrices
from .surface import NurbsSurface, _homogeneous, surface_grid_derivatives

# (u (nu,), v (nv,)) -> points, S_u, S_v on the tensor grid, each (nu, nv, 3)
GridEvaluator = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]


def grid_second_derivatives(surface: NurbsSurface, u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, ...]:
    """``S, S_u, S_v, S_uu, S_uv, S_vv`` on the tensor grid ``u × v`` (each (nu, nv, 3)): the
    homogeneous net contracted with the design matrices of both directions (up to the second
    derivative), then the rational quotient rule (The NURBS Book, A4.4 with k = 2)."""
    bu = sparse_design_matrices(surface.knots_u, surface.degree_u, u, 2)
    bv = sparse_design_matrices(surface.knots_v, surface.degree_v, v, 2)
    net = _homogeneous(surface)
    ncu, ncv, _ = net.shape
    nu, nv = len(u), len(v)
    flat = net.reshape(ncu, ncv * 4)
    left = [(b @ flat).reshape(nu, ncv, 4).transpose(1, 0, 2).reshape(ncv, nu * 4) for b in bu]

    def h(i: int, j: int) -> np.ndarray:  # ∂^i_u ∂^j_v of the homogeneous surface, (nu, nv, 4)
        return (bv[j] @ left[i]).reshape(nv, nu, 4).transpose(1, 0, 2)

    a, au, av, auu, auv, avv = h(0, 0), h(1, 0), h(0, 1), h(2, 0), h(1, 1), h(0, 2)
    w = a[..., 3:]
    s = a[..., :3] / w
    su = (au[..., :3] - au[..., 3:] * s) / w
    sv = (av[..., :3] - av[..., 3:] * s) / w
    suu = (auu[..., :3] - 2 * au[..., 3:] * su - auu[..., 3:] * s) / w
    suv = (auv[..., :3] - au[..., 3:] * sv - av[..., 3:] * su - auv[..., 3:] * s) / w
    svv = (avv[..., :3] - 2 * av[..., 3:] * sv - avv[..., 3:] * s) / w
    return s, su, sv, suu, suv, svv


def offset_grid(surface: NurbsSurface, u: np.ndarray, v: np.ndarray, distance: float):
    """The offset surface ``P = S + d n`` (n the unit normal along ``S_u × S_v``, as OCCT's
    Geom_OffsetSurface defines it) and its partials ``P_u = S_u + d n_u``, ``P_v``, on the tensor
    grid: (nu, nv, 3) each. Where ``S_u × S_v`` vanishes (a pole) the offset is undefined and
    the values are not finite."""
    s, su, sv, suu, suv, svv = grid_second_derivatives(surface, u, v)
    normal = np.cross(su, sv)
    with np.errstate(invalid="ignore", divide="ignore"):
        length = np.linalg.norm(normal, axis=-1, keepdims=True)
        n = normal / length

        def along(dn: np.ndarray) -> np.ndarray:  # derivative of the unit normal from that of N
            return (dn - n * np.sum(n * dn, axis=-1, keepdims=True)) / length

        n_u = along(np.cross(suu, sv) + np.cross(su, suv))
        n_v = along(np.cross(suv, sv) + np.cross(su, svv))
    return s + distance * n, su + distance * n_u, sv + distance * n_v


@dataclass(frozen=True, slots=True)
class SurfaceFit:
    """A B-spline fitted to a surface that has no exact NURBS form.

    surface : the fit, over the same parameters as the true surface
    distance : bound on |fit − true| at equal parameters (the samples' maximum plus what their
        second differences allow between them, doubled)
    area : bound on the relative error of the area element |S_u × S_v|, likewise
    samples : the sample grid's size (nu, nv)
    """

    surface: NurbsSurface
    distance: float
    area: float
    samples: tuple[int, int]


def fit_knots(breaks: np.ndarray, multiplicity: np.ndarray, degree: int) -> np.ndarray:
    """The clamped knot vector of ``degree`` with the interior ``breaks`` at their
    ``multiplicity`` (each at most ``degree``)."""
    inner = np.repeat(breaks[1:-1], np.clip(multiplicity, 1, degree))
    return np.concatenate([np.full(degree + 1, breaks[0]), inner, np.full(degree + 1, breaks[-1])])


def greville(knots: np.ndarray, degree: int) -> np.ndarray:
    """The Greville abscissae (averages of ``degree`` consecutive interior knots): interpolation
    nodes that satisfy the Schoenberg-Whitney conditions for any knot vector."""
    c = np.cumsum(np.concatenate([[0.0], knots[1:]]))
    return (c[degree:len(knots) - 1] - c[:len(knots) - 1 - degree]) / degree


def _interpolant(points: np.ndarray, knots_u, knots_v, gu, gv, degree: int) -> NurbsSurface:
    """The B-spline of ``degree`` on ``knots_u × knots_v`` through ``points`` (nu, nv, 3) at the
    nodes ``gu × gv``: two dense solves, one per direction."""
    bu = design_matrix(knots_u, degree, gu, 0)[0]
    bv = design_matrix(knots_v, degree, gv, 0)[0]
    along_u = np.linalg.solve(bu, points.reshape(len(gu), -1)).reshape(points.shape)
    along_v = np.linalg.solve(bv, along_u.transpose(1, 0, 2).reshape(len(gv), -1)).reshape(len(gv), len(gu), 3)
    ctrl = along_v.transpose(1, 0, 2)
    return NurbsSurface.trusted(degree, degree, knots_u, knots_v, ctrl, np.ones(ctrl.shape[:2]))


PER_SPAN = 4  # error samples inside every span of the fit, in each direction


def _samples(breaks: np.ndarray) -> np.ndarray:
    """PER_SPAN equally spaced points inside every span and both ends."""
    t = ((np.arange(PER_SPAN) + 0.5) / PER_SPAN)[None, :]
    return np.concatenate([[breaks[0]], (breaks[:-1, None] + (breaks[1:] - breaks[:-1])[:, None] * t).ravel(),
                           [breaks[-1]]])


def _per_span(e: np.ndarray, axis: int) -> np.ndarray:
    """The largest sampled value in each span along ``axis`` (samples as :func:`_samples` lays them)."""
    e = np.moveaxis(e, axis, 0)[1:-1]
    return e.reshape(-1, PER_SPAN, *e.shape[1:]).reshape(e.shape[0] // PER_SPAN, -1).max(axis=1)


def _split(breaks: np.ndarray, mult: np.ndarray, worst: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """``breaks`` with every span whose error exceeds ``tol`` cut in two (a simple knot)."""
    cut = worst > tol
    mids = 0.5 * (breaks[:-1] + breaks[1:])[cut]
    values = np.concatenate([breaks, mids])
    mults = np.concatenate([[0], mult, [0], np.ones(mids.size, int)])
    order = np.argsort(values, kind="stable")
    return values[order], mults[order][1:-1]


def _between(e: np.ndarray, x: np.ndarray, axis: int) -> float:
    """Bound on how much more than at the samples ``e`` (…, samples along ``axis``, …) can reach
    between them: ``h² max|e''| / 8`` with e'' from second divided differences."""
    e = np.moveaxis(e, axis, 0)
    if e.shape[0] < 3:
        return 0.0
    h = np.diff(x)
    d1 = np.diff(e, axis=0) / h.reshape((-1,) + (1,) * (e.ndim - 1))
    mid = 0.5 * (h[1:] + h[:-1])
    d2 = np.diff(d1, axis=0) / mid.reshape((-1,) + (1,) * (e.ndim - 1))
    hmax = float(np.max(h))
    return hmax * hmax * float(np.max(np.abs(d2))) / 8


def fit_surface(evaluate: GridEvaluator, breaks_u: np.ndarray, breaks_v: np.ndarray, continuity_u: np.ndarray,
                continuity_v: np.ndarray, tol: float, *, area_tol: float = 1e-8, degree: int = 5,
                max_ctrl: int = 160) -> SurfaceFit | None:
    """A B-spline within ``tol`` of the surface ``evaluate`` gives (see the module docstring),
    and whose area element is within ``area_tol`` (relative), or the closest one reached once a
    direction would need more than ``max_ctrl`` control points. ``breaks_*``: the true surface's own piece boundaries over the range to fit;
    ``continuity_*``: its continuity order at the interior ones (kept by the fit's knot
    multiplicity there). Spans are refined where the error is: each round cuts in two the spans,
    in u and in v, whose sampled error exceeds ``tol``. None when the surface is not finite at
    some sample (a degenerate normal)."""
    best: SurfaceFit | None = None
    bu, bv = np.asarray(breaks_u, float), np.asarray(breaks_v, float)
    mu = degree - np.clip(np.asarray(continuity_u, int), 0, degree - 1)
    mv = degree - np.clip(np.asarray(continuity_v, int), 0, degree - 1)
    while True:
        ku, kv = fit_knots(bu, mu, degree), fit_knots(bv, mv, degree)
        if len(ku) - degree - 1 > max_ctrl or len(kv) - degree - 1 > max_ctrl:
            return best
        gu, gv = greville(ku, degree), greville(kv, degree)
        nodes = evaluate(gu, gv)[0]
        if not np.all(np.isfinite(nodes)):
            return best
        fit = _interpolant(nodes, ku, kv, gu, gv, degree)
        su, sv = _samples(bu), _samples(bv)
        p, pu, pv = evaluate(su, sv)
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(pu)) and np.all(np.isfinite(pv))):
            return best
        f, fu, fv = surface_grid_derivatives(fit, su, sv)
        e = np.linalg.norm(f - p, axis=-1)
        between_u, between_v = _between(f - p, su, 0), _between(f - p, sv, 1)
        distance = 2 * (float(e.max()) + between_u + between_v)
        jt = np.linalg.norm(np.cross(pu, pv), axis=-1)
        jf = np.linalg.norm(np.cross(fu, fv), axis=-1)
        if not float(jt.min()) > 0:
            return best
        rel = (jf - jt) / jt
        area = 2 * (float(np.abs(rel).max()) + _between(rel, su, 0) + _between(rel, sv, 1))
        here = SurfaceFit(fit, distance, area, (len(su), len(sv)))
        if best is None or here.distance < best.distance:
            best = here
        if distance <= tol and area <= area_tol:
            return best
        # the spans to cut: those whose samples (or, where the samples all pass, the widest) fail
        # in the direction(s) the error varies along (a surface straight in v needs no v knots)
        worst_u, worst_v = _per_span(e, 0), _per_span(e, 1)
        limit = min(tol, 0.25 * float(e.max())) if distance > tol else 0.25 * float(e.max())
        rough = max(between_u, between_v)
        nbu, nmu = _split(bu, mu, worst_u, limit) if between_u >= 0.05 * rough else (bu, mu)
        nbv, nmv = _split(bv, mv, worst_v, limit) if between_v >= 0.05 * rough else (bv, mv)
        if len(nbu) == len(bu) and len(nbv) == len(bv):
            return best
        bu, mu, bv, mv = nbu, nmu, nbv, nmv
