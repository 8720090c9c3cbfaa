"""propgeo_occ: exact geometric properties of trimmed-NURBS plane figures and solids by the
Radial Integration Method, validated against OpenCASCADE.

The core (NURBS, sections, solids, quadrature, properties) needs numpy only; everything that
touches OCP/build123d/cadquery lives in :mod:`propgeo_occ.occ`.
"""

from .brep import Solid, TrimmedFace
from .errors import GeometryError, NurbsError, PropgeoError, SectionError
from .properties import IntegralResult, MassProperties, integrate, mass_properties
from .sections import Section
from .solids import extrude, revolve
from .version import __version__



def load_step(path, units=None):
    """Read a STEP file as our trimmed-NURBS solids (see :func:`propgeo_occ.occ.load.load_step`);
    ``load_step(p).solids()`` are ready for :func:`mass_properties`. Imports OCCT on first use."""
    from .occ.load import load_step as _load

    return _load(path, units)

__all__ = [
    "GeometryError", "IntegralResult", "MassProperties", "NurbsError", "PropgeoError", "Section",
    "SectionError", "Solid", "TrimmedFace", "extrude", "integrate", "load_step", "mass_properties", "revolve",
]
