"""Tensor-product NURBS surfaces: immutable data plus vectorised evaluation (A4.4, first
derivatives), on tensor grids (design matrices) or at scattered (u, v) pairs (gathered basis)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import NurbsError
from .basis import ders_basis_funs, sparse_design_matrices
from .curve import _frozen
from .knots import breakpoints, find_spans, validate_knots


@dataclass(frozen=True, slots=True, eq=False)
class NurbsSurface:
    """A NURBS surface ``S(u, v)`` in 3D.

    Attributes
    ----------
    degree_u, degree_v : int
    knots_u : (nu + degree_u + 1,) float
    knots_v : (nv + degree_v + 1,) float
    ctrl : (nu, nv, 3) float, Euclidean control points
    weights : (nu, nv) float, all > 0
    """

    degree_u: int
    degree_v: int
    knots_u: np.ndarray
    knots_v: np.ndarray
    ctrl: np.ndarray
    weights: np.ndarray

    def __post_init__(self) -> None:
        ctrl = np.asarray(self.ctrl, dtype=np.float64)
        if ctrl.ndim != 3 or ctrl.shape[2] != 3:
            raise NurbsError(f"surface control net must be (nu, nv, 3), got {ctrl.shape}")
        weights = np.asarray(self.weights, dtype=np.float64)
        if weights.shape != ctrl.shape[:2]:
            raise NurbsError(f"weights {weights.shape} do not match control net {ctrl.shape[:2]}")
        if not (np.all(np.isfinite(ctrl)) and np.all(np.isfinite(weights))):
            raise NurbsError("surface control points or weights contain NaN or inf")
        if np.any(weights <= 0):
            raise NurbsError("surface weights must be positive")
        ku = validate_knots(self.knots_u, int(self.degree_u), ctrl.shape[0])
        kv = validate_knots(self.knots_v, int(self.degree_v), ctrl.shape[1])
        object.__setattr__(self, "degree_u", int(self.degree_u))
        object.__setattr__(self, "degree_v", int(self.degree_v))
        object.__setattr__(self, "knots_u", _frozen(ku))
        object.__setattr__(self, "knots_v", _frozen(kv))
        object.__setattr__(self, "ctrl", _frozen(ctrl))
        object.__setattr__(self, "weights", _frozen(weights))

    @classmethod
    def trusted(cls, degree_u: int, degree_v: int, knots_u, knots_v, ctrl, weights) -> "NurbsSurface":
        """A surface from data valid by construction (OCCT's B-spline surfaces, affine images and
        transposes of a valid surface; see :meth:`NurbsCurve.trusted`): shapes and finiteness
        checked only."""
        ku, kv, ctrl, weights = _frozen(knots_u), _frozen(knots_v), _frozen(ctrl), _frozen(weights)
        if ctrl.ndim != 3 or ctrl.shape[2] != 3 or weights.shape != ctrl.shape[:2] \
                or ku.size != ctrl.shape[0] + int(degree_u) + 1 or kv.size != ctrl.shape[1] + int(degree_v) + 1 \
                or not (1 <= int(degree_u) < ctrl.shape[0] and 1 <= int(degree_v) < ctrl.shape[1]):
            raise NurbsError(f"inconsistent surface data: {ku.size} × {kv.size} knots, control net {ctrl.shape}, "
                             f"weights {weights.shape}, degrees {degree_u}, {degree_v}")
        if not (np.isfinite(ctrl).all() and np.isfinite(weights).all() and np.isfinite(ku).all() and np.isfinite(kv).all()):
            raise NurbsError("surface control points, weights or knots contain NaN or inf")
        out = object.__new__(cls)
        for name, value in (("degree_u", int(degree_u)), ("degree_v", int(degree_v)), ("knots_u", ku), ("knots_v", kv),
                            ("ctrl", ctrl), ("weights", weights)):
            object.__setattr__(out, name, value)
        return out

    @property
    def domain(self) -> tuple[tuple[float, float], tuple[float, float]]:
        pu, pv = self.degree_u, self.degree_v
        return (
            (float(self.knots_u[pu]), float(self.knots_u[-pu - 1])),
            (float(self.knots_v[pv]), float(self.knots_v[-pv - 1])),
        )

    @property
    def is_rational(self) -> bool:
        return bool(np.ptp(self.weights) > 1e-14 * self.weights.max())

    def rational_in(self, direction: int) -> bool:
        """True when the weights vary along ``direction`` (0 = u, 1 = v)."""
        w = self.weights if direction == 0 else self.weights.T
        return bool(np.max(np.ptp(w, axis=0)) > 1e-14 * self.weights.max())

    def breakpoints_u(self) -> np.ndarray:
        return breakpoints(self.knots_u, self.degree_u)

    def breakpoints_v(self) -> np.ndarray:
        return breakpoints(self.knots_v, self.degree_v)

    def points(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Scattered pairs: (n,), (n,) → (n, 3)."""
        return surface_points(self, u, v)

    def derivatives(self, u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Scattered pairs → points, S_u, S_v, each (n, 3)."""
        d = surface_derivatives(self, u, v)
        return d[0], d[1], d[2]

    def grid_derivatives(self, u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Tensor grid: (nu,), (nv,) → points, S_u, S_v, each (nu, nv, 3)."""
        return surface_grid_derivatives(self, u, v)

    def transformed(self, matrix: np.ndarray, offset: np.ndarray) -> "NurbsSurface":
        """The surface under ``x -> matrix @ x + offset`` (exact)."""
        ctrl = self.ctrl @ np.asarray(matrix, dtype=np.float64).T + np.asarray(offset, dtype=np.float64)
        return NurbsSurface.trusted(self.degree_u, self.degree_v, self.knots_u, self.knots_v, ctrl, self.weights)


def _homogeneous(surface: NurbsSurface) -> np.ndarray:
    """(nu, nv, 4) control net ``(w x, w y, w z, w)``."""
    w = surface.weights[..., None]
    return np.concatenate([surface.ctrl * w, w], axis=-1)


def _divide(h: np.ndarray, hu: np.ndarray, hv: np.ndarray):
    """Homogeneous point and partials (..., 4) → Euclidean point and first partials (A4.4)."""
    w = h[..., 3:]
    pt = h[..., :3] / w
    su = (hu[..., :3] - hu[..., 3:] * pt) / w
    sv = (hv[..., :3] - hv[..., 3:] * pt) / w
    return pt, su, sv


def _local(surface: NurbsSurface, u: np.ndarray, v: np.ndarray, n_ders: int):
    """The basis functions (and derivatives up to ``n_ders``) at scattered (u, v) pairs and the
    homogeneous control points they weigh: (n_ders+1, n, pu+1), (n_ders+1, n, pv+1), (n, pu+1, pv+1, 4)."""
    u = np.asarray(u, dtype=np.float64).ravel()
    v = np.asarray(v, dtype=np.float64).ravel()
    pu, pv = surface.degree_u, surface.degree_v
    su = find_spans(surface.knots_u, pu, u)
    sv = find_spans(surface.knots_v, pv, v)
    bu = ders_basis_funs(surface.knots_u, pu, su, u, n_ders)
    bv = ders_basis_funs(surface.knots_v, pv, sv, v, n_ders)
    iu = su[:, None] - pu + np.arange(pu + 1)[None, :]
    iv = sv[:, None] - pv + np.arange(pv + 1)[None, :]
    return bu, bv, _homogeneous(surface)[iu[:, :, None], iv[:, None, :]]


def surface_points(surface: NurbsSurface, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Points only at scattered (u, v) pairs: (n,), (n,) → (n, 3) (A4.3, vectorised; the
    basis functions without their derivatives, v contracted first as in :func:`surface_derivatives`,
    so the points are the same to the bit)."""
    bu, bv, net = _local(surface, u, v, 0)
    along_v = np.matmul(bv[0][:, None, None, :], net)[:, :, 0, :]  # (n, pu+1, 4)
    h = np.matmul(bu[0][:, None, :], along_v)[:, 0]
    return h[:, :3] / h[:, 3:]


def surface_derivatives(surface: NurbsSurface, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Point and first partials at scattered (u, v) pairs (A4.4 with k = 1), vectorised.

    Parameters
    ----------
    u, v : (n,) float
    Returns
    -------
    (3, n, 3) float: ``S``, ``S_u``, ``S_v``
    """
    bu, bv, net = _local(surface, u, v, 1)  # (2, n, pu+1), (2, n, pv+1), (n, pu+1, pv+1, 4)
    # contract v first (value and derivative), then u: two passes over the gathered nets
    along_v = np.matmul(bv[:, :, None, None, :], net[None])[:, :, :, 0, :]  # (2, n, pu+1, 4)
    h = np.matmul(bu[0][:, None, :], along_v[0])[:, 0]
    hu = np.matmul(bu[1][:, None, :], along_v[0])[:, 0]
    hv = np.matmul(bu[0][:, None, :], along_v[1])[:, 0]
    return np.stack(_divide(h, hu, hv))


def surface_grid_derivatives(surface: NurbsSurface, u: np.ndarray, v: np.ndarray):
    """Point and first partials on the tensor grid ``u × v`` through (sparse) design matrices:
    ``S^w = B_u · P^w · B_vᵀ``, contracted one direction at a time (splipy's form).

    Returns three (nu, nv, 3) arrays: ``S``, ``S_u``, ``S_v``.
    """
    bu = sparse_design_matrices(surface.knots_u, surface.degree_u, u, 1)
    bv = sparse_design_matrices(surface.knots_v, surface.degree_v, v, 1)
    net = _homogeneous(surface)  # (ncu, ncv, 4)
    ncu, ncv, _ = net.shape
    nu, nv = len(u), len(v)
    flat = net.reshape(ncu, ncv * 4)
    left = [(b @ flat).reshape(nu, ncv, 4).transpose(1, 0, 2).reshape(ncv, nu * 4) for b in bu]  # (ncv, nu·4)

    def along_v(b, m):
        return (b @ m).reshape(nv, nu, 4).transpose(1, 0, 2)

    return _divide(along_v(bv[0], left[0]), along_v(bv[0], left[1]), along_v(bv[1], left[0]))


def affine_map(surface: NurbsSurface, rtol: float = 1e-14) -> tuple[np.ndarray, np.ndarray] | None:
    """``(o, A)`` with ``S(u, v) = o + A @ (u, v)`` when the surface is a plane patch (one
    bilinear span, equal weights, a parallelogram net to ``rtol``), else None."""
    s = surface
    if s.degree_u != 1 or s.degree_v != 1 or s.weights.shape != (2, 2) or s.is_rational:
        return None
    p = s.ctrl
    if np.linalg.norm(p[1, 1] - p[1, 0] - p[0, 1] + p[0, 0]) > rtol * np.linalg.norm(p[1, 1] - p[0, 0]):
        return None
    (u0, u1), (v0, v1) = s.domain
    a = np.column_stack([(p[1, 0] - p[0, 0]) / (u1 - u0), (p[0, 1] - p[0, 0]) / (v1 - v0)])
    return p[0, 0] - u0 * a[:, 0] - v0 * a[:, 1], a
