"""General volume integrals ∫_Ω f(x, y, z) dV by the 3D RIM with Gauss points along each radius
(paper eq. 45-46): what the RIM offers beyond the divergence theorem's fixed moments."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..errors import GeometryError
from ..quadrature import gauss_legendre
from ..quadrature.solid import integrate_faces
from ..brep import Solid
from .mass import solid_origin

RADIAL_POINTS = 12


@dataclass(frozen=True, slots=True)
class IntegralResult:
    """``value`` of the integral and its estimated absolute ``error``."""

    value: float
    error: float


def _radial_terms(f: Callable, origin: np.ndarray, n_radial: int):
    t, w = gauss_legendre(n_radial)

    def terms(x: np.ndarray, normal: np.ndarray) -> np.ndarray:  # x, normal (3, n)
        xn = x[0] * normal[0] + x[1] * normal[1] + x[2] * normal[2]
        pts = origin + t[None, :, None] * x.T[:, None, :]  # (n, m, 3)
        vals = np.asarray(f(pts[..., 0], pts[..., 1], pts[..., 2]), dtype=float)
        if vals.shape != pts.shape[:2]:
            vals = np.broadcast_to(vals, pts.shape[:2])
        if not np.all(np.isfinite(vals)):
            raise GeometryError("the integrand returned NaN or inf inside the solid's box")
        radial = vals @ (w * t * t)  # ∫₀¹ f(o + t x) t² dt
        return (xn * radial)[None, :]

    return terms


def integrate(
    solid: Solid,
    f: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
    *,
    radial_points: int = RADIAL_POINTS,
    gauss_points: int | None = None,
) -> IntegralResult:
    """∫_Ω f dV for a vectorised ``f(x, y, z)`` (arrays of equal shape in, same shape out).

    The RIM writes the volume integral as ∫_S (x·n) [∫₀¹ f(o + t x) t² dt] dS, with x measured
    from the RIM origin o (the centre of the solid's control box). The radial integral uses
    ``radial_points`` Gauss points (exact for polynomial f of degree ≤ 2·radial_points − 3).
    Note: for a solid that is not star-shaped about o, radial lines pass outside it, so f must be
    defined and smooth on the convex hull of the solid (true for any density field).

    The error estimate compares this rule with a higher one in both the surface and the radial
    direction.

    Parameters
    ----------
    solid : the solid
    f : the integrand, vectorised: ``f(x, y, z)`` with arrays of one shape, same shape out
    radial_points : Gauss points along each radius
    gauss_points : force this many points per span on the surface (default: chosen per block)

    Returns
    -------
    IntegralResult : ``value`` and its estimated absolute ``error``

    Raises
    ------
    GeometryError : ``f`` is not callable or returns NaN/inf inside the solid's box
    """
    if not callable(f):
        raise GeometryError("integrate needs a callable f(x, y, z)")
    if not (isinstance(radial_points, int) and 1 <= radial_points <= 200):
        raise GeometryError(f"radial_points must be an integer in 1..200, got {radial_points!r}")
    origin = solid_origin(solid)
    lo = integrate_faces(solid, origin, _radial_terms(f, origin, radial_points), gauss_points=gauss_points)
    hi_r = radial_points + max(4, radial_points // 2)
    hi = integrate_faces(solid, origin, _radial_terms(f, origin, hi_r), gauss_points=gauss_points)
    value = float(hi.value[0])
    error = float(abs(hi.value[0] - lo.value[0]) + lo.error[0] + hi.error[0])
    return IntegralResult(value, error)
