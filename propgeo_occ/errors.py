"""The error hierarchy: every problem a user can cause is one of these, with a message that says
what is wrong and where (segment 26, points P26-P27; face 3 of the solid)."""

from __future__ import annotations


class PropgeoError(ValueError):
    """Base of every error propgeo_occ raises on bad input or impossible geometry."""


class NurbsError(PropgeoError):
    """An invalid NURBS definition: knot vector, degree, control points or weights."""


class SectionError(PropgeoError):
    """A 2D section that cannot bound a region: bad arc radius, open loop, self-intersection ..."""


class StepReadError(PropgeoError):
    """A STEP file could not be read (missing, unreadable, truncated, bad numbers, no shape)."""


class StepWriteError(PropgeoError):
    """OCCT could not transfer or write a shape to STEP."""


class GeometryError(PropgeoError):
    """A solid-building or integration request that makes no geometric sense."""


class NotClosedError(GeometryError):
    """A solid whose faces leave a gap: ``gap`` = |∮ n dS| and ``area``, so callers can decide
    from the numbers (never from the message)."""

    def __init__(self, message: str, *, gap: float, area: float):
        super().__init__(message)
        self.gap, self.area = gap, area

    @property
    def relative_gap(self) -> float:
        return self.gap / self.area if self.area > 0 else float("inf")


class InwardOrientedError(GeometryError):
    """A closed surface whose faces point inward (non-positive volume ``volume``)."""

    def __init__(self, message: str, *, volume: float):
        super().__init__(message)
        self.volume = volume


class NoVolumeError(GeometryError):
    """A shape that bounds no volume (a face, an open shell, edges) asked for its volume; the
    message names what it is and what gives its properties instead."""


class NoAreaError(GeometryError):
    """A shape without faces (edges, wires, vertices) asked for its area; the message names what
    gives its length and centroid instead."""
