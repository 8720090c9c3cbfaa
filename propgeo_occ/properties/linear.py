"""Length properties of curves (the edges of a wire or of a compound): length and the centroid of
the length, with an error estimate.

The integrand ``|c'(t)|`` is not polynomial (a square root), so each Bezier span of every curve
is integrated by Gauss-Legendre with 16 and with 24 points; the 24-point value is kept and the
difference is its estimate. Spans whose estimate is above ``rtol`` of the total are bisected
(all curves together, vectorised over spans), up to ``max_bisect`` times.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import GeometryError
from ..nurbs import NurbsCurve
from ..nurbs.curve import curve_derivatives
from ..settings import EPS
from .mass import _dim

LOW, HIGH = 16, 24  # the Gauss pair per span


@dataclass(frozen=True, slots=True)
class LinearProperties:
    """``length`` and length ``centroid`` (3,) of a set of curves, with their estimated absolute
    errors. ``curves``: how many were integrated."""

    length: float = _dim(1)
    centroid: np.ndarray = _dim(1)
    length_error: float = _dim(1)
    centroid_error: np.ndarray = _dim(1)
    curves: int = _dim(None)

    def to_dict(self) -> dict:
        return {"length": self.length, "centroid": self.centroid.tolist(), "curves": self.curves,
                "error": {"length": self.length_error, "centroid": self.centroid_error.tolist()}}


def _rule(n: int, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre points (m, n) and weights (m, n) on the intervals [a, b] (m,)."""
    x, w = np.polynomial.legendre.leggauss(n)
    half = 0.5 * (b - a)[:, None]
    return 0.5 * (a + b)[:, None] + half * x[None, :], half * w[None, :]


def _sums(curves: list[NurbsCurve], owner: np.ndarray, a: np.ndarray, b: np.ndarray, n: int) -> np.ndarray:
    """(m, 4): ∫|c'| and ∫ c |c'| over each interval [a, b] of curve ``owner`` by n-point Gauss."""
    t, w = _rule(n, a, b)
    out = np.zeros((a.size, 4))
    for k in np.unique(owner):  # one evaluation per curve (a handful), over all its points
        sel = owner == k
        d = curve_derivatives(curves[k], t[sel].ravel(), 1)
        speed = np.linalg.norm(d[1], axis=1).reshape(t[sel].shape)
        out[sel, 0] = np.sum(w[sel] * speed, axis=1)
        out[sel, 1:] = np.einsum("mn,mnd->md", w[sel] * speed, d[0].reshape(*t[sel].shape, 3))
    return out


def linear_properties(curves: list[NurbsCurve] | tuple[NurbsCurve, ...], *, rtol: float = 1e-14,
                      max_bisect: int = 12) -> LinearProperties:
    """Length and length centroid of 3D NURBS curves (see the module docstring).

    Raises
    ------
    GeometryError : no curves, a curve that is not 3D, or a total length of zero
    """
    curves = list(curves)
    if not curves:
        raise GeometryError("no curves: nothing has a length")
    if any(c.dim != 3 for c in curves):
        raise GeometryError("linear properties take 3D curves")
    owner, a, b = [], [], []
    for k, c in enumerate(curves):  # the curves' Bezier spans (bookkeeping over curves)
        bp = c.breakpoints()
        owner.append(np.full(bp.size - 1, k))
        a.append(bp[:-1])
        b.append(bp[1:])
    own, lo, hi = np.concatenate(owner), np.concatenate(a), np.concatenate(b)
    done = np.zeros(4)
    err = np.zeros(4)
    for level in range(max_bisect + 1):
        high = _sums(curves, own, lo, hi, HIGH)
        diff = np.abs(high - _sums(curves, own, lo, hi, LOW))
        total = done + high.sum(axis=0)
        scale = np.array([abs(total[0])] * 4)
        scale[1:] = np.maximum(scale[1:], np.abs(total[1:]))
        bad = (diff > rtol * scale[None, :] / max(len(lo), 1)).any(axis=1)
        if level == max_bisect:
            bad[:] = False
        done += high[~bad].sum(axis=0)
        err += diff[~bad].sum(axis=0)
        if not bad.any():
            break
        mid = 0.5 * (lo[bad] + hi[bad])
        own, lo, hi = np.repeat(own[bad], 2), np.column_stack([lo[bad], mid]).ravel(), np.column_stack([mid, hi[bad]]).ravel()
    length = float(done[0])
    if not length > 0:
        raise GeometryError("the curves have no length")
    reach = max(float(np.abs(c.ctrl).max()) for c in curves)
    err = err + 16 * EPS * np.array([length, *(length * np.full(3, reach))])  # round-off of the sums
    centroid = done[1:] / length
    c_err = err[1:] / length + np.abs(done[1:]) * err[0] / length**2
    return LinearProperties(length, centroid, float(err[0]), c_err, len(curves))


def empty_linear() -> LinearProperties:
    """What an empty set of curves has: zeros (OCCT's value for an empty shape)."""
    return LinearProperties(0.0, np.zeros(3), 0.0, np.zeros(3), 0)
