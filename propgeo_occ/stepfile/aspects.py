"""Shape aspects resolved to the faces they stand for.

A CAx-IF validation property may be attached to a ``SHAPE_ASPECT`` that is a group of faces (a
PMI feature), not a whole solid (:mod:`.structure` finds its items). Where the file's entities
cannot be followed into the model OCCT built, each face is described by what survives the
translation: the kind of its surface and the points of its vertices (in mm, in its product's
frame); :mod:`propgeo_occ.occ.face_groups` finds the faces OCCT built from that.
"""

from __future__ import annotations

from dataclasses import dataclass

from .part21 import Part21, Ref, attributes

# STEP surface entity → the family OCCT's Geom class names (see occ.face_groups.surface_family)
SURFACE_FAMILY = {
    "PLANE": "plane", "CYLINDRICAL_SURFACE": "cylinder", "CONICAL_SURFACE": "cone",
    "SPHERICAL_SURFACE": "sphere", "TOROIDAL_SURFACE": "torus", "DEGENERATE_TOROIDAL_SURFACE": "torus",
    "SURFACE_OF_REVOLUTION": "revolution", "SURFACE_OF_LINEAR_EXTRUSION": "extrusion",
    "OFFSET_SURFACE": "offset", "RECTANGULAR_TRIMMED_SURFACE": "trimmed",
}
FACE_TYPES = ("ADVANCED_FACE", "FACE_SURFACE")
SHELL_TYPES = ("CLOSED_SHELL", "OPEN_SHELL", "CONNECTED_FACE_SET")
SOLID_TYPES = ("MANIFOLD_SOLID_BREP", "BREP_WITH_VOIDS")


@dataclass(frozen=True, slots=True)
class FaceRef:
    """A face of the file: its entity id, surface family and vertex points (mm)."""

    entity: int
    surface: str
    vertices: tuple[tuple[float, float, float], ...]


@dataclass(frozen=True, slots=True)
class AspectFaces:
    """The faces a shape aspect stands for, or why it stands for none (``problem``)."""

    faces: tuple[FaceRef, ...] = ()
    problem: str = ""
    solids: tuple[str, ...] = ()  # names of the whole solids it names (then its faces are theirs)


def _kind(rec: dict, names) -> str | None:
    return next((k for k in rec if k in names), None)


def surface_family(p21: Part21, ref) -> str:
    rec = p21.get(ref)
    if any("B_SPLINE_SURFACE" in k or "BEZIER_SURFACE" in k for k in rec):
        return "bspline"
    return next((SURFACE_FAMILY[k] for k in rec if k in SURFACE_FAMILY), "other")


def _point(p21: Part21, ref, mm: float) -> tuple[float, float, float] | None:
    rec = p21.get(ref)
    if "VERTEX_POINT" in rec:
        return _point(p21, rec["VERTEX_POINT"][1], mm)
    if "CARTESIAN_POINT" in rec:
        c = [float(x) * mm for x in rec["CARTESIAN_POINT"][1]] + [0.0, 0.0, 0.0]
        return c[0], c[1], c[2]
    return None


def face_ref(p21: Part21, face_id: int, mm: float) -> FaceRef:
    """The :class:`FaceRef` of an ADVANCED_FACE / FACE_SURFACE entity."""
    rec = p21.get(Ref(face_id))
    args = rec[_kind(rec, FACE_TYPES)]
    points = []
    for bound in args[1] or ():
        b = p21.get(bound)
        bound_args = attributes(b, "FACE_OUTER_BOUND", "FACE_BOUND")
        loop = p21.get(bound_args[1]) if len(bound_args) > 1 else {}
        if "EDGE_LOOP" in loop:
            for oe in loop["EDGE_LOOP"][1]:
                edge = p21.get(p21.get(oe).get("ORIENTED_EDGE", (None,) * 4)[3])
                ec = edge.get("EDGE_CURVE")
                if ec:
                    points += [_point(p21, ec[1], mm), _point(p21, ec[2], mm)]
        elif "VERTEX_LOOP" in loop:
            points.append(_point(p21, loop["VERTEX_LOOP"][1], mm))
        elif "POLY_LOOP" in loop:
            points += [_point(p21, q, mm) for q in loop["POLY_LOOP"][1]]
    unique = tuple(sorted({p for p in points if p is not None}))
    return FaceRef(face_id, surface_family(p21, args[2]), unique)
