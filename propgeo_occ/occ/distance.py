"""Exact point-to-shape distances by OCCT's BRepExtrema, the independent check of
:mod:`propgeo_occ.translation.distance` on the few points its projections leave unsettled."""

from __future__ import annotations

import numpy as np


class ExactDistance:
    """Distances from points (model coordinates) to the faces of ``shape`` (OCCT, mm):
    ``x_mm = matrix @ x + offset``, distances returned × ``factor`` (model units per mm of
    the shape). The faces, not the solid: a point inside a solid is at its distance to the
    boundary, not 0."""

    def __init__(self, shape, matrix=np.eye(3), offset=(0.0, 0.0, 0.0), factor: float = 1.0):
        from OCP.BRep import BRep_Builder
        from OCP.BRepExtrema import BRepExtrema_DistShapeShape
        from OCP.TopAbs import TopAbs_FACE
        from OCP.TopExp import TopExp_Explorer
        from OCP.TopoDS import TopoDS_Compound

        comp = TopoDS_Compound()
        b = BRep_Builder()
        b.MakeCompound(comp)
        exp = TopExp_Explorer(shape, TopAbs_FACE)
        while exp.More():
            b.Add(comp, exp.Current())
            exp.Next()
        self._dss = BRepExtrema_DistShapeShape()
        self._dss.LoadS2(comp)
        self.matrix = np.asarray(matrix, float)
        self.offset = np.asarray(offset, float)
        self.factor = float(factor)
        self.calls = 0

    def __call__(self, points: np.ndarray) -> np.ndarray:
        from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeVertex
        from OCP.gp import gp_Pnt

        pts = np.asarray(points, float).reshape(-1, 3) @ self.matrix.T + self.offset
        out = np.empty(len(pts))
        for k, p in enumerate(pts):  # one OCCT query per point: only the few the projections left
            self._dss.LoadS1(BRepBuilderAPI_MakeVertex(gp_Pnt(*map(float, p))).Vertex())
            out[k] = self._dss.Value() if self._dss.Perform() and self._dss.IsDone() else np.inf
        self.calls += len(pts)
        return out * self.factor
