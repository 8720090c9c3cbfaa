"""``load_step``: a STEP file as our trimmed-NURBS solids and faces, in a declared unit."""

from __future__ import annotations

import os
from dataclasses import dataclass
from os import PathLike
from pathlib import Path

import numpy as np

from ..brep import Solid
from ..stepfile import FileProperty, Part21, Part21Error, length_unit, read_part21, validation_properties
from ..faults import FAULT_ENV, inject
from ..progress import stage
from ..stepfile.part21 import MALFORMED, check_assembly, check_references
from ..stepfile.sanity import SHELLS, check_geometry, face_problem, lost_faces, taken_anyway
from ..stepfile.structure import label_strings
from .step_io import StepReadError, unit_factor
from .step_read import Body, read_bodies


@dataclass(frozen=True)
class StepModel:
    """A STEP file read for analysis.

    file_unit / unit: (name, mm per unit) of the file and of the numbers we compute; bodies keep
    OCCT's shapes (mm); ``solids()`` gives our solids in ``unit``.
    """

    path: str
    file_unit: tuple[str, float]
    unit: tuple[str, float]
    bodies: tuple[Body, ...]
    validation: tuple[FileProperty, ...]
    part21: Part21 | None = None  # the file's entities, for what its properties are attached to
    children: dict | None = None  # each assembly's component count as OCCT read it (see read_bodies)

    def solids(self) -> list[Solid]:
        """Our trimmed-NURBS solids (solids and closed shells that were read completely), in
        ``unit``. Each carries its faces' edge tolerances, so ``mass_properties`` applies the
        closure policy a file needs (closed to the file's precision: every property, the gap in
        the estimate)."""
        f = 1.0 / self.unit[1]
        return [s for s in (body_solid(b, f) for b in self.bodies) if isinstance(s, Solid)]


def body_solid(body: Body, f: float = 1.0) -> Solid | str:
    """The one conversion of a file's body to our solid, in the unit ``f`` (units per mm) gives;
    or, for a body that has none, why: it bounds no volume, or faces of it were not read."""
    if not body.has_volume:
        return "no volume (an open shell)"
    if body.diagnostics or not body.faces:
        return "; ".join(body.diagnostics) or "no faces converted"
    s = Solid(body.faces, body.name)
    return s if f == 1.0 else s.transformed(f * np.eye(3))


def body_solids(bodies, f: float = 1.0) -> list[Solid | str]:
    """:func:`body_solid` of every body."""
    return [body_solid(b, f) for b in bodies]


def load_step(path: str | PathLike[str], units: str | None = None) -> StepModel:
    """Read ``path``: its bodies (every face converted to a trimmed NURBS face), its length unit
    and its geometric validation properties. ``units`` (mm, cm, m, in) is the unit of the
    numbers we compute; default the file's own. Raises :class:`StepReadError` for a file that
    is missing, not STEP, truncated or without geometry."""
    if not isinstance(path, (str, PathLike)):
        raise StepReadError(f"load_step takes the path of a STEP file, got {type(path).__name__}")
    path = Path(path)
    stage(f"reading {path.name}")
    if os.environ.get(FAULT_ENV):  # the tests' fault injection (a crash inside the reader)
        inject(str(path), os.environ[FAULT_ENV])
    p21 = None
    try:
        p21 = read_part21(path)
        stage(f"reading {path.name}: OCCT transfers it, its faces become trimmed NURBS")
        check_references(p21)
        check_assembly(p21)
        check_geometry(p21)
        file_unit = length_unit(p21)
        props = tuple(validation_properties(p21))
    except Part21Error as exc:
        raise StepReadError(str(exc)) from None
    except MALFORMED as exc:  # our own reading of an entity that is not as the schema has it
        what = p21.described(exc) if p21 is not None else "its DATA section is not readable as ISO 10303-21"
        raise StepReadError(f"{path}: {what}") from None
    unit = file_unit if units is None else (units, unit_factor(units))
    children: dict = {}
    bodies = read_bodies(path, list(p21.raw), children, label_strings(p21))
    if not bodies:
        why = _why_none(p21)
        raise StepReadError(f"{path}: the file holds no geometry{why}" if why else
                            f"{path}: the file holds no solid, shell or face (nothing with an area or a volume)")
    return StepModel(str(path), file_unit, unit, tuple(_with_lost_faces(p21, bodies)), props, p21, children)


def _why_none(p21: Part21) -> str:
    """Why OCCT read no body, when the file's faces tell: the first face it could not take."""
    try:
        for face in p21.of_type("ADVANCED_FACE") + p21.of_type("FACE_SURFACE"):
            why = face_problem(p21, face)
            if why:
                return f" OCCT could read: entity #{face} (a face) was dropped, {why}"
    except MALFORMED:
        pass
    return ""


def _with_lost_faces(p21: Part21, bodies) -> list[Body]:
    """The bodies, each that lost faces of its shell in OCCT's reading saying which and why: a
    solid that lost a face is never reported as if it had been read whole (its volume would be
    a shell's, or none)."""
    import dataclasses

    from ..stepfile.part21 import attributes

    read = {f for b in bodies for f in b.face_entities if f is not None}
    try:
        lost = lost_faces(p21, read)
        invalid = taken_anyway(p21, read)
    except MALFORMED:  # an entity we cannot follow: nothing more to say than OCCT's reading
        return list(bodies)
    if not lost and not invalid:
        return list(bodies)
    shell_of = {}
    for shell in lost:
        for kind in SHELLS:
            args = attributes(p21.get(shell), kind)
            if len(args) > 1 and isinstance(args[1], tuple):
                shell_of.update({r.id: shell for r in args[1] if hasattr(r, "id")})
    out = []
    for b in bodies:
        shells = {shell_of[f] for f in b.face_entities if f in shell_of}
        # faces OCCT's healing remade (split, rebuilt) are no longer mapped to their entity: as
        # many of them as entities missing, and the missing faces are those, not lost ones (a
        # face lost beside them leaves the solid open, which the closure then says)
        remade = sum(1 for f in b.face_entities if f is None)
        missing = sum(len(lost[shell]) for shell in shells)
        notes = [f"face #{face} of its shell #{shell} was not read ({why}): the body is incomplete"
                 for shell in sorted(shells) for face, why in lost[shell]] if remade < missing else []
        notes += [f"face #{face} was read although {why}: what OCCT made of it is not the file's geometry, so "
                  "the body is incomplete" for face in b.face_entities if face in invalid
                  for why in (invalid[face],)]
        out.append(dataclasses.replace(b, diagnostics=tuple(b.diagnostics) + tuple(notes)) if notes else b)
    return out
