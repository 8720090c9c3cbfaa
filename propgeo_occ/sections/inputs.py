"""Plane figures from drawing files, by suffix: a section JSON (points + signed radii) or a DXF
drawing (the DXF reader is imported only when asked for, so the core keeps to numpy). A planar
face of a STEP file is read through OCCT: :func:`propgeo_occ.api.figures.load_figure`
dispatches to it."""

from __future__ import annotations

from pathlib import Path

from ..errors import SectionError
from .figure import PlaneFigure
from .section import Section


DRAWING_SUFFIXES = (".json", ".dxf")


def read_drawing(path: str | Path, *, tol: float | None = None) -> PlaneFigure:
    """A section JSON or a DXF drawing as a plane figure.

    Parameters
    ----------
    path : the file (``.json`` or ``.dxf``)
    tol : DXF only: absolute tolerance for joining curve ends (default 1e-6 of the drawing's size)

    Raises
    ------
    SectionError : an unknown suffix, or a drawing that is not a valid figure (named entity)
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".json":
        return PlaneFigure.from_section(Section.from_json(path), source=str(path))
    if suffix == ".dxf":
        from .dxf import read_dxf

        return read_dxf(path, tol)
    raise SectionError(f"{path}: unknown section file type {suffix or '(none)'} (expected .json, .dxf, .step/.stp)")
