"""Shapes from CAD code straight into the engine, in memory: build123d (Part, Solid, Compound,
Face, Sketch), cadquery (Workplane, Shape, Assembly) and OCP ``TopoDS_Shape``s become our
trimmed-NURBS solids through the STEP import's own face conversion (no file). Locations and
assembly placements are honoured (they are on the shapes)."""

from __future__ import annotations

from os import PathLike

import numpy as np

from ..brep import Solid
from ..errors import PropgeoError
from ..sections.figure import PlaneFigure
from .step_read import Body, _bodies_of


def occ_shape_of(x):
    """(TopoDS_Shape, name) of a build123d/cadquery object or an OCP shape."""
    from OCP.BRep import BRep_Builder
    from OCP.TopoDS import TopoDS_Compound, TopoDS_Shape

    if isinstance(x, TopoDS_Shape):
        return x, "shape"
    if hasattr(x, "toCompound") and hasattr(x, "traverse"):  # cadquery Assembly: placements applied
        return x.toCompound().wrapped, getattr(x, "name", None) or "assembly"
    if hasattr(x, "vals") and hasattr(x, "objects"):  # cadquery Workplane: the shapes on its stack
        shapes = [v.wrapped for v in x.vals() if isinstance(getattr(v, "wrapped", None), TopoDS_Shape)]
        if not shapes:
            raise PropgeoError("the cadquery Workplane holds no shape")
        if len(shapes) == 1:
            return shapes[0], "workplane"
        comp = TopoDS_Compound()
        b = BRep_Builder()
        b.MakeCompound(comp)
        for s in shapes:
            b.Add(comp, s)
        return comp, "workplane"
    if isinstance(x, (str, PathLike)):
        from pathlib import Path

        hint = "" if Path(x).is_file() else " (and there is no such file)"
        raise PropgeoError(f"{str(x)!r} is a path, not a shape{hint}: read a STEP file with "
                           "pg.load_step(path), then pass the model or its solids")
    try:
        wrapped = getattr(x, "wrapped", None)
    except AssertionError:  # build123d asserts on an empty shape's wrapped
        raise PropgeoError(f"the {type(x).__name__} is empty") from None
    if isinstance(wrapped, TopoDS_Shape):  # build123d or cadquery Shape
        if wrapped.IsNull():
            raise PropgeoError(f"the {type(x).__name__} is empty")
        return wrapped, getattr(x, "label", "") or type(x).__name__.lower()
    raise PropgeoError(f"cannot read a {type(x).__module__}.{type(x).__name__}: give a Solid, a build123d or "
                       "cadquery shape, a cadquery Workplane or Assembly, or an OCP TopoDS_Shape")


def bodies_of(x) -> list[Body]:
    """The bodies (solids, closed and open shells, free faces) of a CAD object, converted."""
    shape, name = occ_shape_of(x)
    out: list[Body] = []
    _bodies_of(shape, name, out)
    return out


def solids_of(x) -> list[Solid]:
    """Our solids of a CAD object (its solids and closed shells); a body whose faces could not
    all be converted is an error naming them."""
    out = []
    for b in bodies_of(x):
        if not b.has_volume:
            continue
        if b.diagnostics:
            raise PropgeoError(f"{b.name}: " + "; ".join(b.diagnostics))
        out.append(Solid(b.faces, b.name))
    if not out:
        raise PropgeoError(f"the {type(x).__name__} has no solid (a face or an open shell has no volume)")
    return out


def figure_of(x) -> PlaneFigure:
    """A planar face (build123d Face, a Sketch of one face, a cadquery Face, a TopoDS_Face) as a
    plane figure for :func:`~propgeo_occ.sections.properties.section_properties`."""
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    from .plane_face import figure_from_occ_face

    shape, name = occ_shape_of(x)
    faces = []
    exp = TopExp_Explorer(shape, TopAbs_FACE)
    while exp.More():
        faces.append(TopoDS.Face_s(exp.Current()))
        exp.Next()
    if len(faces) != 1:
        raise PropgeoError(f"a plane figure is one planar face; the {type(x).__name__} has {len(faces)}")
    return figure_from_occ_face(faces[0], name=name)


def location_matrix(shape) -> np.ndarray:
    """The 4×4 matrix of a shape's own location (mm): where its shared definition (TShape) is
    placed. Two shapes that are partners (one TShape) differ only by this."""
    trsf = shape.Location().Transformation()
    m = np.eye(4)
    for r in range(3):
        for c in range(4):
            m[r, c] = trsf.Value(r + 1, c + 1)
    return m


def same_definition(a, b) -> bool:
    """Whether two OCCT shapes share their definition (instances of one part)."""
    try:
        return bool(a.IsPartner(b))
    except AttributeError:  # not OCCT shapes
        return False
