"""Trimmed faces whose surface is only piecewise smooth: the trimming pieces must be split at
the surface's knot lines and every cell integrated on its own patch."""

import math

import numpy as np
import pytest

import propgeo_occ.quadrature.cells as cells
from propgeo_occ.nurbs import NurbsSurface, design_matrix, make_circle
from propgeo_occ.quadrature import gauss_legendre, integrate_faces
from propgeo_occ.brep import Solid, TrimmedFace

KU = np.array([0, 0, 0, 0.3, 0.55, 1, 1, 1.0])
XS = np.array([0.0, 0.05, 0.5, 0.8, 1.0])  # x(u): piecewise quadratic, only C1 at the knots
UC, VC, RHO = 0.45, 0.5, 0.3


def _face() -> TrimmedFace:
    ctrl = np.zeros((5, 2, 3))
    ctrl[:, :, 0] = XS[:, None]
    ctrl[:, 1, 1] = 1.0
    surf = NurbsSurface(2, 1, KU, np.array([0, 0, 1, 1.0]), ctrl, np.ones((5, 2)))
    return TrimmedFace(surf, ((make_circle(np.array([UC, VC]), RHO),),))


def _area_terms(x, n):
    return np.linalg.norm(n, axis=0)[None, :]


def _reference() -> float:
    """Area of the image of the disc: ∫ x'(u) · 2√(ρ² − (u − uc)²) du with u = uc + ρ sin θ,
    split at the knots, 60-point Gauss per smooth piece."""
    breaks = [-math.pi / 2] + sorted(math.asin((k - UC) / RHO) for k in (0.3, 0.55)) + [math.pi / 2]
    x, w = gauss_legendre(60)
    total = 0.0
    for a, b in zip(breaks[:-1], breaks[1:]):
        th = a + (b - a) * x
        dx = design_matrix(KU, 2, UC + RHO * np.sin(th), 1)[1] @ XS
        total += np.sum((b - a) * w * dx * 2 * RHO * RHO * np.cos(th) ** 2)
    return total


def _area(face) -> float:
    return float(integrate_faces(Solid((face,)), np.zeros(3), _area_terms).value[0])


def test_trimmed_piecewise_surface_is_exact():
    assert _area(_face()) == pytest.approx(_reference(), rel=1e-13)


def test_without_boundary_split_the_error_is_visible(monkeypatch):
    monkeypatch.setattr(cells, "_crossings", lambda pw, face, grids: (np.zeros(0, int), np.zeros(0)))
    assert abs(_area(_face()) - _reference()) / _reference() > 1e-8


def test_without_cells_the_error_is_visible(monkeypatch):
    """One strip for the whole face: the horizontal segments then cross the C1 knot lines."""
    original = cells._grids
    monkeypatch.setattr(cells, "_grids", lambda lo, hi, knots, tol: original(lo, hi, [k[:0] for k in knots], tol))
    assert abs(_area(_face()) - _reference()) / _reference() > 1e-8


def test_knot_crossings_are_found_to_round_off():
    from propgeo_occ.nurbs.bezier import bezier_segments

    circle = make_circle(np.array([UC, VC]), RHO)
    pw, breaks = bezier_segments(circle)
    rows, t = cells.piece_crossings(pw, np.array([0.3, 0.55]), np.array([0.6]))
    assert t.size == 6
    pts = circle.points(breaks[rows] + t * np.diff(breaks)[rows])
    hits = np.minimum.reduce([np.abs(pts[:, 0] - 0.3), np.abs(pts[:, 0] - 0.55), np.abs(pts[:, 1] - 0.6)])
    assert hits.max() < 1e-15
