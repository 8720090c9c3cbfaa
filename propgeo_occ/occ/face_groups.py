"""The faces OCCT built for a group of STEP faces (a shape aspect's), found by what survives
the translation: surface family and vertex points in the product's frame (OCCT keeps no map
from STEP entities to faces). A face matches when every vertex of each side lies within the
matching tolerance of one on the other; the whole group must lie in one body."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..stepfile.aspects import FaceRef

_FAMILY = {
    "Geom_Plane": "plane", "Geom_CylindricalSurface": "cylinder", "Geom_ConicalSurface": "cone",
    "Geom_SphericalSurface": "sphere", "Geom_ToroidalSurface": "torus", "Geom_BSplineSurface": "bspline",
    "Geom_BezierSurface": "bspline", "Geom_SurfaceOfRevolution": "revolution",
    "Geom_SurfaceOfLinearExtrusion": "extrusion", "Geom_OffsetSurface": "offset",
}


@dataclass(frozen=True)
class FaceGroup:
    """Where a group of STEP faces is: ``body`` (index into the bodies), ``faces`` (indices
    into that body's faces, in the group's order) and OCCT's faces themselves."""

    body: int
    faces: tuple[int, ...]
    shapes: tuple


def surface_family(face) -> str:
    from OCP.BRep import BRep_Tool
    from OCP.Geom import Geom_RectangularTrimmedSurface

    s = BRep_Tool.Surface_s(face)
    while isinstance(s, Geom_RectangularTrimmedSurface):
        s = s.BasisSurface()
    return _FAMILY.get(type(s).__name__, "other")


def _signatures(body) -> list[tuple[str, np.ndarray, object]]:
    """(family, vertex points (k, 3) in the product's frame, OCCT face) of each face, in the
    order the body's faces were converted."""
    from OCP.BRep import BRep_Tool
    from OCP.TopAbs import TopAbs_FACE, TopAbs_VERTEX
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopLoc import TopLoc_Location
    from OCP.TopoDS import TopoDS

    out = []
    local = body.shape.Located(TopLoc_Location())  # undo the assembly placement
    exp = TopExp_Explorer(local, TopAbs_FACE)
    while exp.More():
        face = TopoDS.Face_s(exp.Current())
        exp.Next()
        pts = []
        v = TopExp_Explorer(face, TopAbs_VERTEX)
        while v.More():
            p = BRep_Tool.Pnt_s(TopoDS.Vertex_s(v.Current()))
            pts.append((p.X(), p.Y(), p.Z()))
            v.Next()
        out.append((surface_family(face), np.unique(np.array(pts).reshape(-1, 3), axis=0), face))
    return out


def _matches(ref: FaceRef, family: str, pts: np.ndarray, tol: float) -> bool:
    mine = np.array(ref.vertices).reshape(-1, 3)
    if family != ref.surface and "other" not in (family, ref.surface) or len(mine) == 0 or len(pts) == 0:
        return False
    d = np.linalg.norm(mine[:, None, :] - pts[None, :, :], axis=-1)
    return bool(d.min(axis=1).max() <= tol and d.min(axis=0).max() <= tol)


def locate_faces(bodies, refs: tuple[FaceRef, ...], tol: float) -> FaceGroup | str:
    """The :class:`FaceGroup` of ``refs`` among ``bodies`` (the first body holding all of them:
    instances of one product hold the same faces), or why there is none."""
    best = 0
    for b, body in enumerate(bodies):
        if body.diagnostics or not body.faces:
            continue
        sigs = _signatures(body)
        if len(sigs) != len(body.faces):
            continue
        found = []
        for ref in refs:
            hits = [k for k, (fam, pts, _) in enumerate(sigs) if k not in found and _matches(ref, fam, pts, tol)]
            if len(hits) != 1:
                break
            found.append(hits[0])
        if len(found) == len(refs):
            return FaceGroup(b, tuple(found), tuple(sigs[k][2] for k in found))
        best = max(best, len(found))
    return (f"its faces are not all found in one body OCCT read (at most {best} of {len(refs)}, matching surface "
            f"and vertices to {tol:.2g} mm)")


def faces_compound(faces):
    """A compound of OCCT faces (for OCCT's surface properties of a face group)."""
    from OCP.BRep import BRep_Builder
    from OCP.TopoDS import TopoDS_Compound

    comp = TopoDS_Compound()
    builder = BRep_Builder()
    builder.MakeCompound(comp)
    for face in faces:
        builder.Add(comp, face)
    return comp
