"""Area properties of faces that bound no volume (open shells, free faces): area and area
centroid, with an error estimate."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import GeometryError
from ..quadrature.solid import integrate_faces
from ..brep import Solid, TrimmedFace
from ..brep.model import trimmed_box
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
    err = sums.error + _conversion(solid, sums.per_face[:, 0], origin)
    c = origin + sums.value[1:4] / area
    c_err = err[1:4] / area + np.abs(sums.value[1:4]) * err[0] / area**2
    return SurfaceProperties(area, c, float(err[0]), c_err)


def _conversion(solid: Solid, per_face_area: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """(4,) what approximated faces can be worth in the area and its first moments: a face of
    area A within δ of its true surface, its area element within a (relative), is a·A off in
    area and a·A·|x| + δ·A(1 + a) in each first moment (x over its box)."""
    out = np.zeros(4)
    for f, a in zip(solid.faces, np.abs(per_face_area)):  # over faces, not points
        if f.approximated > 0 or f.approximated_area > 0:
            box = trimmed_box(f)
            far = np.maximum(np.abs(box[0] - origin), np.abs(box[1] - origin)) + f.approximated
            out[0] += f.approximated_area * a
            out[1:] += f.approximated_area * a * far + f.approximated * a * (1 + f.approximated_area)
    return out


def empty_surface() -> SurfaceProperties:
    """What no faces have: zeros (OCCT's value for an empty shape)."""
    return SurfaceProperties(0.0, np.zeros(3), 0.0, np.zeros(3))
