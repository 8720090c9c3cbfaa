"""Extrusion of a section along +z into a trimmed-NURBS solid."""

from __future__ import annotations

import math

import numpy as np

from ..errors import GeometryError
from ..nurbs import NurbsCurve, NurbsSurface
from ..sections import Section
from ..brep import Solid, TrimmedFace
from .planar import section_face


def extruded_surface(curve: NurbsCurve, length: float) -> NurbsSurface:
    """The ruled surface ``S(t, s) = (C(t), s·length)`` of a 2D curve in the z = 0 plane."""
    n = curve.ctrl.shape[0]
    base = np.column_stack([curve.ctrl, np.zeros(n)])
    ctrl = np.stack([base, base + [0.0, 0.0, length]], axis=1)  # (n, 2, 3)
    weights = np.repeat(curve.weights[:, None], 2, axis=1)
    return NurbsSurface(curve.degree, 1, curve.knots, np.array([0.0, 0.0, 1.0, 1.0]), ctrl, weights)


def extrude(section: Section, length: float) -> Solid:
    """Extrude ``section`` (in the z = 0 plane) by ``length`` along +z.

    Side faces are untrimmed ruled NURBS surfaces, one per boundary segment; with the loops
    oriented material-left, ``S_t × S_s`` points outward. The caps at z = 0 and z = length are
    planar faces trimmed by the section's loops, holes included.

    Parameters
    ----------
    section : the section (its loops and holes)
    length : the extrusion length (> 0)

    Returns
    -------
    Solid : the exact trimmed-NURBS solid

    Raises
    ------
    GeometryError : a non-positive or non-finite length
    """
    length = float(length)
    if not (math.isfinite(length) and length > 0):
        raise GeometryError(f"extrusion length must be positive and finite, got {length}")
    faces = []
    for li, loop in enumerate(section.loops):
        for seg, curve in zip(loop.segments, loop.curves()):
            faces.append(TrimmedFace(extruded_surface(curve, length), (), False, f"side of {seg.where}"))
    ex, ey = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
    faces.append(section_face(section, np.zeros(3), ex, ey, reversed=True, name="bottom cap (z = 0)"))
    faces.append(section_face(section, np.array([0.0, 0.0, length]), ex, ey, reversed=False, name=f"top cap (z = {length:g})"))
    return Solid(tuple(faces), "extrusion")
