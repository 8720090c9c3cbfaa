"""The 2D RIM on trimmed faces whose surface is only piecewise smooth: the outer boundary and
the radial lines must both be split at the surface's knot lines."""

import math

import numpy as np
import pytest

import propgeo_occ.quadrature.faces as faces
from propgeo_occ.nurbs import NurbsSurface, design_matrix, make_circle
from propgeo_occ.quadrature import gauss_legendre
from propgeo_occ.solids import TrimmedFace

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
    return np.linalg.norm(n, axis=1)[None, :]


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
    val, _ = faces.face_sums(face, np.zeros(3), _area_terms, faces.default_rule(face))
    return float(val[0])


def test_trimmed_piecewise_surface_is_exact():
    assert _area(_face()) == pytest.approx(_reference(), rel=1e-13)


def test_without_boundary_split_the_error_is_visible(monkeypatch):
    monkeypatch.setattr(faces, "piece_crossings", lambda pw, ku, kv: (np.zeros(0, int), np.zeros(0)))
    assert abs(_area(_face()) - _reference()) / _reference() > 1e-8


def test_without_radial_split_the_error_is_visible(monkeypatch):
    original = faces.radial_breaks
    monkeypatch.setattr(faces, "radial_breaks", lambda o, p, ku, kv: original(o, p, ku[:0], kv[:0]))
    assert abs(_area(_face()) - _reference()) / _reference() > 1e-8


def test_knot_crossings_are_found_to_round_off():
    circle = make_circle(np.array([UC, VC]), RHO)
    t = faces.knot_crossings(circle, np.array([0.3, 0.55]), np.array([0.6]))
    assert t.size == 6
    pts = circle.points(t)
    hits = np.minimum.reduce([np.abs(pts[:, 0] - 0.3), np.abs(pts[:, 0] - 0.55), np.abs(pts[:, 1] - 0.6)])
    assert hits.max() < 1e-15
