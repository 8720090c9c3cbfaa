"""Many evaluations of one NURBS surface or curve at scattered parameters, through its rational
Bezier pieces (decomposed once) and the compiled kernels of :mod:`propgeo_occ.nurbs.kernels`.

For callers that evaluate the same surface or curve again and again at a few hundred points
(projections, refinements): each call costs a sorted search and one kernel pass, not the
O(p²) array passes of the basis recursion.
"""

from __future__ import annotations

import numpy as np

from .bezier import bezier_patches, bezier_spans
from .curve import NurbsCurve
from .kernels import patch_points, piece_points
from .surface import NurbsSurface


def _cell(breaks: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The Bezier piece holding each x, its local parameter in [0, 1] and the piece's width."""
    i = np.clip(np.searchsorted(breaks, x, side="right") - 1, 0, breaks.size - 2)
    h = breaks[i + 1] - breaks[i]
    return i, (x - breaks[i]) / h, h


class SurfacePoints:
    """``S(u, v)``, ``S_u``, ``S_v`` of a NURBS surface at scattered (u, v)."""

    def __init__(self, surface: NurbsSurface):
        pw, self.bu, self.bv = bezier_patches(surface)
        self.pw = np.ascontiguousarray(pw)
        self.mv = self.bv.size - 1

    def __call__(self, u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        u = np.asarray(u, float).ravel()
        v = np.asarray(v, float).ravel()
        iu, a, hu = _cell(self.bu, u)
        iv, b, hv = _cell(self.bv, v)
        h, ha, hb = patch_points(self.pw, iu * self.mv + iv, a, b)
        w = h[:, 3:]
        p = h[:, :3] / w
        return p, (ha[:, :3] - p * ha[:, 3:]) / (w * hu[:, None]), (hb[:, :3] - p * hb[:, 3:]) / (w * hv[:, None])


class CurvePoints:
    """``C(t)`` and ``C'(t)`` of a NURBS curve at scattered t."""

    def __init__(self, curve: NurbsCurve):
        w = curve.weights[:, None]
        pieces, self.breaks = bezier_spans(curve.knots, curve.degree, np.c_[curve.ctrl * w, w])
        self.pw = np.ascontiguousarray(pieces)
        self.dim = curve.ctrl.shape[1]

    def __call__(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t, float).ravel()
        i, s, h = _cell(self.breaks, t)
        c, dc = piece_points(self.pw, i, s)
        d = self.dim
        p = c[:, :d] / c[:, d:]
        return p, (dc[:, :d] - p * dc[:, d:]) / (c[:, d:] * h[:, None])
