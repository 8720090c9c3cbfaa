"""The size of an OCCT shape: its bounding box's diagonal (the length every relative tolerance
and centroid difference of a shape is judged against)."""

from __future__ import annotations

import math


def shape_diagonal(shape, empty: float = 1.0) -> float:
    """The diagonal of ``shape``'s bounding box (``empty`` for a void box or a point)."""
    from OCP.Bnd import Bnd_Box
    from OCP.BRepBndLib import BRepBndLib

    box = Bnd_Box()
    BRepBndLib.Add_s(getattr(shape, "wrapped", shape), box)
    if box.IsVoid():
        return empty
    x0, y0, z0, x1, y1, z1 = box.Get()
    return math.dist((x0, y0, z0), (x1, y1, z1)) or empty
