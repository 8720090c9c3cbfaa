"""What the public API accepts: our own solids and figures, or shapes straight from CAD code
(build123d, cadquery, OCP), converted in memory by :mod:`propgeo_occ.occ.shapes` (imported
only when such a shape comes in, so the core still imports with numpy and scipy alone)."""

from __future__ import annotations

from ..brep import Solid
from ..properties import IntegralResult, MassProperties, combined
from ..sections import Section
from ..sections.figure import PlaneFigure
from ..sections.properties import SectionProperties


def solids_of(x) -> list[Solid]:
    """Our trimmed-NURBS solids of ``x``: a :class:`Solid` (as is), a build123d Part, Solid or
    Compound, a cadquery Workplane, Shape or Assembly, or an OCP ``TopoDS_Shape``, converted in
    memory by the STEP import's face conversion, with locations and assembly placements.

    Raises
    ------
    PropgeoError : ``x`` is none of these, has no solid, or a face of it cannot be converted
    """
    if isinstance(x, Solid):
        return [x]
    if isinstance(x, (list, tuple)):
        return [s for item in x for s in solids_of(item)]
    from ..occ.shapes import solids_of as _solids_of

    return _solids_of(x)


def mass_properties(x, density: float = 1.0, **options) -> MassProperties:
    """Exact mass properties of a solid or of the solids of a CAD object (see :func:`solids_of`;
    several solids are taken together). ``options``: those of
    :func:`propgeo_occ.properties.mass_properties` (gauss_points, rtol, closure_tol, refine)."""
    from ..properties import mass_properties as _mass

    parts = [_mass(s, density, **options) for s in solids_of(x)]
    return parts[0] if len(parts) == 1 else combined(parts)


def integrate(x, f, **options) -> IntegralResult:
    """∫ f dV over a solid or the solids of a CAD object (see :func:`solids_of`); ``options``:
    those of :func:`propgeo_occ.properties.integrate`."""
    from ..properties import integrate as _integrate

    parts = [_integrate(s, f, **options) for s in solids_of(x)]
    return IntegralResult(sum(p.value for p in parts), sum(p.error for p in parts))


def section_properties(x) -> SectionProperties:
    """Section properties of a :class:`Section`, a :class:`PlaneFigure`, or a planar face of CAD
    code (a build123d Face or one-face Sketch, a cadquery Face, a ``TopoDS_Face``)."""
    from ..sections.properties import section_properties as _section

    if isinstance(x, (Section, PlaneFigure)):
        return _section(x)
    from ..occ.shapes import figure_of

    return _section(figure_of(x))
