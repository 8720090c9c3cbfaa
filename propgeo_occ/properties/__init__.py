"""Property results: mass properties of solids and general volume integrals."""

from .integrate import IntegralResult, integrate
from .mass import MassErrors, MassProperties, mass_properties

__all__ = ["IntegralResult", "MassErrors", "MassProperties", "integrate", "mass_properties"]
