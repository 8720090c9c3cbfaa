"""The B-rep data model: a solid is a set of trimmed NURBS faces. Faces from our builders and
faces read from STEP files meet here; nothing downstream knows where a face came from."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import GeometryError
from ..nurbs import ArcParamMap, NurbsCurve, NurbsSurface


@dataclass(frozen=True, slots=True, eq=False)
class TrimmedFace:
    """A NURBS surface restricted to a region of its (u, v) domain.

    Attributes
    ----------
    surface : the underlying NURBS surface
    loops : trimming loops in the (u, v) domain, each a tuple of 2D NURBS curves running head to
        tail, oriented with the face's region on their left (outer loops counter-clockwise, holes
        clockwise, in parameter space). Empty: the face is the whole, untrimmed surface.
    reversed : False when ``S_u × S_v`` points out of the solid, True when it points in.
    name : where the face came from, for messages ("side of segment 12", "face 7 of solid 1").
    param_map : for faces of analytic surfaces read from CAD files, the trimming loops live in
        the surface's angle parameters; ``param_map[k]`` maps trim direction k (0 = u, 1 = v)
        exactly to the NURBS parameter (None: identity).
    approximated : the surface is an approximation (an offset or other non-NURBS surface), with
        the stated tolerance; 0.0 for exact faces.
    tolerance : the largest tolerance of the face's edges in its source (a CAD file: its edges
        and vertices are placed only to within it); 0.0 for exact geometry.
    uncertain_area : Σ over the face's edges of tolerance × length: the area by which the source
        leaves the face's boundary undefined; 0.0 for exact geometry.
    """

    surface: NurbsSurface
    loops: tuple[tuple[NurbsCurve, ...], ...] = ()
    reversed: bool = False
    name: str = ""
    param_map: tuple[ArcParamMap | None, ArcParamMap | None] = (None, None)
    approximated: float = 0.0
    tolerance: float = 0.0
    uncertain_area: float = 0.0

    def __post_init__(self) -> None:
        for k, loop in enumerate(self.loops):
            for c in loop:
                if c.dim != 2:
                    raise GeometryError(f"{self.name or 'face'}: trimming loop {k} has a {c.dim}D curve")

    @property
    def is_trimmed(self) -> bool:
        return bool(self.loops)

    def trim_domain(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """The surface's domain in the trimming loops' parameters."""
        out = []
        for k, (lo, hi) in enumerate(self.surface.domain):
            m = self.param_map[k]
            out.append((lo, hi) if m is None else (m.theta0, m.theta0 + m.sweep))
        return out[0], out[1]

    def trim_knots(self) -> tuple[np.ndarray, np.ndarray]:
        """Interior knot lines of the surface, in the trimming loops' parameters."""
        out = []
        for k, bp in enumerate((self.surface.breakpoints_u(), self.surface.breakpoints_v())):
            inner = bp[1:-1]
            m = self.param_map[k]
            out.append(inner if m is None else m.inverse(inner))
        return out[0], out[1]

    def evaluate(self, u: np.ndarray, v: np.ndarray, derivatives=None) -> tuple[np.ndarray, np.ndarray]:
        """Points (n, 3) and oriented normals ``S_u × S_v`` (n, 3) at trim-space parameters,
        through the parameter maps (chain rule) and the face orientation. ``derivatives(u, v)``
        may stand in for the surface's own evaluator (the quadrature's Bezier-patch form)."""
        jac: np.ndarray | float = self.sign
        if self.param_map[0] is not None:
            u, du = self.param_map[0].forward(u)
            jac = jac * du
        if self.param_map[1] is not None:
            v, dv = self.param_map[1].forward(v)
            jac = jac * dv
        pts, su, sv = (derivatives or self.surface.derivatives)(u, v)
        return pts, np.cross(su, sv) * np.reshape(jac, (-1, 1))

    @property
    def sign(self) -> float:
        return -1.0 if self.reversed else 1.0


@dataclass(frozen=True, slots=True, eq=False)
class Solid:
    """A closed solid bounded by trimmed NURBS faces with consistent outward orientation."""

    faces: tuple[TrimmedFace, ...]
    name: str = ""
    # the quadrature plan and results built for this solid (it is immutable, so they stay valid)
    cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not self.faces:
            raise GeometryError(f"solid {self.name!r} has no faces")

    def transformed(self, matrix: np.ndarray, offset=(0.0, 0.0, 0.0)) -> "Solid":
        """The solid under ``x -> matrix @ x + offset``: exact, acting on control points (trims
        live in parameter space and do not change). ``matrix`` must keep orientation
        (positive determinant), so the faces stay outward."""
        matrix = np.asarray(matrix, dtype=float)
        if np.linalg.slogdet(matrix)[0] <= 0:  # the sign alone: det(1e-160·I) underflows
            raise GeometryError("a solid can only be transformed by an orientation-preserving map")
        length = float(np.exp(np.linalg.slogdet(matrix)[1] / 3))  # the map's mean length scale
        faces = tuple(
            TrimmedFace(f.surface.transformed(matrix, offset), f.loops, f.reversed, f.name, f.param_map,
                        f.approximated * length, f.tolerance * length, f.uncertain_area * length * length)
            for f in self.faces
        )
        return Solid(faces, self.name)

    @property
    def precision(self) -> float:
        """The largest edge tolerance of the solid's source (0 for exact geometry)."""
        return max(f.tolerance for f in self.faces)

    @property
    def uncertain_area(self) -> float:
        """Σ edge tolerance × edge length over the faces: how much area the source leaves
        undefined, which bounds both the closure gap it allows and the area's uncertainty."""
        return math.fsum(f.uncertain_area for f in self.faces)

    @property
    def size(self) -> float:
        """The diagonal of :meth:`control_box`: the length a solid's centroid differences and
        relative tolerances are judged against."""
        box = self.control_box()
        return float(np.linalg.norm(box[1] - box[0]))

    def control_box(self) -> np.ndarray:
        """(2, 3) box of all control points; it contains the solid (convex-hull property)."""
        box = self.cache.get("control_box")
        if box is None:
            pts = np.concatenate([f.surface.ctrl.reshape(-1, 3) for f in self.faces])
            box = np.array([pts.min(0), pts.max(0)])
            box.flags.writeable = False
            self.cache["control_box"] = box
        return box
