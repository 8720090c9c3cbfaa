"""The surface type of every face of a shape, in the order the STEP import converts them."""

from __future__ import annotations

SURFACE_TYPES = {0: "plane", 1: "cylinder", 2: "cone", 3: "sphere", 4: "torus", 5: "bezier", 6: "bspline",
                 7: "revolution", 8: "extrusion", 9: "offset", 10: "other"}


def surface_types(shape) -> list[str]:
    """One name per face of ``shape`` (TopExp order, as ``Body.faces``): plane, cylinder, cone,
    sphere, torus, bezier, bspline, revolution, extrusion, offset or other."""
    from OCP.BRepAdaptor import BRepAdaptor_Surface
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    out = []
    exp = TopExp_Explorer(shape, TopAbs_FACE)
    while exp.More():
        try:
            kind = int(BRepAdaptor_Surface(TopoDS.Face_s(exp.Current()), False).GetType())
        except Exception:  # a face with no surface (OCCT raises Standard_Failure)
            kind = 10
        out.append(SURFACE_TYPES.get(kind, "other"))
        exp.Next()
    return out
