"""The B-rep data model: a solid is a set of trimmed NURBS faces. Faces from our builders and
faces read from STEP files meet here; nothing downstream knows where a face came from."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from ..errors import GeometryError
from ..nurbs import ArcParamMap, NurbsCurve, NurbsSurface, find_spans


@dataclass(frozen=True, slots=True, eq=False)
class CoEdge:
    """One use of a B-rep edge by a face: what the gap closure needs to rule a ribbon between
    the two faces that share the edge (:mod:`propgeo_occ.quadrature.closure`).

    Attributes
    ----------
    edge : key of the edge, shared by every use of it within one conversion (a seam is used
        twice by the same face)
    curve : the p-curve in the face's trimming space, in the edge's own direction
    t0, t1 : the edge's parameter range on this face
    pmap : edge parameter ↦ ``curve`` parameter (a conic's angle ↦ its rational arc's
        parameter); None: ``curve`` is parametrised by the edge parameter itself
    same_parameter : ``curve`` at the (mapped) edge parameter t is the face's point of the
        edge's point t (OCCT's SameParameter, checked at conversion); False: only the ends and
        the direction correspond, so a ribbon is ruled by normalised parameter
    forward : the face's loop runs along the edge's direction (with the face's region on the
        left in trimming space, i.e. about ``S_u × S_v``)
    loop, position : the wire and the place in it where the face uses the edge
    degenerated : an edge collapsed to a point (a pole): no ribbon, only its vertex
    deviation : how far the p-curve's image strays from the edge's 3D curve at equal parameter
        (OCCT's measure, doubled for what falls between its samples; inf: not measured)
    length : the edge's 3D length (inf: not measured)
    tolerance : how far the file allows the face's boundary image to be from the edge (its
        stated tolerance, or its vertices' where larger; inf: not known): two faces' images may
        be up to twice this apart, and a wider gap is a defect of the file, not a tolerance gap
    """

    edge: int
    curve: NurbsCurve
    t0: float
    t1: float
    pmap: ArcParamMap | None = None
    same_parameter: bool = True
    forward: bool = True
    loop: int = 0
    position: int = 0
    degenerated: bool = False
    deviation: float = math.inf
    length: float = math.inf
    tolerance: float = math.inf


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
    approximated : the surface is an approximation (an offset or other non-NURBS surface): the
        measured bound on its distance from the true surface; 0.0 for exact faces.
    tolerance : the largest tolerance of the face's edges in its source (a CAD file: its edges
        and vertices are placed only to within it); 0.0 for exact geometry.
    uncertain_area : Σ over the face's edges of tolerance × length: the area by which the source
        leaves the face's boundary undefined; 0.0 for exact geometry.
    uncertain_volume : Σ over the face's edges of ½ deviation² × length: what the same
        deviations can do to the volume of the closed surface (second order, see
        :mod:`propgeo_occ.quadrature.closure`).
    coedges : the face's uses of its B-rep edges (faces read from CAD data), which let the gap
        closure close the solid along them; empty for faces of our own exact builders.
    approximated_area : for an approximated surface, the bound on the relative error of its area
        element (measured with ``approximated``); 0.0 for exact faces.
    """

    surface: NurbsSurface
    loops: tuple[tuple[NurbsCurve, ...], ...] = ()
    reversed: bool = False
    name: str = ""
    param_map: tuple[ArcParamMap | None, ArcParamMap | None] = (None, None)
    approximated: float = 0.0
    tolerance: float = 0.0
    uncertain_area: float = 0.0
    uncertain_volume: float = 0.0
    coedges: tuple[CoEdge, ...] = ()
    approximated_area: float = 0.0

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

    def points(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Points (n, 3) at trim-space parameters, through the parameter maps (no derivatives)."""
        if self.param_map[0] is not None:
            u = self.param_map[0].forward(u)[0]
        if self.param_map[1] is not None:
            v = self.param_map[1].forward(v)[0]
        return self.surface.points(u, v)

    @property
    def sign(self) -> float:
        return -1.0 if self.reversed else 1.0


class PlanKey(NamedTuple):
    """What a quadrature plan was built with."""

    polynomial: bool
    gauss_points: int | None
    refine: int


class ClosureKey(NamedTuple):
    """What a closing surface was built with."""

    refine: int
    closest: bool


class MomentKey(NamedTuple):
    """What a solid's moment sums were integrated with (the origin as its bytes)."""

    gauss_points: int | None
    rtol: float
    refine: int
    origin: bytes
    ruling: str


@dataclass(eq=False, slots=True)
class SolidCache:
    """What is built once for an immutable solid, and stays valid because it is immutable: its
    box and reach, and per settings its quadrature plans, closing surfaces, moment sums and
    unit-scaled copies (values typed by the quadrature floor, which this floor does not see)."""

    box: np.ndarray | None = None
    reach: float | None = None
    plans: dict[PlanKey, Any] = field(default_factory=dict)
    closures: dict[ClosureKey, Any] = field(default_factory=dict)
    moments: dict[MomentKey, Any] = field(default_factory=dict)
    scaled: dict[int, "Solid"] = field(default_factory=dict)  # by the power of two applied


@dataclass(frozen=True, slots=True, eq=False)
class Solid:
    """A closed solid bounded by trimmed NURBS faces with consistent outward orientation."""

    faces: tuple[TrimmedFace, ...]
    name: str = ""
    # the quadrature plan and results built for this solid (it is immutable, so they stay valid)
    cache: SolidCache = field(default_factory=SolidCache, init=False, repr=False, compare=False)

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
                        f.approximated * length, f.tolerance * length, f.uncertain_area * length * length,
                        f.uncertain_volume * length * length * length,
                        tuple(dataclasses.replace(c, deviation=c.deviation * length, length=c.length * length,
                                                  tolerance=c.tolerance * length) for c in f.coedges),
                        f.approximated_area)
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
    def uncertain_volume(self) -> float:
        """Σ ½ deviation² × length over the faces' edges: the volume by which the same
        deviations leave the closed surface undefined."""
        return math.fsum(f.uncertain_volume for f in self.faces)

    @property
    def size(self) -> float:
        """The diagonal of :meth:`box`: the length a solid's centroid differences and relative
        tolerances are judged against."""
        box = self.box()
        return float(np.linalg.norm(box[1] - box[0]))

    def box(self) -> np.ndarray:
        """(2, 3) box that contains the trimmed faces (:func:`trimmed_box` of each), never the
        extent of an untrimmed surface a small face is cut from."""
        box = self.cache.box
        if box is None:
            boxes = np.array([trimmed_box(f) for f in self.faces])
            box = np.array([boxes[:, 0].min(0), boxes[:, 1].max(0)])
            box.flags.writeable = False
            self.cache.box = box
        return box

    def control_box(self) -> np.ndarray:
        """The same box (kept for callers that name it so): see :meth:`box`."""
        return self.box()

    @property
    def reach(self) -> float:
        """The largest |coordinate| of any control point: surface points are combinations of
        control points, so they carry ulps of this (a small face cut from a huge net, a part far
        from the global origin), whatever the solid's own size."""
        r = self.cache.reach
        if r is None:
            r = max(float(np.abs(f.surface.ctrl).max()) for f in self.faces)
            self.cache.reach = r
        return r


def trimmed_box(face: TrimmedFace) -> np.ndarray:
    """(2, 3) box containing a face: the control points that can reach its region.

    The region lies inside the box of its trimming curves' control points (the curves lie in
    their control polygons' hull); mapped to the surface's parameters, that box meets knot spans
    ``i0 … i1`` in u (and likewise in v), over which the surface lies in the hull of control
    points ``i0 − p … i1`` (the strong convex-hull property; weights are positive). An untrimmed
    face is its whole net. Exact containment, no sampling; a plane cut small from a huge
    parameter rectangle gets the box of its own part."""
    s = face.surface
    if not face.loops or not any(face.loops):
        pts = s.ctrl.reshape(-1, 3)
        return np.array([pts.min(0), pts.max(0)])
    uv = np.concatenate([c.ctrl for loop in face.loops for c in loop])
    lo, hi = uv.min(0), uv.max(0)
    rows = []
    for d, (knots, p, (a, b)) in enumerate(((s.knots_u, s.degree_u, s.domain[0]), (s.knots_v, s.degree_v, s.domain[1]))):
        m = face.param_map[d]
        ends = np.array([lo[d], hi[d]])
        if m is not None:
            ends = np.clip(ends, m.theta0, m.theta0 + m.sweep)
            ends = m.forward(ends)[0]
        ends = np.clip(ends, a, b)
        i0, i1 = find_spans(knots, p, ends)
        rows.append(slice(max(int(i0) - p, 0), int(i1) + 1))
    pts = s.ctrl[rows[0], rows[1]].reshape(-1, 3)
    if s.degree_u == 1 and s.degree_v == 1 and pts.shape[0] == 4 and not s.is_rational:
        # a bilinear patch (planes): the exact image of the parameter box
        pts = _bilinear_corners(s, face, lo, hi)
    return np.array([pts.min(0), pts.max(0)])


def _bilinear_corners(s, face: TrimmedFace, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The bilinear patch's images of the corners of the parameter box (the patch over that box
    is their bilinear interpolation, so it lies in their hull)."""
    (a0, a1), (b0, b1) = s.domain
    u = np.clip(np.array([lo[0], hi[0]]), a0, a1) if face.param_map[0] is None else np.array([a0, a1])
    v = np.clip(np.array([lo[1], hi[1]]), b0, b1) if face.param_map[1] is None else np.array([b0, b1])
    su = (u - a0) / (a1 - a0) if a1 > a0 else np.zeros(2)
    tv = (v - b0) / (b1 - b0) if b1 > b0 else np.zeros(2)
    c = s.ctrl
    wu = np.stack([1 - su, su], axis=1)  # (2 corners, 2 controls)
    wv = np.stack([1 - tv, tv], axis=1)
    return np.einsum("ia,jb,abd->ijd", wu, wv, c).reshape(4, 3)


def _swapped(curve: NurbsCurve) -> NurbsCurve:
    """A 2D curve with its coordinates exchanged (u ↔ v), same parametrisation."""
    return NurbsCurve.trusted(curve.degree, curve.knots, curve.ctrl[:, ::-1], curve.weights)


def transposed_face(face: TrimmedFace) -> TrimmedFace:
    """The same face in the other parametrisation, (u, v) → (v, u): the surface's net
    transposed, every trimming loop with its coordinates exchanged and run the other way (the
    exchange mirrors the plane, so the region stays on the loops' left), the normal's sign kept
    by flipping ``reversed`` (S_v × S_u = −S_u × S_v), and every coedge mirrored with it (its
    curve's coordinates exchanged, its direction against the new loops, its place in them
    reversed). The point set and every property are the same; the quadrature that integrates it
    is not (strips run the other way, other cells, other pieces): a second opinion on the face."""
    s = face.surface
    surface = NurbsSurface.trusted(s.degree_v, s.degree_u, s.knots_v, s.knots_u, s.ctrl.transpose(1, 0, 2), s.weights.T)
    loops = tuple(tuple(_swapped(c).reversed() for c in reversed(loop)) for loop in face.loops)
    sizes: dict[int, int] = {}
    for c in face.coedges:
        sizes[c.loop] = max(sizes.get(c.loop, 0), c.position + 1)
    coedges = tuple(dataclasses.replace(c, curve=_swapped(c.curve), forward=not c.forward,
                                        position=sizes[c.loop] - 1 - c.position) for c in face.coedges)
    return dataclasses.replace(face, surface=surface, loops=loops, reversed=not face.reversed,
                               param_map=(face.param_map[1], face.param_map[0]), coedges=coedges)


def transposed(solid: Solid) -> Solid:
    """The solid with every face in its transposed parametrisation (:func:`transposed_face`)."""
    return Solid(tuple(transposed_face(f) for f in solid.faces), solid.name)
