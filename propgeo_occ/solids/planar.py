"""Planar faces trimmed by a section's loops: the caps of extrusions and partial revolutions."""

from __future__ import annotations

import numpy as np

from ..nurbs import NurbsSurface
from ..sections import Section
from ..brep import TrimmedFace

CAP_MARGIN = 0.01  # the cap patch overhangs the section's box by 1 % on each side


def planar_patch(origin: np.ndarray, ex: np.ndarray, ey: np.ndarray, box: np.ndarray) -> NurbsSurface:
    """The bilinear patch over ``box`` (2, 2) of the plane ``origin + x ex + y ey``."""
    (x0, y0), (x1, y1) = box
    corners = np.array([[[x0, y0], [x0, y1]], [[x1, y0], [x1, y1]]])  # (u, v, 2)
    ctrl = origin + corners[..., :1] * ex + corners[..., 1:] * ey
    knots = np.array([0.0, 0.0, 1.0, 1.0])
    return NurbsSurface(1, 1, knots, knots, ctrl, np.ones((2, 2)))


def section_face(section: Section, origin, ex, ey, *, reversed: bool, name: str) -> TrimmedFace:
    """The section placed in the plane ``origin + x ex + y ey`` as a trimmed planar face.

    The trimming loops are the section's exact loops mapped affinely into the patch's (u, v)
    square, so the trim is as exact as the section (holes included).
    """
    box = section.bounding_box()
    size = box[1] - box[0]
    box = box + np.array([-1.0, 1.0])[:, None] * CAP_MARGIN * size
    size = box[1] - box[0]
    surface = planar_patch(np.asarray(origin, float), np.asarray(ex, float), np.asarray(ey, float), box)
    to_uv = np.diag(1.0 / size)
    shift = -box[0] / size
    loops = tuple(tuple(c.transformed(to_uv, shift) for c in loop.curves()) for loop in section.loops)
    return TrimmedFace(surface, loops, reversed, name)
