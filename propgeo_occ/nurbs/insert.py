"""Knot insertion (The NURBS Book A5.1) for curves and surfaces; exact, changes no geometry."""

from __future__ import annotations

import numpy as np

from ..errors import NurbsError
from .curve import NurbsCurve
from .knots import find_spans
from .surface import NurbsSurface


def insert_knot_homogeneous(
    knots: np.ndarray, degree: int, pw: np.ndarray, u: float, times: int = 1, *, allow_ends: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """Insert ``u`` ``times`` times into a homogeneous control array (A5.1).

    Parameters
    ----------
    pw : (n, m) float, homogeneous control points along the insertion direction; the m columns
        are carried along together (all coordinates of a curve, or all columns of a surface net).
    allow_ends : accept ``u`` at an end of the parameter range (to clamp an unclamped vector).
    Returns
    -------
    new knots (n + times + degree + 1,), new control array (n + times, m)
    """
    p = degree
    n = pw.shape[0]
    lo, hi = knots[p], knots[n]
    inside = lo <= u <= hi if allow_ends else lo < u < hi
    if not inside:
        raise NurbsError(f"knot {u} lies outside the open parameter range ({lo}, {hi})")
    if allow_ends:  # the span with knots[k] <= u < knots[k+1], without clipping to the range
        k = int(np.searchsorted(knots, u, side="right")) - 1
    else:
        k = int(find_spans(knots, p, np.array([u]))[0])
    s = int(np.sum(knots == u))
    if times < 1 or s + times > p:
        raise NurbsError(f"inserting {u} {times} time(s) would exceed multiplicity {p} (has {s})")
    r = times
    q = np.empty((n + r, pw.shape[1]))
    q[: k - p + 1] = pw[: k - p + 1]
    q[k - s + r :] = pw[k - s :]
    rw = pw[k - p : k - s + 1].copy()
    L = k - p
    for j in range(1, r + 1):  # O(p^2) iterations, each over all columns at once
        L = k - p + j
        i = np.arange(p - j - s + 1)
        alpha = ((u - knots[L + i]) / (knots[i + k + 1] - knots[L + i]))[:, None]
        rw[: p - j - s + 1] = alpha * rw[1 : p - j - s + 2] + (1 - alpha) * rw[: p - j - s + 1]
        q[L] = rw[0]
        q[k + r - j - s] = rw[p - j - s]
    q[L + 1 : k - s] = rw[1 : k - s - L]
    new_knots = np.concatenate([knots[: k + 1], np.full(r, u), knots[k + 1 :]])
    return new_knots, q


def insert_knot_curve(curve: NurbsCurve, u: float, times: int = 1) -> NurbsCurve:
    """The same curve with knot ``u`` inserted ``times`` times."""
    pw = np.column_stack([curve.ctrl * curve.weights[:, None], curve.weights])
    knots, q = insert_knot_homogeneous(curve.knots, curve.degree, pw, u, times)
    w = q[:, -1]
    return NurbsCurve(curve.degree, knots, q[:, :-1] / w[:, None], w)


def insert_knot_surface(surface: NurbsSurface, u: float, direction: int, times: int = 1) -> NurbsSurface:
    """The same surface with knot ``u`` inserted in ``direction`` (0 = u, 1 = v)."""
    w = surface.weights[..., None]
    net = np.concatenate([surface.ctrl * w, w], axis=-1)  # (nu, nv, 4)
    if direction == 1:
        net = net.transpose(1, 0, 2)
    knots, degree = (surface.knots_u, surface.degree_u) if direction == 0 else (surface.knots_v, surface.degree_v)
    n, m, _ = net.shape
    new_knots, q = insert_knot_homogeneous(knots, degree, net.reshape(n, m * 4), u, times)
    q = q.reshape(n + times, m, 4)
    if direction == 1:
        q = q.transpose(1, 0, 2)
    ctrl, weights = q[..., :3] / q[..., 3:], q[..., 3]
    if direction == 0:
        return NurbsSurface(surface.degree_u, surface.degree_v, new_knots, surface.knots_v, ctrl, weights)
    return NurbsSurface(surface.degree_u, surface.degree_v, surface.knots_u, new_knots, ctrl, weights)
