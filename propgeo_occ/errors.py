"""The error hierarchy: every problem a user can cause is one of these, with a message that says
what is wrong and where (segment 26, points P26-P27; face 3 of the solid)."""

from __future__ import annotations


class PropgeoError(ValueError):
    """Base of every error propgeo_occ raises on bad input or impossible geometry."""


class NurbsError(PropgeoError):
    """An invalid NURBS definition: knot vector, degree, control points or weights."""


class SectionError(PropgeoError):
    """A 2D section that cannot bound a region: bad arc radius, open loop, self-intersection ..."""


class GeometryError(PropgeoError):
    """A solid-building or integration request that makes no geometric sense."""
