"""OCCT tessellations (BRepMesh) as triangle arrays, and the mass properties a mesh-based tool
would report from them (trimesh): the error a mesh makes, shown beside the exact numbers."""

from __future__ import annotations

import math

import numpy as np


def tessellate(shape, deflection: float, angular: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (n, 3) and outward triangles (m, 3) of ``shape`` meshed with the given linear
    ``deflection`` (absolute, model units) and angular deflection (radians)."""
    v, t, _ = tessellate_faces(shape, deflection, angular)
    return v, t


def tessellate_faces(shape, deflection: float, angular: float = 0.5) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`tessellate` with the face of each triangle (m,): its index in the shape's face
    order (TopExp_Explorer's, the order our converted solids keep)."""
    from OCP.BRep import BRep_Tool
    from OCP.BRepMesh import BRepMesh_IncrementalMesh
    from OCP.TopAbs import TopAbs_FACE, TopAbs_REVERSED
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopLoc import TopLoc_Location
    from OCP.TopoDS import TopoDS

    shape = getattr(shape, "wrapped", shape)
    BRepMesh_IncrementalMesh(shape, deflection, False, angular, True)
    verts, tris, owner, offset, index = [], [], [], 0, -1
    exp = TopExp_Explorer(shape, TopAbs_FACE)
    while exp.More():  # a loop over faces: each face's triangulation is copied in one go
        face = TopoDS.Face_s(exp.Current())
        index += 1
        loc = TopLoc_Location()
        tri = BRep_Tool.Triangulation_s(face, loc)
        exp.Next()
        if tri is None:
            continue
        trsf = loc.Transformation()
        pts = [tri.Node(i).Transformed(trsf) for i in range(1, tri.NbNodes() + 1)]
        v = np.array([[p.X(), p.Y(), p.Z()] for p in pts])
        t = np.array([tri.Triangle(i).Get() for i in range(1, tri.NbTriangles() + 1)], dtype=int) - 1
        if face.Orientation() == TopAbs_REVERSED:
            t = t[:, ::-1]
        verts.append(v)
        tris.append(t + offset)
        owner.append(np.full(len(t), index))
        offset += len(v)
    if not verts:
        return np.zeros((0, 3)), np.zeros((0, 3), int), np.zeros(0, int)
    return np.concatenate(verts), np.concatenate(tris), np.concatenate(owner)


def mesh_properties(shape, deflection: float) -> dict:
    """trimesh's volume, area, centroid and inertia (about the centroid) of the tessellation,
    with whether the mesh is watertight (a mesh tool's numbers are meaningless otherwise)."""
    import trimesh

    v, t = tessellate(shape, deflection)
    mesh = trimesh.Trimesh(v, t, process=True)
    watertight = bool(mesh.is_watertight)
    out = {"deflection": deflection, "triangles": int(len(mesh.faces)), "watertight": watertight,
           "area": float(mesh.area)}
    if len(mesh.faces):
        out["volume"] = float(mesh.volume)
        out["centroid"] = [float(x) for x in mesh.center_mass] if mesh.volume != 0 else [math.nan] * 3
        out["inertia"] = mesh.moment_inertia.tolist()
    return out


def face_outlines(shape, faces, deflection: float) -> list[np.ndarray]:
    """Polylines (k, 3) of the edges of the given faces of ``shape`` (indices in TopExp order),
    discretised to ``deflection``: outlines for pictures."""
    from OCP.BRepAdaptor import BRepAdaptor_Curve
    from OCP.GCPnts import GCPnts_QuasiUniformDeflection
    from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    shape = getattr(shape, "wrapped", shape)
    wanted, out, index = set(int(i) for i in faces), [], -1
    exp = TopExp_Explorer(shape, TopAbs_FACE)
    while exp.More():
        index += 1
        face = exp.Current()
        exp.Next()
        if index not in wanted:
            continue
        edges = TopExp_Explorer(face, TopAbs_EDGE)
        while edges.More():
            edge = TopoDS.Edge_s(edges.Current())
            edges.Next()
            try:
                curve = BRepAdaptor_Curve(edge)
                pts = GCPnts_QuasiUniformDeflection(curve, deflection)
            except Exception:  # a degenerate edge (no 3D curve): nothing to draw
                continue
            if not pts.IsDone() or pts.NbPoints() < 2:
                continue
            xyz = [pts.Value(i) for i in range(1, pts.NbPoints() + 1)]
            out.append(np.array([[p.X(), p.Y(), p.Z()] for p in xyz]))
    return out
