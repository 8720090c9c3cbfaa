"""Surfaces that reach us without an exact NURBS form, converted with a measured error.

* An **offset** of a plane, cylinder, cone, sphere or torus is again one (OCCT's
  ``Geom_OffsetSurface.Surface()``, same parameters): converted exactly.
* An offset of any other surface (a B-spline: cadquery's ``interpPlate``, an offset face of
  BRepOffsetAPI) is fitted by our own B-spline (:mod:`propgeo_occ.nurbs.fit`) to the face's
  tolerance, before anything is integrated, with the true offset ``S + d n`` evaluated on our
  exact NURBS of its basis surface: vectorised, and measured against it.
* Anything else OCCT has to approximate for us (``GeomConvert_ApproxSurface``) is measured
  against OCCT's own evaluation of the true surface on a sample grid.

Each returns the distance bound and the relative area-element bound that enter the face's
estimate (:class:`~propgeo_occ.brep.TrimmedFace` ``approximated`` and ``approximated_area``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from OCP.Geom import Geom_OffsetSurface, Geom_RectangularTrimmedSurface
from OCP.GeomAbs import GeomAbs_C2
from OCP.GeomConvert import GeomConvert_ApproxSurface
from OCP.gp import gp_Pnt, gp_Vec

from ..errors import GeometryError
from ..nurbs import ArcParamMap, NurbsSurface
from ..nurbs.fit import fit_surface, offset_grid

SAMPLES = 24  # per direction, for what OCCT alone can evaluate (a Python loop of SAMPLES² calls)


@dataclass(frozen=True, slots=True)
class Converted:
    """A surface as NURBS over the face's bounds: its parameter maps, and how far it may be from
    the true surface (``distance``, a length; ``area``, the relative error of the area element);
    0.0 for both when it is exact. ``how`` says what was done, for the face's notes."""

    surface: NurbsSurface
    maps: tuple[ArcParamMap | None, ArcParamMap | None]
    distance: float = 0.0
    area: float = 0.0
    how: str = ""


def _continuity(knots: np.ndarray, degree: int) -> tuple[np.ndarray, np.ndarray]:
    """(breakpoints, continuity order at each interior one) of a knot vector."""
    values, counts = np.unique(knots, return_counts=True)
    return values, degree - counts[1:-1]


def _mapped(m: ArcParamMap | None, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return (x, np.ones_like(x)) if m is None else m.forward(x)


def offset_fit(basis: NurbsSurface, maps, distance: float, bounds, tol: float) -> Converted | None:
    """The offset by ``distance`` of ``basis`` (our exact NURBS of OCCT's basis surface, with its
    parameter maps), fitted over ``bounds`` in the face's parameters to ``tol``; None where the
    offset is undefined (a degenerate normal) or no fit was reached."""
    u0, u1, v0, v1 = bounds

    def evaluate(u: np.ndarray, v: np.ndarray):
        uu, du = _mapped(maps[0], u)
        vv, dv = _mapped(maps[1], v)
        p, pu, pv = offset_grid(basis, uu, vv, distance)
        return p, pu * du[:, None, None], pv * dv[None, :, None]

    breaks = []
    for k, (lo, hi, knots, degree) in enumerate(((u0, u1, basis.knots_u, basis.degree_u),
                                                 (v0, v1, basis.knots_v, basis.degree_v))):
        values, cont = _continuity(knots, degree)
        inner = values[1:-1]
        if maps[k] is not None:
            inner = maps[k].inverse(inner)
        margin = 1e-9 * (hi - lo)  # a knot a rounding away from an end is that end (no sliver span)
        keep = (inner > lo + margin) & (inner < hi - margin)
        # the offset is one order less smooth than its basis (its normal is)
        breaks.append((np.concatenate([[lo], inner[keep], [hi]]), np.maximum(cont[keep] - 1, 0)))
    fit = fit_surface(evaluate, breaks[0][0], breaks[1][0], breaks[0][1], breaks[1][1], tol)
    if fit is None:
        return None
    return Converted(fit.surface, (None, None), fit.distance, fit.area,
                     f"an offset surface fitted by a B-spline to {fit.distance:.2g} (area element {fit.area:.1e})")


def equivalent_offset(surface: Geom_OffsetSurface, bounds, size: float):
    """OCCT's exact equivalent of an offset surface (an offset plane, cylinder, cone, sphere or
    torus is one) when it keeps the parameters (checked at three points), else None."""
    eq = surface.Surface()
    if eq is None or isinstance(eq, Geom_OffsetSurface):
        return None
    u0, u1, v0, v1 = bounds
    for a, b in ((0.25, 0.3), (0.5, 0.7), (0.8, 0.15)):
        u, v = u0 + a * (u1 - u0), v0 + b * (v1 - v0)
        if surface.Value(u, v).Distance(eq.Value(u, v)) > 1e-12 * size:
            return None
    return eq


def _occt_grid(surface, u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points and first partials of an OCCT surface on a small grid (a loop of OCCT calls: only
    for surfaces nothing else can evaluate)."""
    p, pu, pv = (np.empty((len(u), len(v), 3)) for _ in range(3))
    pt, du, dv = gp_Pnt(), gp_Vec(), gp_Vec()
    for i, a in enumerate(u):
        for j, b in enumerate(v):
            surface.D1(float(a), float(b), pt, du, dv)
            p[i, j] = pt.X(), pt.Y(), pt.Z()
            pu[i, j] = du.X(), du.Y(), du.Z()
            pv[i, j] = dv.X(), dv.Y(), dv.Z()
    return p, pu, pv


def measured(true_surface, nurbs: NurbsSurface, maps, bounds) -> tuple[float, float]:
    """(distance, relative area-element error) of ``nurbs`` (with its maps) from the OCCT surface
    it approximates, over ``bounds``: sampled on a grid and bounded between the samples by their
    second differences (see :mod:`propgeo_occ.nurbs.fit`), doubled."""
    from ..nurbs.fit import _between

    u0, u1, v0, v1 = bounds
    t = (np.arange(SAMPLES) + 0.5) / SAMPLES
    u, v = u0 + (u1 - u0) * t, v0 + (v1 - v0) * t
    p, pu, pv = _occt_grid(true_surface, u, v)
    uu, du = _mapped(maps[0], u)
    vv, dv = _mapped(maps[1], v)
    f, fu, fv = nurbs.grid_derivatives(uu, vv)
    fu, fv = fu * du[:, None, None], fv * dv[None, :, None]
    e = f - p
    distance = 2 * (float(np.linalg.norm(e, axis=-1).max()) + _between(e, u, 0) + _between(e, v, 1))
    jt = np.linalg.norm(np.cross(pu, pv), axis=-1)
    jf = np.linalg.norm(np.cross(fu, fv), axis=-1)
    rel = (jf - jt) / np.maximum(jt, 1e-300)
    area = 2 * (float(np.abs(rel).max()) + _between(rel, u, 0) + _between(rel, v, 1))
    return distance, area


def approximated(surface, bounds, tol: float, nurbs_of) -> Converted:
    """OCCT's B-spline approximation of a surface we cannot convert (C2, degree ≤ 14, ≤ 400
    patches, to ``tol``), with its error measured against the true surface; ``nurbs_of`` turns
    OCCT's B-spline into ours."""
    u0, u1, v0, v1 = bounds
    trimmed = Geom_RectangularTrimmedSurface(surface, u0, u1, v0, v1)
    approx = GeomConvert_ApproxSurface(trimmed, tol, GeomAbs_C2, GeomAbs_C2, 14, 14, 400, 0)
    if not approx.HasResult():
        raise GeometryError(f"cannot represent a {type(surface).__name__} as NURBS")
    nurbs = nurbs_of(approx.Surface())
    distance, area = measured(surface, nurbs, (None, None), bounds)
    return Converted(nurbs, (None, None), max(distance, approx.MaxError()), area,
                     f"a {type(surface).__name__.removeprefix('Geom_')} approximated by OCCT to {distance:.2g} "
                     f"(area element {area:.1e})")
