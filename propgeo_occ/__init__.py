"""propgeo_occ: exact geometric properties of trimmed-NURBS plane figures and solids by the
Radial Integration Method, validated against OpenCASCADE.

The core (NURBS, sections, solids, quadrature, properties) needs numpy only; everything that
touches OCP/build123d/cadquery lives in :mod:`propgeo_occ.occ`.
"""

from .errors import GeometryError, NurbsError, PropgeoError, SectionError
from .properties import IntegralResult, MassProperties, integrate, mass_properties
from .sections import Section
from .solids import Solid, TrimmedFace, extrude, revolve

__version__ = "0.1.0"

__all__ = [
    "GeometryError", "IntegralResult", "MassProperties", "NurbsError", "PropgeoError", "Section",
    "SectionError", "Solid", "TrimmedFace", "extrude", "integrate", "mass_properties", "revolve",
]
