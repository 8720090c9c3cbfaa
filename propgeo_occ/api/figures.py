"""Plane figures from any file a user hands us: section JSON and DXF drawings (the numpy core)
or a planar face of a STEP file (through OCCT); the dispatch lives here, above both."""

from __future__ import annotations

from pathlib import Path

from ..errors import SectionError
from ..sections.figure import PlaneFigure
from ..sections.inputs import read_drawing

STEP_SUFFIXES = (".step", ".stp")


def load_figure(path: str | Path, *, face: int | None = None, tol: float | None = None,
                units: str | None = None) -> PlaneFigure:
    """The plane figure in ``path``.

    Parameters
    ----------
    path : a section ``.json``, a ``.dxf`` drawing, or a ``.step``/``.stp`` file
    face : STEP only: the 1-based number of the planar face (see :func:`planar_faces`)
    tol : DXF only: absolute tolerance for joining curve ends
    units : STEP only: the unit of the results (mm, cm, m, in; default the file's)

    Raises
    ------
    SectionError : bad input, naming the file and what is wrong with it
    """
    path = Path(path)
    step = path.suffix.lower() in STEP_SUFFIXES
    if face is not None and not step:
        raise SectionError(f"{path}: --face applies to STEP files only")
    if not step:
        return read_drawing(path, tol=tol)
    if face is None:
        raise SectionError(f"{path}: a STEP file needs --face N (the planar face to analyse; --list-faces shows them)")
    from ..occ.plane_face import step_face_figure

    return step_face_figure(path, face, units)
