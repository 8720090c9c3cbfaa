"""Area properties of faces that bound no volume (open shells, free faces): area and area
centroid, with an error estimate."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import GeometryError
from ..quadrature.solid import integrate_faces
from ..brep import Solid, TrimmedFace
from ..nurbs.scale import NORMAL_MIN
from .mass import _dim, unit_scaled


@dataclass(frozen=True, slots=True)
class SurfaceProperties:
    """``area``, area ``centroid`` (3,), and their estimated absolute errors (each field with
    its length dimension: :func:`~propgeo_occ.properties.mass.scaled` changes their unit)."""

    area: float = _dim(2)
    centroid: np.ndarray = _dim(1)
    area_error: float = _dim(2)
    centroid_error: np.ndarray = _dim(1)

    def to_dict(self) -> dict:
        return {"area": self.area, "centroid": self.centroid.tolist(),
                "error": {"area": self.area_error, "centroid": self.centroid_error.tolist()}}


def _area_terms(x: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Area and its first moments: x, normal (3, n) → (4, n)."""
    da = np.sqrt(normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2])
    return np.vstack([da[None], x * da])


_area_terms.row_scales = ((0, 0),) + ((0, 1),) * 3  # type: ignore[attr-defined]  # area, area·L


def surface_properties(faces: tuple[TrimmedFace, ...] | Solid, *, gauss_points: int | None = None) -> SurfaceProperties:
    """Area and area centroid of a set of faces (no closure needed).

    Parameters
    ----------
    faces : trimmed faces, or a solid (its faces)
    gauss_points : force this many points per span (default: chosen per block)

    Returns
    -------
    SurfaceProperties : area and area centroid with their error estimates

    Raises
    ------
    GeometryError : the faces have no area
    """
    solid = faces if isinstance(faces, Solid) else Solid(tuple(faces), "faces")
    work, k = unit_scaled(solid)
    if k:
        p = surface_properties(work, gauss_points=gauss_points)
        with np.errstate(over="ignore", under="ignore"):
            area, area_err = float(np.ldexp(p.area, -2 * k)), float(np.ldexp(p.area_error, -2 * k))
            c, c_err = np.ldexp(p.centroid, -k), np.ldexp(p.centroid_error, -k)
        if not (math.isfinite(area) and np.all(np.isfinite(c))):
            raise GeometryError(f"the faces (size {float(np.ptp(solid.control_box(), axis=0).max()):.3g}) are too large for float64: their area overflows")
        if not area >= NORMAL_MIN:
            raise GeometryError(f"the faces (size {float(np.ptp(solid.control_box(), axis=0).max()):.3g}) are too small for float64: their area "
                                f"({area:.3g}) underflows")
        return SurfaceProperties(area, c, area_err, c_err)
    box = solid.control_box()
    origin = 0.5 * (box[0] + box[1])
    sums = integrate_faces(solid, origin, _area_terms, gauss_points=gauss_points, polynomial=True, closure=False)
    area = float(sums.value[0])
    if not area > 0:
        raise GeometryError("the faces have no area")
    c = origin + sums.value[1:4] / area
    c_err = sums.error[1:4] / area + np.abs(sums.value[1:4]) * sums.error[0] / area**2
    return SurfaceProperties(area, c, float(sums.error[0]), c_err)
