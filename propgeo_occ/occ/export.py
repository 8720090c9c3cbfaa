"""Exporting our native NURBS solids to STEP with the validation properties we computed."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..properties import MassProperties
from ..brep import Solid
from .step_io import ValidationProperties, unit_factor, write_step
from .to_occ import solid_to_occ


def export_solid(
    solid: Solid,
    props: MassProperties,
    path: str | Path,
    *,
    model_unit: str = "mm",
    file_unit: str = "mm",
    name: str = "propgeo solid",
) -> Path:
    """Write ``solid`` (coordinates in ``model_unit``) as STEP in ``file_unit`` carrying
    ``props``' volume, area and centroid as geometric validation properties.

    OCCT's STEP writer takes model coordinates in mm, so the solid (and the properties) are
    scaled to mm exactly, on the control points, before the hand-over.
    """
    f = unit_factor(model_unit)
    mm_solid = solid if f == 1.0 else solid.transformed(f * np.eye(3))
    vp = ValidationProperties(props.volume, props.area, props.centroid).scaled(f)
    return write_step(solid_to_occ(mm_solid), path, name=name, props=vp, unit=file_unit)
