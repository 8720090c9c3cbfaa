"""OCCT-side facts about an imported shape: validity, tolerances, size, surface properties."""

from __future__ import annotations

from .bounds import shape_diagonal


def shape_checks(shape, tolerance_dominated: float) -> tuple[list[str], float]:
    """Diagnostics (BRepCheck validity; tolerances above ``tolerance_dominated`` of the box
    diagonal) and the box diagonal."""
    from OCP.BRepCheck import BRepCheck_Analyzer
    from OCP.ShapeAnalysis import ShapeAnalysis_ShapeTolerance

    notes = []
    size = shape_diagonal(shape)
    if not BRepCheck_Analyzer(shape).IsValid():
        notes.append("OCCT's BRepCheck finds the shape invalid")
    tol = ShapeAnalysis_ShapeTolerance().Tolerance(shape, 1)
    if tol > tolerance_dominated * size:
        notes.append(
            f"tolerance-dominated: edge/vertex tolerance {tol:.3g} is {tol / size:.1e} of the box diagonal; "
            "p-curves (which we and BRepGProp follow) and 3D edges may disagree"
        )
    return notes, size


def occ_surface_properties(shape, eps: float) -> tuple[float, list[float]]:
    """OCCT's adaptive area and area centroid of a set of faces."""
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    g = GProp_GProps()
    BRepGProp.SurfaceProperties_s(shape, g, eps)
    c = g.CentreOfMass()
    return g.Mass(), [c.X(), c.Y(), c.Z()]
