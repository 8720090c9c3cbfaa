"""Property results: mass properties of solids and general volume integrals."""

from .integrate import IntegralResult, integrate
from .mass import MassErrors, MassProperties, combined, mass_properties, scaled
from .surface import SurfaceProperties, surface_properties

__all__ = ["IntegralResult", "MassErrors", "MassProperties", "SurfaceProperties", "combined", "integrate", "mass_properties", "scaled", "surface_properties"]
