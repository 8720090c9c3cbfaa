"""OCCT tessellations (BRepMesh) as triangle arrays, and the mass properties a mesh-based tool
would report from them (trimesh): the error a mesh makes, shown beside the exact numbers."""

from __future__ import annotations

import math

import numpy as np


def tessellate(shape, deflection: float, angular: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (n, 3) and outward triangles (m, 3) of ``shape`` meshed with the given linear
    ``deflection`` (absolute, model units) and angular deflection (radians)."""
    from OCP.BRep import BRep_Tool
    from OCP.BRepMesh import BRepMesh_IncrementalMesh
    from OCP.TopAbs import TopAbs_FACE, TopAbs_REVERSED
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopLoc import TopLoc_Location
    from OCP.TopoDS import TopoDS

    shape = getattr(shape, "wrapped", shape)
    BRepMesh_IncrementalMesh(shape, deflection, False, angular, True)
    verts, tris, offset = [], [], 0
    exp = TopExp_Explorer(shape, TopAbs_FACE)
    while exp.More():  # a loop over faces: each face's triangulation is copied in one go
        face = TopoDS.Face_s(exp.Current())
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
        offset += len(v)
    if not verts:
        return np.zeros((0, 3)), np.zeros((0, 3), int)
    return np.concatenate(verts), np.concatenate(tris)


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
