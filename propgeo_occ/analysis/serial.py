"""The JSON forms of mass properties that every report shares (one place, below the reports)."""

from __future__ import annotations

from ..properties import MassProperties


def mass_dict(p: MassProperties) -> dict:
    """The JSON form of mass properties in reports (the error estimates with them)."""
    return {"volume": p.volume, "area": p.area, "centroid": p.centroid.tolist(), "inertia": p.inertia.tolist(),
            "principal_moments": p.principal_moments.tolist(), "closing_area": p.closing_area,
            "error": p.error.to_dict(), "file_precision": p.file_precision.to_dict()}


def massive_dict(p: MassProperties) -> dict:
    """The same with the mass, the density and the inertia about the origin (a body or node with
    its material)."""
    return mass_dict(p) | {"mass": p.mass, "density": p.density, "inertia_origin": p.inertia_origin.tolist(),
                           "principal_axes": p.principal_axes.tolist()}
