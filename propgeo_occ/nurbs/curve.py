"""NURBS curves in 2D or 3D: immutable data plus vectorised evaluation (A4.1, A4.2)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import NurbsError
from .basis import ders_basis_funs
from .knots import breakpoints, find_spans, validate_knots


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=np.float64)
    a.flags.writeable = False
    return a


@dataclass(frozen=True, slots=True, eq=False)
class NurbsCurve:
    """A NURBS curve ``C(u) = sum N_i(u) w_i P_i / sum N_i(u) w_i``.

    Attributes
    ----------
    degree : int
    knots : (n + degree + 1,) float
    ctrl : (n, dim) float, Euclidean control points (not pre-multiplied by the weights)
    weights : (n,) float, all > 0
    """

    degree: int
    knots: np.ndarray
    ctrl: np.ndarray
    weights: np.ndarray

    def __post_init__(self) -> None:
        ctrl = np.asarray(self.ctrl, dtype=np.float64)
        if ctrl.ndim != 2 or ctrl.shape[1] not in (2, 3):
            raise NurbsError(f"curve control points must be (n, 2) or (n, 3), got {ctrl.shape}")
        weights = np.asarray(self.weights, dtype=np.float64).ravel()
        if weights.size != ctrl.shape[0]:
            raise NurbsError(f"{weights.size} weights for {ctrl.shape[0]} control points")
        if not (np.all(np.isfinite(ctrl)) and np.all(np.isfinite(weights))):
            raise NurbsError("curve control points or weights contain NaN or inf")
        if np.any(weights <= 0):
            raise NurbsError("curve weights must be positive")
        knots = validate_knots(self.knots, int(self.degree), ctrl.shape[0])
        object.__setattr__(self, "degree", int(self.degree))
        object.__setattr__(self, "knots", _frozen(knots))
        object.__setattr__(self, "ctrl", _frozen(ctrl))
        object.__setattr__(self, "weights", _frozen(weights))

    @classmethod
    def trusted(cls, degree: int, knots, ctrl, weights) -> "NurbsCurve":
        """A curve from data that are valid by construction: OCCT's B-splines (its constructors
        check what :func:`~propgeo_occ.nurbs.knots.validate_knots` would: non-decreasing knots,
        multiplicities, their count, positive weights) and affine images of a valid curve. Only
        the shapes and finiteness are checked (some 5 µs, against 40-60 µs for the full checks
        on each of the thousands of p-curves of a file)."""
        knots, ctrl, weights = _frozen(knots), _frozen(ctrl), _frozen(np.ravel(weights))
        if ctrl.ndim != 2 or ctrl.shape[1] not in (2, 3) or weights.size != ctrl.shape[0] \
                or knots.size != ctrl.shape[0] + int(degree) + 1 or not 1 <= int(degree) < ctrl.shape[0]:
            raise NurbsError(f"inconsistent curve data: {knots.size} knots, control points {ctrl.shape}, "
                             f"{weights.size} weights, degree {degree}")
        if not (np.isfinite(ctrl).all() and np.isfinite(weights).all() and np.isfinite(knots).all()):
            raise NurbsError("curve control points, weights or knots contain NaN or inf")
        out = object.__new__(cls)
        object.__setattr__(out, "degree", int(degree))
        object.__setattr__(out, "knots", knots)
        object.__setattr__(out, "ctrl", ctrl)
        object.__setattr__(out, "weights", weights)
        return out

    @property
    def dim(self) -> int:
        return self.ctrl.shape[1]

    @property
    def domain(self) -> tuple[float, float]:
        return float(self.knots[self.degree]), float(self.knots[-self.degree - 1])

    @property
    def is_rational(self) -> bool:
        return bool(np.ptp(self.weights) > 1e-14 * self.weights.max())

    def breakpoints(self) -> np.ndarray:
        """Distinct knots in the domain: (n_spans + 1,) float."""
        return breakpoints(self.knots, self.degree)

    def points(self, u: np.ndarray) -> np.ndarray:
        """(n,) parameters → (n, dim) points."""
        return curve_derivatives(self, u, 0)[0]

    def derivatives(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(n,) parameters → points and first derivatives, each (n, dim)."""
        d = curve_derivatives(self, u, 1)
        return d[0], d[1]

    def transformed(self, matrix: np.ndarray, offset: np.ndarray) -> "NurbsCurve":
        """The curve under ``x -> matrix @ x + offset`` (exact: affine maps act on control points)."""
        matrix = np.asarray(matrix, dtype=np.float64)
        ctrl = self.ctrl @ matrix.T + np.asarray(offset, dtype=np.float64)
        return NurbsCurve.trusted(self.degree, self.knots, ctrl, self.weights)

    def reversed(self) -> "NurbsCurve":
        """The same point set traversed the other way, on the mirrored parameter range."""
        a, b = self.knots[0], self.knots[-1]
        knots = (a + b) - self.knots[::-1]
        if np.count_nonzero(np.diff(knots) == 0) == np.count_nonzero(np.diff(self.knots) == 0):  # no knots merged by rounding
            return NurbsCurve.trusted(self.degree, knots, self.ctrl[::-1], self.weights[::-1])
        return NurbsCurve(self.degree, knots, self.ctrl[::-1], self.weights[::-1])


def curve_derivatives(curve: NurbsCurve, u: np.ndarray, n_ders: int = 1) -> np.ndarray:
    """Points and derivatives of a NURBS curve (A4.2, rational quotient rule), vectorised.

    Parameters
    ----------
    u : (n,) float
    n_ders : 0 or 1 (or more: the general Leibniz recursion of A4.2 is used)
    Returns
    -------
    (n_ders+1, n, dim) float
    """
    u = np.asarray(u, dtype=np.float64).ravel()
    p = curve.degree
    spans = find_spans(curve.knots, p, u)
    ders = ders_basis_funs(curve.knots, p, spans, u, n_ders)  # (k, n, p+1)
    idx = spans[:, None] - p + np.arange(p + 1)[None, :]  # (n, p+1)
    w = curve.weights[idx]  # (n, p+1)
    pw = curve.ctrl[idx] * w[..., None]  # (n, p+1, dim)
    a_ders = np.einsum("kij,ijd->kid", ders, pw)  # homogeneous numerator derivatives
    w_ders = np.einsum("kij,ij->ki", ders, w)
    return rational_quotient(a_ders, w_ders)


def rational_quotient(a_ders: np.ndarray, w_ders: np.ndarray) -> np.ndarray:
    """Derivatives of ``A(u)/w(u)`` from those of ``A`` and ``w`` (A4.2).

    a_ders : (k+1, n, dim), w_ders : (k+1, n) → (k+1, n, dim)
    """
    from math import comb

    out = np.empty_like(a_ders)
    w0 = w_ders[0][:, None]
    for k in range(a_ders.shape[0]):
        v = a_ders[k].copy()
        for i in range(1, k + 1):
            v -= comb(k, i) * w_ders[i][:, None] * out[k - i]
        out[k] = v / w0
    return out
