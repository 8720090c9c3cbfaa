"""Shapes from CAD code straight into the engine, in memory: build123d (Part, Solid, Compound,
Face, Sketch), cadquery (Workplane, Shape, Assembly) and OCP ``TopoDS_Shape``s become our
trimmed-NURBS solids through the STEP import's own face conversion (no file). Locations and
assembly placements are honoured (they are on the shapes)."""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, field
from os import PathLike

import numpy as np

from ..brep import Solid, TrimmedFace
from ..errors import NoAreaError, NoVolumeError, PropgeoError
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


@dataclass
class _Converted:
    """One CAD shape as converted: the shape itself (to confirm a hit), its bodies, our solids of
    them (which keep their quadrature plans and moment sums) and what else was asked of it."""

    shape: object
    name: str
    bodies: list[Body]
    solids: list[Solid] | None = None
    faces: tuple[TrimmedFace, ...] | None = None
    memo: dict = field(default_factory=dict)


CACHE_SIZE = 128  # shapes kept converted (a test suite asks Volume, Area and Center of one shape in turn)
_CACHE: OrderedDict[int, _Converted] = OrderedDict()


def converted(x) -> _Converted:
    """The conversion of a CAD object, once per shape: a shape asked about again (the same
    definition, location and orientation: OCCT's IsEqual) is not converted again, and its solids
    keep what was integrated on them. The last ``CACHE_SIZE`` shapes are kept."""
    shape, name = occ_shape_of(x)
    key = hash(shape)
    hit = _CACHE.get(key)
    if hit is not None and hit.name == name and hit.shape.IsEqual(shape):
        _CACHE.move_to_end(key)
        return hit
    out: list[Body] = []
    _bodies_of(shape, name, out)
    entry = _Converted(shape, name, out)
    _CACHE[key] = entry
    while len(_CACHE) > CACHE_SIZE:
        _CACHE.popitem(last=False)
    return entry


def bodies_of(x) -> list[Body]:
    """The bodies (solids, closed and open shells, free faces) of a CAD object, converted (once
    per shape: :func:`converted`)."""
    return converted(x).bodies


def _counts(shape) -> dict[str, int]:
    """How many solids, faces and edges a shape holds (each counted once)."""
    from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE, TopAbs_SOLID
    from OCP.TopExp import TopExp
    from OCP.TopTools import TopTools_IndexedMapOfShape

    out = {}
    for name, kind in (("solids", TopAbs_SOLID), ("faces", TopAbs_FACE), ("edges", TopAbs_EDGE)):
        m = TopTools_IndexedMapOfShape()
        TopExp.MapShapes_s(shape, kind, m)
        out[name] = m.Extent()
    return out


def _what(x, counts: dict[str, int]) -> str:
    """A shape in words, for a refusal: 'the Face (1 face)', 'the Compound (12 edges)'."""
    held = ", ".join(f"{n} {k[:-1] if n == 1 else k}" for k, n in counts.items() if n)
    return f"the {type(x).__name__}" + (f" ({held})" if held else " (empty)")


def is_empty(x) -> bool:
    """Whether a CAD object holds no solid, face or edge (an empty compound); asked of a shape
    already converted, answered from its conversion."""
    try:
        shape, name = occ_shape_of(x)
    except PropgeoError as exc:
        if "is empty" in str(exc):
            return True
        raise
    hit = _CACHE.get(hash(shape))
    if hit is not None and hit.name == name and hit.shape.IsEqual(shape) and hit.bodies:
        return False
    return not any(_counts(shape).values())


def solids_of(x) -> list[Solid]:
    """Our solids of a CAD object (its solids and closed shells); a body whose faces could not
    all be converted is an error naming them. A shape that bounds no volume (a face, an open
    shell, edges) is a :class:`NoVolumeError` naming what would give its properties."""
    entry = converted(x)
    if entry.solids:
        return list(entry.solids)
    out = []
    for b in entry.bodies:
        if not b.has_volume:
            continue
        if b.diagnostics:
            raise PropgeoError(f"{b.name}: " + "; ".join(b.diagnostics))
        out.append(Solid(b.faces, b.name))
    entry.solids = out
    if not out:
        counts = _counts(occ_shape_of(x)[0])
        instead = ("pg.surface_properties gives its area and centroid" if counts["faces"]
                   else "pg.linear_properties gives its length and centroid" if counts["edges"] else "it is empty")
        raise NoVolumeError(f"{_what(x, counts)} bounds no volume (only a solid or a closed shell does): {instead}")
    return out


def faces_of(x) -> tuple[TrimmedFace, ...]:
    """Every face of a CAD object (of its solids, shells and free faces), converted; a face that
    could not be converted is an error naming it, and a shape without faces a
    :class:`NoAreaError` (``()`` for an empty one)."""
    entry = converted(x)
    if entry.faces is not None:
        return entry.faces
    faces: list[TrimmedFace] = []
    for b in entry.bodies:
        if b.diagnostics:
            raise PropgeoError(f"{b.name}: " + "; ".join(b.diagnostics))
        faces += b.faces
    if not faces:
        counts = _counts(occ_shape_of(x)[0])
        if any(counts.values()):
            raise NoAreaError(f"{_what(x, counts)} has no faces, so no area: pg.linear_properties gives the length and "
                              "centroid of its edges")
    entry.faces = tuple(faces)
    return entry.faces


def curves_of(x) -> list:
    """The 3D curves of every edge of a CAD object (each edge once, degenerated ones left out),
    as our NURBS curves in mm, located."""
    from OCP.BRep import BRep_Tool
    from OCP.TopAbs import TopAbs_EDGE
    from OCP.TopExp import TopExp
    from OCP.TopoDS import TopoDS
    from OCP.TopTools import TopTools_IndexedMapOfShape

    from .face_convert import curve_as_nurbs
    from .bounds import shape_diagonal

    shape, _ = occ_shape_of(x)
    edges = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, TopAbs_EDGE, edges)
    size = shape_diagonal(shape) if edges.Extent() else 1.0
    out = []
    for i in range(1, edges.Extent() + 1):  # over edges, not points
        edge = TopoDS.Edge_s(edges.FindKey(i))
        if BRep_Tool.Degenerated_s(edge):
            continue
        curve = BRep_Tool.Curve_s(edge, 0.0, 0.0)
        first, last = BRep_Tool.Range_s(edge)
        if curve is None or not last > first:
            continue
        out.append(curve_as_nurbs(curve, first, last, size)[0])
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
