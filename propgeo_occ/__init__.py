"""propgeo_occ: exact geometric properties of trimmed-NURBS plane figures and solids by the
Radial Integration Method, validated against OpenCASCADE.

The core (NURBS, sections, solids, quadrature, properties) needs numpy only; everything that
touches OCP/build123d/cadquery lives in :mod:`propgeo_occ.occ`.
"""

from __future__ import annotations

from os import PathLike
from typing import TYPE_CHECKING

from .errors import (GeometryError, InwardOrientedError, NoAreaError, NotClosedError, NoVolumeError, NurbsError,
                     PropgeoError, SectionError, StepReadError, StepWriteError)
from .settings import TOL, BatchSettings, CompareSettings, Tolerances
from .version import __version__

# The public names below are imported on first use (PEP 562): a command that reads a STEP file
# does not pay for the plane-figure and section modules, nor a section command for the solids'.
_LAZY = {
    "load_figure": ".api.figures",
    **dict.fromkeys(("boundary_quadrature", "boundary_quadrature_chunks", "flux", "integrate", "integrate_surface",
                     "linear_properties", "mass_properties", "section_properties", "solids_of", "surface_properties"),
                    ".api.cad"),
    "Solid": ".brep", "TrimmedFace": ".brep",
    **dict.fromkeys(("IntegralResult", "MassErrors", "MassProperties", "SurfaceProperties"), ".properties"),
    "LinearProperties": ".properties.linear",
    "Section": ".sections", "PlaneFigure": ".sections.figure", "SectionProperties": ".sections.properties",
    "extrude": ".solids", "revolve": ".solids",
    **dict.fromkeys(("inertia_about", "moment_about_axis", "with_density"), ".properties.frames"),
    "load_material_map": ".analysis.materials", "analyse_step": ".analysis.files",
}


def __getattr__(name: str):
    where = _LAZY.get(name)
    if where is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(where, __name__), name)
    globals()[name] = value  # asked once
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


if TYPE_CHECKING:  # what the lazy names are, for type checkers and readers
    from .api.cad import (boundary_quadrature, boundary_quadrature_chunks, flux, integrate, integrate_surface,
                          linear_properties, mass_properties, section_properties, solids_of, surface_properties)
    from .api.figures import load_figure
    from .brep import Solid, TrimmedFace
    from .occ.load import StepModel
    from .properties import IntegralResult, MassErrors, MassProperties, SurfaceProperties
    from .properties.linear import LinearProperties
    from .sections import Section
    from .sections.figure import PlaneFigure
    from .sections.properties import SectionProperties
    from .solids import extrude, revolve
    from .translation.pairs import Comparison
    from .properties.frames import inertia_about, moment_about_axis, with_density
    from .analysis.materials import load_material_map
    from .analysis.files import analyse_step


def load_step(path: str | PathLike[str], units: str | None = None) -> StepModel:
    """Read a STEP file as our trimmed-NURBS solids; imports OCCT on first use.

    Parameters
    ----------
    path : the STEP file (AP203, AP214, AP242)
    units : unit of the numbers we compute from it (mm, cm, m, in); default the file's own

    Returns
    -------
    StepModel : its bodies, units and validation properties; ``.solids()`` are ready for
        :func:`mass_properties`

    Raises
    ------
    StepReadError : the file is missing, not STEP, truncated, has bad numbers or no geometry
    """
    from .occ.load import load_step as _load

    return _load(path, units)


def compare(a, b, settings: CompareSettings = CompareSettings()) -> Comparison:
    """Compare model A with model B (paths or :class:`StepModel`): bodies matched by name or by
    their invariants, RIM properties and their differences against both estimates, geometric
    deviation both ways, face-level findings. See :func:`propgeo_occ.translation.pairs.compare`."""
    from .translation.pairs import compare as _compare

    return _compare(a, b, settings)

__all__ = [
    "TOL", "BatchSettings", "CompareSettings", "compare", "GeometryError", "IntegralResult", "InwardOrientedError",
    "LinearProperties", "MassErrors", "MassProperties", "NoAreaError", "NoVolumeError", "NotClosedError", "NurbsError", "PlaneFigure", "PropgeoError", "Section", "SectionError", "SectionProperties",
    "Solid", "StepReadError", "StepWriteError", "SurfaceProperties", "Tolerances", "TrimmedFace", "__version__",
    "boundary_quadrature", "boundary_quadrature_chunks", "extrude", "flux", "integrate", "integrate_surface", "linear_properties", "load_figure", "load_step", "mass_properties", "revolve", "section_properties",
    "solids_of", "surface_properties", "inertia_about", "moment_about_axis", "with_density", "load_material_map",
    "analyse_step",
]
