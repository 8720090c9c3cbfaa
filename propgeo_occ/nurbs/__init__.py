"""The NURBS core: knots, basis functions, curves, surfaces, exact constructors, knot insertion.
numpy only."""

from .basis import basis_funs, ders_basis_funs, design_matrix
from .construct import make_arc, make_circle, make_line
from .curve import NurbsCurve, curve_derivatives
from .insert import insert_knot_curve, insert_knot_surface
from .parammap import ArcParamMap
from .knots import breakpoints, find_spans, validate_knots
from .surface import NurbsSurface, surface_derivatives, surface_grid_derivatives

__all__ = [
    "ArcParamMap", "NurbsCurve", "NurbsSurface", "basis_funs", "breakpoints", "curve_derivatives",
    "ders_basis_funs", "design_matrix", "find_spans", "insert_knot_curve", "insert_knot_surface",
    "make_arc", "make_circle", "make_line", "surface_derivatives", "surface_grid_derivatives",
    "validate_knots",
]
