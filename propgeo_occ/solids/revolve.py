"""Revolution of a section about an axis in its plane into a trimmed-NURBS solid (the surface
of revolution construction of The NURBS Book A8.1, exact for any profile curve)."""

from __future__ import annotations

import math

import numpy as np

from ..errors import GeometryError
from ..nurbs import NurbsCurve, NurbsSurface, make_arc
from ..sections import Section
from ..brep import Solid, TrimmedFace
from .planar import section_face


def rotation_matrix(axis: np.ndarray, angle: float) -> np.ndarray:
    """Right-handed rotation by ``angle`` (radians) about the unit vector ``axis`` (Rodrigues)."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * (k @ k)


def revolved_surface(curve3: NurbsCurve, point: np.ndarray, axis: np.ndarray, angle: float,
                     multi_turn: bool = False) -> NurbsSurface:
    """Sweep a 3D NURBS curve by ``angle`` about the line ``point + s·axis`` (unit axis).

    The v direction is the exact rational quadratic arc of revolution (spans of at most 90°);
    control points on the axis stay on it (a pole), without any division. ``multi_turn``: the
    angle may exceed 2π (a CAD face's parameter range past one period; see ``make_arc``).
    """
    arc = make_arc(np.zeros(2), 1.0, 0.0, angle, multi_turn=multi_turn)  # unit arc: its control points give the scales
    cos_sin = arc.ctrl  # (m, 2): s_j (cos φ_j, sin φ_j)
    foot = point + ((curve3.ctrl - point) @ axis)[:, None] * axis  # (n, 3)
    radial = curve3.ctrl - foot
    binormal = np.cross(axis, radial)
    ctrl = foot[:, None, :] + cos_sin[None, :, :1] * radial[:, None, :] + cos_sin[None, :, 1:] * binormal[:, None, :]
    weights = curve3.weights[:, None] * arc.weights[None, :]
    return NurbsSurface(curve3.degree, 2, curve3.knots, arc.knots, ctrl, weights)


def revolve(section: Section, axis_point, axis_direction, angle: float = 360.0) -> Solid:
    """Revolve ``section`` (z = 0 plane) by ``angle`` degrees about an in-plane axis.

    The axis is the line through ``axis_point`` (x, y) along ``axis_direction`` (dx, dy), and the
    rotation follows the right-hand rule about it. The section must lie on one side of the axis;
    touching it is allowed (a half disc becomes a sphere): a boundary segment lying on the axis
    sweeps no area and is skipped, and one ending on it gives a pole. A partial revolution gets
    two planar caps trimmed by the section's loops.

    Parameters
    ----------
    section : the section (z = 0 plane)
    axis_point : (2,) a point of the axis; axis_direction : (2,) its direction
    angle : degrees, in (0, 360]

    Returns
    -------
    Solid : the exact trimmed-NURBS solid

    Raises
    ------
    GeometryError : an angle out of range, a zero direction, or a section on both sides of the axis
    """
    a2 = np.asarray(axis_point, dtype=float).ravel()
    d2 = np.asarray(axis_direction, dtype=float).ravel()
    angle = float(angle)
    if a2.size != 2 or d2.size != 2 or not (np.all(np.isfinite(a2)) and np.all(np.isfinite(d2))):
        raise GeometryError("revolution axis needs a finite point (x, y) and direction (dx, dy)")
    nd = math.hypot(*d2)
    if nd == 0:
        raise GeometryError("revolution axis direction is zero")
    if not (math.isfinite(angle) and 0 < angle <= 360):
        raise GeometryError(f"revolution angle must be in (0, 360] degrees, got {angle}")
    d2 = d2 / nd
    left = np.array([-d2[1], d2[0]])
    lo, hi = section.extent(left)
    off = float(left @ a2)
    lo, hi = lo - off, hi - off
    tol = section.tol
    if lo < -tol and hi > tol:
        raise GeometryError(
            f"the section crosses the revolution axis (it reaches {lo:g} and {hi:g} either side "
            f"of the line through ({a2[0]:g}, {a2[1]:g}) along ({d2[0]:g}, {d2[1]:g}))"
        )
    sigma = 1.0 if hi > tol else -1.0
    point = np.array([a2[0], a2[1], 0.0])
    axis = np.array([d2[0], d2[1], 0.0])
    sweep = math.radians(angle)
    faces = []
    for loop in section.loops:
        for seg, curve in zip(loop.segments, loop.curves()):
            c3 = NurbsCurve(curve.degree, curve.knots, np.column_stack([curve.ctrl, np.zeros(len(curve.ctrl))]), curve.weights)
            dist = np.linalg.norm(np.cross(c3.ctrl - point, axis), axis=1)
            if dist.max() <= tol:
                continue  # lies on the axis: sweeps no area
            faces.append(TrimmedFace(revolved_surface(c3, point, axis, sweep), (), sigma < 0, f"revolved {seg.where}"))
    if angle < 360:
        ex, ey = np.eye(3)[0], np.eye(3)[1]
        faces.append(section_face(section, np.zeros(3), ex, ey, reversed=sigma > 0, name="cap at 0°"))
        rot = rotation_matrix(axis, sweep)
        o = point - rot @ point
        faces.append(section_face(section, o, rot @ ex, rot @ ey, reversed=sigma < 0, name=f"cap at {angle:g}°"))
    return Solid(tuple(faces), "revolution")
