"""OCCT-side facts about an imported shape: validity, tolerances, size, surface properties."""

from __future__ import annotations

from .bounds import shape_diagonal
from .step_io import raise_if_out_of_memory


def shape_checks(shape, tolerance_dominated: float) -> tuple[list[str], float]:
    """Diagnostics (BRepCheck validity; tolerances above ``tolerance_dominated`` of the box
    diagonal) and the box diagonal."""
    from OCP.BRepCheck import BRepCheck_Analyzer
    from OCP.ShapeAnalysis import ShapeAnalysis_ShapeTolerance

    notes = []
    size = shape_diagonal(shape)
    if not BRepCheck_Analyzer(shape).IsValid():
        notes.append("OCCT's BRepCheck finds the shape invalid")
    tol = ShapeAnalysis_ShapeTolerance().Tolerance(shape, 1)
    if tol > tolerance_dominated * size:
        notes.append(
            f"tolerance-dominated: edge/vertex tolerance {tol:.3g} is {tol / size:.1e} of the box diagonal; "
            "p-curves (which we and BRepGProp follow) and 3D edges may disagree"
        )
    return notes, size


def occ_surface_properties(shape, eps: float) -> tuple[float, list[float]]:
    """OCCT's adaptive area and area centroid of a set of faces."""
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    g = GProp_GProps()
    BRepGProp.SurfaceProperties_s(shape, g, eps)
    c = g.CentreOfMass()
    return g.Mass(), [c.X(), c.Y(), c.Z()]


def occ_face_areas(shape, eps: float | None) -> list[float]:
    """OCCT's area of each face of ``shape`` (in the order faces are converted), at ``eps``
    (None: its default Gauss rule)."""
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer

    out = []
    exp = TopExp_Explorer(shape, TopAbs_FACE)
    while exp.More():
        g = GProp_GProps()
        if eps is None:
            BRepGProp.SurfaceProperties_s(exp.Current(), g)
        else:
            BRepGProp.SurfaceProperties_s(exp.Current(), g, eps)
        out.append(g.Mass())
        exp.Next()
    return out


def occ_face_list(shape) -> list:
    """The faces of ``shape`` in the order faces are converted (TopExp's)."""
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer

    out = []
    exp = TopExp_Explorer(shape, TopAbs_FACE)
    while exp.More():
        out.append(exp.Current())
        exp.Next()
    return out


def face_edge_facts(shape) -> list[tuple[int, int]]:
    """(seam edges, degenerated edges) of each face of ``shape``, in conversion order."""
    from OCP.BRep import BRep_Tool
    from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    out = []
    exp = TopExp_Explorer(shape, TopAbs_FACE)
    while exp.More():
        face = TopoDS.Face_s(exp.Current())
        seams = degenerated = 0
        e = TopExp_Explorer(face, TopAbs_EDGE)
        while e.More():
            edge = TopoDS.Edge_s(e.Current())
            degenerated += BRep_Tool.Degenerated_s(edge)
            seams += BRep_Tool.IsClosed_s(edge, face)
            e.Next()
        out.append((seams // 2, degenerated))
        exp.Next()
    return out


def occ_face_moments(shape, point, eps: float) -> list:
    """Each face's contribution to the volume and its first and second moments about ``point``
    (3,), by OCCT (``BRepGProp_Vinert``: the cone from the point to the face, adaptive at
    ``eps``), in the order faces are converted: rows (10,) volume, ∫x, ∫y, ∫z, ∫xx, ∫yy, ∫zz,
    ∫xy, ∫yz, ∫xz (relative to the point), or None where OCCT fails on the face. The second
    moments come from moments of inertia about axes through the point, which OCCT keeps about
    it (no division by the face's volume)."""
    import math

    from OCP.BRepGProp import BRepGProp_Domain, BRepGProp_Face, BRepGProp_Vinert
    from OCP.gp import gp_Ax1, gp_Dir, gp_Pnt
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    o = gp_Pnt(*map(float, point))
    dirs = [(1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 0), (0, 1, 1), (1, 0, 1)]
    axes = [gp_Ax1(o, gp_Dir(*d)) for d in dirs]
    out = []
    exp = TopExp_Explorer(shape, TopAbs_FACE)
    while exp.More():
        face = TopoDS.Face_s(exp.Current())
        exp.Next()
        try:
            bf = BRepGProp_Face(face)
            g = BRepGProp_Vinert()
            g.SetLocation(o)
            if face.NbChildren() == 0:
                g.Perform(bf, o, eps)
            else:
                g.Perform(bf, BRepGProp_Domain(face), o, eps)
            vol = g.Mass()
            c = g.CentreOfMass()
            m1 = [vol * (c.X() - o.X()), vol * (c.Y() - o.Y()), vol * (c.Z() - o.Z())]
            ii = [g.MomentOfInertia(a) for a in axes]  # about axes through the point
            sq = [0.5 * (ii[1] + ii[2] - ii[0]), 0.5 * (ii[0] + ii[2] - ii[1]), 0.5 * (ii[0] + ii[1] - ii[2])]
            prod = [0.5 * (ii[0] + ii[1]) - ii[3], 0.5 * (ii[1] + ii[2]) - ii[4], 0.5 * (ii[0] + ii[2]) - ii[5]]
            row = [vol, *m1, *sq, *prod]
            out.append(row if all(math.isfinite(x) for x in row) else None)
        except Exception as exc:  # OCCT raises Standard_Failure subclasses on faces it cannot integrate
            raise_if_out_of_memory(exc, "OCCT's integration of a face")
            out.append(None)
    return out


ANALYTIC_SURFACES = ("GeomAbs_Plane", "GeomAbs_Cylinder", "GeomAbs_Cone", "GeomAbs_Sphere", "GeomAbs_Torus")
ANALYTIC_CURVES = ("GeomAbs_Line", "GeomAbs_Circle")


def analytic(shape) -> bool:
    """Every face of ``shape`` is a plane, cylinder, cone, sphere or torus trimmed by lines and
    circles in its parameters: what OCCT's default rule integrates exactly (to round-off)."""
    from OCP.BRepAdaptor import BRepAdaptor_Curve2d, BRepAdaptor_Surface
    from OCP.BRep import BRep_Tool
    from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    faces = TopExp_Explorer(shape, TopAbs_FACE)
    while faces.More():  # over faces and their edges (a handful of OCCT calls each)
        face = TopoDS.Face_s(faces.Current())
        faces.Next()
        if BRepAdaptor_Surface(face, False).GetType().name not in ANALYTIC_SURFACES:
            return False
        edges = TopExp_Explorer(face, TopAbs_EDGE)
        while edges.More():
            edge = TopoDS.Edge_s(edges.Current())
            edges.Next()
            if BRep_Tool.Degenerated_s(edge):
                continue
            if BRepAdaptor_Curve2d(edge, face).GetType().name not in ANALYTIC_CURVES:
                return False
    return True
