"""Planar faces (of a STEP file, or the cap of any OCCT shape) as plane figures.

The face goes through the STEP-import face conversion; a plane is the affine patch
``S(u, v) = o + u X + v Y``, so its trimming p-curves, mapped by the 2×2 matrix ``[ex ey]ᵀ A``
into an orthonormal frame of the plane, are the figure's boundary exactly (an affine map acts on
control points and leaves the weights alone).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..brep import Solid, TrimmedFace
from ..errors import GeometryError, SectionError
from ..nurbs import NurbsCurve, make_line
from ..nurbs.surface import affine_map
from ..text import count
from ..sections.figure import PlaneFigure
from .bounds import shape_diagonal
from .face_convert import face_as_trimmed


def _scaled(face: TrimmedFace, f: float) -> TrimmedFace:
    """The face with lengths multiplied by ``f`` (the trims live in (u, v) and stay)."""
    if f == 1.0:
        return face
    return Solid((face,)).transformed(f * np.eye(3)).faces[0]


def figure_from_face(face: TrimmedFace, *, source: str = "", units: str | None = None) -> PlaneFigure:
    """The plane figure of a planar trimmed face, in an orthonormal frame of its plane
    (origin: the plane's origin; x: its u direction); ``frame`` records that frame in 3D."""
    aff = affine_map(face.surface)
    if aff is None:
        raise SectionError(f"{face.name} is not planar (its surface is not a plane)")
    o, a = aff
    ex = a[:, 0] / np.linalg.norm(a[:, 0])
    ey = a[:, 1] - (a[:, 1] @ ex) * ex
    ey /= np.linalg.norm(ey)
    lin = np.array([ex, ey]) @ a  # (2, 2): (u, v) -> frame coordinates
    loops = face.loops
    if not loops:  # the whole parameter rectangle
        (u0, u1), (v0, v1) = face.surface.domain
        c = np.array([[u0, v0], [u1, v0], [u1, v1], [u0, v1]])
        loops = (tuple(make_line(c[i], c[(i + 1) % 4]) for i in range(4)),)
    mapped = [[NurbsCurve(c.degree, c.knots, c.ctrl @ lin.T, c.weights) for c in loop] for loop in loops]
    labels = [[f"{face.name} loop {i + 1} edge {j + 1}" for j in range(len(l))] for i, l in enumerate(loops)]
    return PlaneFigure.from_loops(mapped, labels, units=units, source=source, frame=(o, ex, ey))


def figure_from_occ_face(occ_face, *, name: str = "face", scale: float = 1.0, units: str | None = None) -> PlaneFigure:
    """A planar OCCT face (TopoDS_Face, e.g. a cap of a build123d solid) as a plane figure;
    ``scale`` multiplies lengths (mm → the unit of the result)."""
    size = shape_diagonal(occ_face)
    try:
        face = face_as_trimmed(occ_face, name=name, size=size)
    except GeometryError as exc:
        raise SectionError(str(exc)) from None
    return figure_from_face(_scaled(face, scale), source=name, units=units)


def step_face_figure(path: str | Path, number: int, units: str | None = None) -> PlaneFigure:
    """Face ``number`` (1-based, counted over the file's bodies in reading order) of a STEP
    file as a plane figure, in ``units`` (default the file's)."""
    from .load import load_step

    model = load_step(path, units)
    faces = [f for b in model.bodies for f in b.faces]
    if not 1 <= number <= len(faces):
        raise SectionError(f"{path}: no face {number} (the file has {count(len(faces), 'face')})")
    face = faces[number - 1]
    return figure_from_face(_scaled(face, 1.0 / model.unit[1]), source=f"{path} face {number}", units=model.unit[0])


@dataclass(frozen=True, slots=True)
class PlanarFace:
    """A planar face of a STEP file: its number (for ``--face``), body, area, outward unit
    normal and area centroid, in the file's unit (or the one asked for)."""

    number: int
    body: str
    area: float
    normal: tuple[float, float, float]
    centroid: tuple[float, float, float]


def planar_faces(path: str | Path, units: str | None = None) -> tuple[list[PlanarFace], str]:
    """Every planar face of a STEP file (numbered as ``step_face_figure`` counts them) and the
    unit of the numbers."""
    from ..properties import surface_properties
    from .load import load_step

    model = load_step(path, units)
    f = 1.0 / model.unit[1]
    out, number = [], 0
    for body in model.bodies:
        for face in body.faces:
            number += 1
            aff = affine_map(face.surface) if face.param_map == (None, None) else None
            if aff is None:
                continue
            n = np.cross(aff[1][:, 0], aff[1][:, 1]) * face.sign
            try:
                sp = surface_properties((face,))
            except GeometryError as exc:  # a face of no area: named, with its file
                raise SectionError(f"{path}: face {number} ({face.name}): {exc}") from None
            out.append(PlanarFace(number, body.name, sp.area * f * f, tuple(float(x) for x in n / np.linalg.norm(n)),
                                  tuple(float(x) * f for x in sp.centroid)))
    return out, model.unit[0]
