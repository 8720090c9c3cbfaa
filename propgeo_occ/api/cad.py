"""What the public API accepts: our own solids and figures, or shapes straight from CAD code
(build123d, cadquery, OCP), converted in memory by :mod:`propgeo_occ.occ.shapes` (imported
only when such a shape comes in, so the core still imports with numpy and scipy alone)."""

from __future__ import annotations

from ..brep import Solid, TrimmedFace
from ..properties import IntegralResult, MassProperties, SurfaceProperties, combined
from ..properties.linear import LinearProperties
from ..properties.boundary import (BoundaryQuadrature, SurfaceIntegral, boundary_chunks, boundary_quadrature_of,
                                   surface_integral)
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


def _is_cad(x) -> bool:
    return not isinstance(x, (Solid, TrimmedFace, list, tuple)) and not _is_model(x)


def _is_model(x) -> bool:
    return hasattr(x, "solids") and hasattr(x, "bodies")  # a StepModel (occ/load), not imported here


def _empty(x) -> bool:
    """A CAD object with nothing in it (an empty compound): OCCT gives it zeros, and so do we."""
    if not _is_cad(x):
        return False
    from ..occ.shapes import is_empty

    return is_empty(x)


def mass_properties(x, density: float = 1.0, **options) -> MassProperties:
    """Exact mass properties of a solid or of the solids of a CAD object (see :func:`solids_of`;
    several solids are taken together). ``options``: those of
    :func:`propgeo_occ.properties.mass_properties` (gauss_points, rtol, closure_tol, refine).
    An empty compound has zeros (as OCCT gives); a shape that bounds no volume (a face, an open
    shell, edges) is a :class:`~propgeo_occ.errors.NoVolumeError` that names what gives its
    area or length instead. A CAD shape is converted once and its result kept with it: asked
    again (the same shape, density and options), it is not recomputed."""
    from ..properties import mass_properties as _mass
    from ..properties.mass import empty_mass_properties

    memo, key = None, None
    if _is_cad(x):
        if _empty(x):
            return empty_mass_properties(density)
        from ..occ.shapes import converted

        try:
            key = ("mass", float(density), tuple(sorted((k, _hashable(v)) for k, v in options.items())))
            memo = converted(x).memo
        except TypeError:  # an option that cannot be a key (an array origin): computed afresh
            memo = None
        if memo is not None and key in memo:
            return memo[key]
    parts = [_mass(s, density, **options) for s in solids_of(x)]
    out = parts[0] if len(parts) == 1 else combined(parts)
    if memo is not None:
        memo[key] = out
    return out


def _hashable(v):
    if isinstance(v, (list, tuple)):
        return tuple(_hashable(x) for x in v)
    hash(v)  # TypeError for what cannot be a key
    return v


def surface_properties(x, *, gauss_points: int | None = None) -> SurfaceProperties:
    """Area and area centroid of every face of ``x``: a TrimmedFace or faces, a Solid, a STEP
    model (its bodies' faces), or a build123d / cadquery / OCP face, shell, solid or compound.
    An empty compound has zeros (as OCCT gives); a shape without faces (edges, a wire) is a
    :class:`~propgeo_occ.errors.NoAreaError` naming :func:`linear_properties`."""
    from ..properties.surface import empty_surface, surface_properties as _surface

    if isinstance(x, TrimmedFace):
        faces: tuple[TrimmedFace, ...] = (x,)
    elif isinstance(x, Solid):
        faces = x.faces
    elif isinstance(x, (list, tuple)) and all(isinstance(f, TrimmedFace) for f in x):
        faces = tuple(x)
    elif isinstance(x, (list, tuple)):
        faces = tuple(f for item in x for f in ((item,) if isinstance(item, TrimmedFace) else
                                               item.faces if isinstance(item, Solid) else _cad_faces(item)))
    elif _is_model(x):
        faces = tuple(f for b in x.bodies for f in b.faces)
    else:  # a CAD shape: converted once, its properties kept with it (asked again, they are not recomputed)
        from ..occ.shapes import converted

        memo = converted(x).memo
        key = ("surface", gauss_points)
        if key not in memo:
            cad_faces = _cad_faces(x)
            memo[key] = _surface(cad_faces, gauss_points=gauss_points) if cad_faces else empty_surface()
        return memo[key]
    if not faces:
        return empty_surface()
    return _surface(faces, gauss_points=gauss_points)


def _cad_faces(x) -> tuple[TrimmedFace, ...]:
    from ..occ.shapes import faces_of

    return faces_of(x)


def linear_properties(x, *, rtol: float = 1e-14) -> LinearProperties:
    """Length and length centroid of the edges of a CAD object (an edge, a wire, a compound of
    edges; the edges of a face or a solid, each once), with error estimates; zeros for an empty
    compound. See :func:`propgeo_occ.properties.linear.linear_properties`."""
    from ..occ.shapes import curves_of
    from ..properties.linear import empty_linear, linear_properties as _linear

    curves = curves_of(x)
    return _linear(curves, rtol=rtol) if curves else empty_linear()


def integrate(x, f, **options) -> IntegralResult:
    """∫ f dV over a solid or the solids of a CAD object (see :func:`solids_of`); ``options``:
    those of :func:`propgeo_occ.properties.integrate`."""
    from ..properties import integrate as _integrate

    parts = [_integrate(s, f, **options) for s in solids_of(x)]
    return IntegralResult(sum(p.value for p in parts), sum(p.error for p in parts))


def section_properties(x, *, warping: bool = True, nu: float = 0.0, rtol: float | None = None) -> SectionProperties:
    """Section properties of a :class:`Section`, a :class:`PlaneFigure`, or a planar face of CAD
    code (a build123d Face or one-face Sketch, a cadquery Face, a ``TopoDS_Face``); with
    ``warping`` (default) also the torsion and shear properties (``j``, ``gamma``, ``x_se`` ...)
    for Poisson's ratio ``nu``, see :func:`propgeo_occ.sections.properties.section_properties`."""
    from ..sections.properties import section_properties as _section

    if not isinstance(x, (Section, PlaneFigure)):
        from ..occ.shapes import figure_of

        x = figure_of(x)
    return _section(x, warping=warping, nu=nu, rtol=rtol)


def _boundary_solids(x) -> list[Solid]:
    """What a boundary rule can be made of: a StepModel (its solids), a face, or anything
    :func:`solids_of` takes."""
    if isinstance(x, TrimmedFace):
        return [Solid((x,), x.name)]
    if hasattr(x, "solids") and hasattr(x, "bodies"):  # a StepModel (occ/load), not imported here
        solids = x.solids()
        if not solids:
            from ..errors import PropgeoError

            raise PropgeoError(f"{x.path}: no solid whose faces were all read")
        return solids
    return solids_of(x)


def _rule_options(x, rtol: float | None, closure: bool) -> dict:
    """rtol (default ``TOL.rtol``) and closure (never for a single face, which has no gaps to
    close) of the boundary rules."""
    from ..settings import TOL

    return {"rtol": TOL.rtol if rtol is None else rtol, "closure": closure and not isinstance(x, TrimmedFace)}


def boundary_quadrature(x, *, order: int | None = None, rtol: float | None = None,
                        closure: bool = True) -> BoundaryQuadrature:
    """Quadrature points, signed weights and unit outward normals on the exact trimmed faces of
    ``x`` (a STEP model from :func:`~propgeo_occ.load_step`, a Solid, a TrimmedFace, or a
    build123d / cadquery / OCP shape), with the face of each point and each face's area
    estimate. ``order``: a fixed Gauss rule per block; ``rtol``: the accuracy the solid's
    moments are refined to (default ``TOL.rtol``); ``closure``: include the pieces that close
    the gaps between faces (a single face never has them).
    See :class:`~propgeo_occ.properties.boundary.BoundaryQuadrature`."""
    return boundary_quadrature_of(_boundary_solids(x), order=order, **_rule_options(x, rtol, closure))


def boundary_quadrature_chunks(x, *, order: int | None = None, rtol: float | None = None, closure: bool = True):
    """:func:`boundary_quadrature`'s rule streamed in chunks (each a
    :class:`~propgeo_occ.properties.boundary.Rule` of at most some 130,000 points, with its
    points' faces), for files whose whole rule is too large to hold."""
    yield from boundary_chunks(_boundary_solids(x), order=order, **_rule_options(x, rtol, closure))


def integrate_surface(x, f, *, rtol: float | None = None, closure: bool = True) -> SurfaceIntegral:
    """∫ f dA over the boundary of ``x`` (what :func:`boundary_quadrature` takes), refined for f
    itself until its estimate reaches ``rtol`` (default ``TOL.rtol``); ``f(x)`` or ``f(x, n)``
    maps (n, 3) points (and unit outward normals) to (n,) or (n, ...) values (vector and tensor
    fields too). See :func:`~propgeo_occ.properties.boundary.surface_integral`."""
    return surface_integral(_boundary_solids(x), f, **_rule_options(x, rtol, closure))


def flux(x, field, *, rtol: float | None = None, closure: bool = True) -> SurfaceIntegral:
    """∫ F·n dA over the boundary of ``x`` (outward normal), refined for F itself;
    ``field`` maps (n, 3) points to (n, 3) vectors."""
    return surface_integral(_boundary_solids(x), field, flux=True, **_rule_options(x, rtol, closure))
