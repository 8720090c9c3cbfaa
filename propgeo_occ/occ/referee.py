"""The referee: a third opinion on a volume, an area or a centroid that shares no integration
code with the RIM or with OCCT's BRepGProp.

The shape is tessellated by OCCT's mesher at three chord deflections (4e-3, 1e-3 and 2.5e-4 of
its diagonal), and the polyhedra's volume, area and centroid are summed exactly (the divergence
theorem on each triangle). A smooth surface's chord error falls with the deflection, and so does
the polyhedron's error in each property, to first order: the value is extrapolated to zero
deflection from the two finest (Richardson), and the spread is what that extrapolation moves
plus how far the coarser pair's extrapolation lands from it, doubled. Edges are discretised the
same way (polylines). Meshing attaches triangulations to a shape, so a copy is meshed and the
user's shape is left as it was.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .bounds import shape_diagonal
from .mesh import tessellate

DEFLECTIONS = (4e-3, 1e-3, 2.5e-4)  # of the shape's diagonal


@dataclass(frozen=True, slots=True)
class Referee:
    """The referee's value (a float, or the centroid (3,)), its spread (the same shape), and how
    it was reached. ``what`` is one of "Volume", "Area", "Length" and "Center" throughout."""

    value: float | np.ndarray
    spread: float | np.ndarray
    how: str

    def sides_with(self, ours, theirs, roundoff: float = 0.0) -> str:
        """'ours', 'theirs', 'both' (each within the spread, and ``roundoff``) or 'neither', per
        the worst component."""
        o = np.atleast_1d(np.abs(np.asarray(ours, float) - self.value) <= self.spread + roundoff)
        t = np.atleast_1d(np.abs(np.asarray(theirs, float) - self.value) <= self.spread + roundoff)
        if o.all() and t.all():
            return "both"
        return "ours" if o.all() else "theirs" if t.all() else "neither"


def _polyhedron(v: np.ndarray, t: np.ndarray) -> tuple[float, float, np.ndarray, np.ndarray]:
    """(volume, area, volume centroid, area centroid) of a triangle mesh, summed exactly per
    triangle (signed tetrahedra from the origin; a closed, outward mesh gives its volume)."""
    a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    cross = np.cross(b - a, c - a)
    areas = 0.5 * np.linalg.norm(cross, axis=1)
    six = np.einsum("ij,ij->i", a, np.cross(b, c))  # 6 × the signed tetrahedron volumes
    volume = float(six.sum()) / 6
    area = float(areas.sum())
    vc = ((a + b + c) * six[:, None]).sum(axis=0) / 24 / volume if volume else np.zeros(3)
    ac = ((a + b + c) * areas[:, None]).sum(axis=0) / 3 / area if area else np.zeros(3)
    return volume, area, vc, ac


def _polylines(shape, deflection: float) -> tuple[float, np.ndarray]:
    """(length, centroid) of the shape's edges (each once) as polylines to ``deflection``."""
    from OCP.BRep import BRep_Tool
    from OCP.BRepAdaptor import BRepAdaptor_Curve
    from OCP.GCPnts import GCPnts_QuasiUniformDeflection
    from OCP.TopAbs import TopAbs_EDGE
    from OCP.TopExp import TopExp
    from OCP.TopoDS import TopoDS
    from OCP.TopTools import TopTools_IndexedMapOfShape

    edges = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, TopAbs_EDGE, edges)
    length, moment = 0.0, np.zeros(3)
    for i in range(1, edges.Extent() + 1):  # over edges; each polyline's points taken in one go
        edge = TopoDS.Edge_s(edges.FindKey(i))
        if BRep_Tool.Degenerated_s(edge):
            continue
        pts = GCPnts_QuasiUniformDeflection(BRepAdaptor_Curve(edge), deflection)
        if not pts.IsDone() or pts.NbPoints() < 2:
            continue
        xyz = np.array([[p.X(), p.Y(), p.Z()] for p in (pts.Value(k) for k in range(1, pts.NbPoints() + 1))])
        seg = np.linalg.norm(np.diff(xyz, axis=0), axis=1)
        length += float(seg.sum())
        moment += (0.5 * (xyz[1:] + xyz[:-1]) * seg[:, None]).sum(axis=0)
    return length, (moment / length if length else np.zeros(3))


def _extrapolated(values: list) -> tuple[np.ndarray, np.ndarray]:
    """Richardson to zero deflection (first order in the deflection, which falls 4× a step)
    from the last two values, and its spread (see the module docstring)."""
    v = [np.asarray(x, float) for x in values]
    fine = v[2] + (v[2] - v[1]) / 3
    coarse = v[1] + (v[1] - v[0]) / 3
    return fine, 2 * (np.abs(v[2] - v[1]) / 3 + np.abs(fine - coarse))


def tessellated(shape, what: str) -> Referee | None:
    """The tessellation's opinion on ``what`` ("Volume", "Area" or "Center") of an OCCT (or
    build123d / cadquery) shape; None where it has none (a shape the mesher cannot tessellate,
    or a volume of a mesh that does not close)."""
    from OCP.BRepBuilderAPI import BRepBuilderAPI_Copy
    from OCP.TopAbs import TopAbs_FACE, TopAbs_SOLID
    from OCP.TopExp import TopExp_Explorer

    shape = getattr(shape, "wrapped", shape)
    size = shape_diagonal(shape)
    has = {k: TopExp_Explorer(shape, kind).More() for k, kind in (("solid", TopAbs_SOLID), ("face", TopAbs_FACE))}
    rows = []
    for rel in DEFLECTIONS:
        copy = BRepBuilderAPI_Copy(shape, True, False).Shape()
        if what == "Length" or (what == "Center" and not has["face"]):
            rows.append(_polylines(copy, rel * size))
            continue
        v, t = tessellate(copy, rel * size)
        if not len(t):
            return None
        rows.append(_polyhedron(v, t))
    deflections = ", ".join(f"{d:g}" for d in DEFLECTIONS)
    how = f"tessellation at {deflections} of the diagonal, extrapolated to zero deflection"
    if what == "Length" or (what == "Center" and not has["face"]):
        value, spread = _extrapolated([r[0 if what == "Length" else 1] for r in rows])
        how = how.replace("tessellation", "polylines")
        return Referee(float(value), float(spread), how) if what == "Length" else Referee(value, spread, how)
    if what == "Volume" or (what == "Center" and has["solid"]):
        if not all(r[0] > 0 for r in rows):
            return None
        idx = 0 if what == "Volume" else 2
    else:
        idx = 1 if what == "Area" else 3
    value, spread = _extrapolated([r[idx] for r in rows])
    return Referee(float(value) if value.ndim == 0 else value, float(spread) if spread.ndim == 0 else spread, how)


def integrated_edges(shape, what: str = "Center") -> Referee | None:
    """The length ("Length") or length centroid ("Center") of the shape's edges (each once) by
    adaptive Gauss-Kronrod (scipy's quad) on OCCT's own evaluation of each 3D curve: neither our
    conversion to NURBS nor our rules; the spread is quad's own error bound. None without edges."""
    from OCP.BRep import BRep_Tool
    from OCP.BRepAdaptor import BRepAdaptor_Curve
    from OCP.GeomAbs import GeomAbs_C2
    from OCP.TColStd import TColStd_Array1OfReal
    from OCP.TopAbs import TopAbs_EDGE
    from OCP.TopExp import TopExp
    from OCP.TopoDS import TopoDS
    from OCP.TopTools import TopTools_IndexedMapOfShape
    from OCP.gp import gp_Pnt, gp_Vec
    from scipy.integrate import quad

    edges = TopTools_IndexedMapOfShape()
    TopExp.MapShapes_s(shape, TopAbs_EDGE, edges)
    total, err = np.zeros(4), np.zeros(4)
    for i in range(1, edges.Extent() + 1):  # over edges; quad calls OCCT per point (a referee, run rarely)
        edge = TopoDS.Edge_s(edges.FindKey(i))
        if BRep_Tool.Degenerated_s(edge):
            continue
        curve = BRepAdaptor_Curve(edge)
        n = curve.NbIntervals(GeomAbs_C2)
        cuts = TColStd_Array1OfReal(1, n + 1)
        curve.Intervals(cuts, GeomAbs_C2)
        p, v = gp_Pnt(), gp_Vec()

        def f(t, k):
            curve.D1(t, p, v)
            speed = v.Magnitude()
            return speed if k == 0 else speed * (p.X(), p.Y(), p.Z())[k - 1]

        for j in range(1, n + 1):
            a, b = cuts.Value(j), cuts.Value(j + 1)
            for k in range(4):
                val, e = quad(f, a, b, args=(k,), epsabs=1e-300, epsrel=2e-14, limit=200)
                total[k] += val
                err[k] += e
    if not total[0] > 0:
        return None
    how = "the edges' length integrals by adaptive Gauss-Kronrod on OCCT's curves"
    if what == "Length":
        return Referee(float(total[0]), float(err[0]), how)
    c = total[1:] / total[0]
    spread = err[1:] / total[0] + np.abs(total[1:]) * err[0] / total[0] ** 2
    return Referee(c, spread, how)


def reparametrised(shape, what: str) -> Referee | None:
    """Our own engine on every face of the shape in its other parametrisation
    (:func:`~propgeo_occ.brep.model.transposed_face`: strips, cells and pieces all different),
    with its own estimate as the spread: a check on our quadrature (not on the conversion, which
    the tessellation checks). None for edges, which have no second parametrisation here."""
    from ..brep.model import transposed, transposed_face
    from ..errors import NoVolumeError
    from ..properties import combined, mass_properties as solid_properties, surface_properties
    from .shapes import faces_of, solids_of

    how = "our RIM on every face in its transposed parametrisation"
    try:
        if what == "Area" or what == "Center":
            try:
                solids = solids_of(shape)
            except NoVolumeError:
                solids = []
            if what == "Area" or not solids:
                sp = surface_properties(tuple(transposed_face(f) for f in faces_of(shape)))
                return Referee(sp.area, sp.area_error, how) if what == "Area" else Referee(sp.centroid, sp.centroid_error, how)
        else:
            solids = solids_of(shape)
        parts = [solid_properties(transposed(s)) for s in solids]
        p = parts[0] if len(parts) == 1 else combined(parts)
    except Exception:  # noqa: BLE001 - a referee that cannot run gives no opinion
        return None
    return Referee(p.volume, p.error.volume, how) if what == "Volume" else Referee(p.centroid, p.error.centroid, how)


@dataclass(frozen=True, slots=True)
class Ruling:
    """Who the referee sides with where ours and OCCT's differ beyond our estimate: 'ours',
    'theirs' (OCCT's), 'neither' or 'undecided', with the opinions it rests on."""

    side: str
    what: str
    tessellation: Referee | None
    reparametrised: Referee | None

    @property
    def decisive(self) -> Referee | None:
        """The opinion the ruling rests on (the second, where the tessellation could not tell)."""
        return self.reparametrised if self.reparametrised is not None else self.tessellation

    @property
    def how(self) -> str:
        return self.decisive.how if self.decisive is not None else "no opinion could be formed"

    def to_dict(self) -> dict:
        def one(r):
            return None if r is None else {"value": np.asarray(r.value).tolist(), "spread": np.asarray(r.spread).tolist(),
                                           "how": r.how}

        return {"side": self.side, "what": self.what, "tessellation": one(self.tessellation),
                "reparametrised": one(self.reparametrised)}


def rule(shape, what: str, ours, estimate, theirs) -> Ruling:
    """The referee on one disagreement: the tessellation decides where the two are far enough
    apart for it (more than twice its spread); below that, our engine in the other
    parametrisation decides (or, for edges, Gauss-Kronrod on OCCT's curves), provided the
    tessellation does not contradict ours alone (it shares our conversion, the tessellation
    does not). A tessellation far from both engines is taken for a mesher's failure and set
    aside."""
    ours, theirs, est = (np.atleast_1d(np.asarray(x, float)) for x in (ours, theirs, estimate))
    shape = getattr(shape, "wrapped", shape)
    roundoff = 64 * np.finfo(float).eps * max(shape_diagonal(shape), float(np.max(np.abs(theirs))))
    tess = tessellated(shape, what)
    gap = float(np.max(np.abs(ours - theirs)))
    if tess is not None:
        spread = np.atleast_1d(np.asarray(tess.spread, float))
        if gap > 2 * float(np.max(spread)) + roundoff:
            side = tess.sides_with(ours, theirs, roundoff)
            return Ruling("ours" if side == "ours" else "theirs" if side == "theirs" else "neither", what, tess, None)
        ours_far = np.any(np.abs(ours - tess.value) > spread + est + roundoff)
        theirs_far = np.any(np.abs(theirs - tess.value) > spread + roundoff)
        if ours_far and not theirs_far:  # the tessellation contradicts ours alone
            return Ruling("theirs", what, tess, None)
        if ours_far and theirs_far:  # both far from it: the mesh is not the shape (a mesher's failure)
            tess = None
    if what == "Length" or (what == "Center" and not _has_faces(shape)):
        rep = integrated_edges(shape, what)
    else:
        rep = reparametrised(shape, what)
    if rep is None:
        return Ruling("undecided", what, tess, None)
    r_spread = np.atleast_1d(np.asarray(rep.spread, float)) + roundoff
    ours_ok = np.all(np.abs(ours - rep.value) <= est + r_spread)
    theirs_ok = np.all(np.abs(theirs - rep.value) <= r_spread)
    side = "undecided" if ours_ok and theirs_ok else "ours" if ours_ok else "theirs" if theirs_ok else "neither"
    return Ruling(side, what, tess, rep)


def _has_faces(shape) -> bool:
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer

    return TopExp_Explorer(shape, TopAbs_FACE).More()
