"""Plane figures from files, by suffix: a section JSON (points + signed radii), a DXF drawing, or
a planar face of a STEP file (``face`` = its 1-based number). DXF and STEP readers are imported
only when asked for, so the core keeps to numpy."""

from __future__ import annotations

from pathlib import Path

from ..errors import SectionError
from .figure import PlaneFigure
from .section import Section


def load_figure(path: str | Path, *, face: int | None = None, tol: float | None = None,
                units: str | None = None) -> PlaneFigure:
    path = Path(path)
    suffix = path.suffix.lower()
    if face is not None and suffix not in (".step", ".stp"):
        raise SectionError(f"{path}: --face applies to STEP files only")
    if suffix == ".json":
        return PlaneFigure.from_section(Section.from_json(path), source=str(path))
    if suffix == ".dxf":
        from .dxf import read_dxf

        return read_dxf(path, tol)
    if suffix in (".step", ".stp"):
        if face is None:
            raise SectionError(f"{path}: a STEP file needs --face N (the planar face to analyse)")
        from ..occ.plane_face import step_face_figure

        return step_face_figure(path, face, units)
    raise SectionError(f"{path}: unknown section file type {suffix or '(none)'} (expected .json, .dxf, .step/.stp)")
