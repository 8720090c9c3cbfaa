"""The quadrature as a product: points, weights and unit outward normals on the exact trimmed
faces of a solid (and on the pieces that close the gaps between them), for surface integrals of
any field, with an error estimate from a second rule.

The rule is the one the solid's moments use (:func:`~propgeo_occ.quadrature.solid.integrate_faces`):
Gauss on Bezier blocks of the trimmed cells, refined until the moments reach ``rtol``, and the
nested line rule on the trimming pieces. The line rule integrates along the trimming curve, so
its weights are signed (Σ w f ≈ ∫ f dA holds; a weight is not a patch of area).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..brep import Solid
from ..brep.model import ClosureKey, PlanKey
from ..errors import PropgeoError
from ..quadrature.blocks import PROBE
from ..quadrature.moments import moment_terms
from ..quadrature.solid import integrate_faces
from ..settings import TOL

EPS = np.finfo(float).eps
# bisections a block may take for a user's field: refinement is local (only the blocks whose two
# rules disagree split), so a peak 2^-30 of a face wide (a point that near the surface) is followed
FIELD_MAX_REFINE = 30


@dataclass(frozen=True, slots=True)
class SurfaceIntegral:
    """∫ f dA (or ∫ F·n dA): ``value`` (scalar or array, f's shape) and ``error``, its estimate
    (the two rules' difference and a round-off bound, elementwise); ``notes``: limits the
    refinement met, in words."""

    value: float | np.ndarray
    error: float | np.ndarray
    notes: tuple[str, ...] = ()


def surface_integral(solids: list[Solid], f, *, flux: bool = False, rtol: float = TOL.rtol,
                     closure: bool = True) -> SurfaceIntegral:
    """∫ f dA (``flux``: ∫ F·n dA) over the boundaries of ``solids``, refined for f itself:
    every block is bisected until its two rules agree on f to ``rtol`` of the sum of
    |contributions| (or the bisection limit, said in the notes), as the moments are. ``f(x)``
    or ``f(x, n)`` maps (n, 3) points (and unit outward normals) to (n,) or (n, ...) values; for
    a flux, to (n, 3) vectors."""
    if not rtol > 0:
        raise PropgeoError(f"rtol must be positive, got {rtol!r}")
    shape: list[tuple] = []
    normals = _takes_normals(f)

    def terms(x: np.ndarray, normal: np.ndarray) -> np.ndarray:
        da = np.sqrt((normal * normal).sum(axis=0))
        unit = normal / np.where(da > 0, da, 1.0)
        pts, n = (x + origin[:, None]).T, unit.T
        if flux:
            return np.einsum("ij,ij->i", _vectors(f, pts), normal.T)[None]
        vals = np.asarray(f(pts, n) if normals else f(pts), dtype=float)
        if vals.shape[:1] != (pts.shape[0],):
            raise PropgeoError(f"the field must give one value (or array) per point: {pts.shape[0]} points, "
                               f"got an array of shape {vals.shape}")
        if not shape:
            shape.append(vals.shape[1:])
        return vals.reshape(len(pts), -1).T * da

    value: Any = 0.0
    error: Any = 0.0
    notes: list[str] = []
    for solid in solids:
        origin = 0.5 * (solid.box()[0] + solid.box()[1])
        sums = integrate_faces(solid, origin, terms, rtol=rtol, polynomial=False, closure=closure,
                               max_refine=FIELD_MAX_REFINE)
        value, error = value + sums.value, error + sums.error
        notes += sums.notes
    dims = shape[0] if shape and not flux else ()
    out = lambda a: float(np.reshape(a, dims)) if dims == () else np.reshape(a, dims)  # noqa: E731
    return SurfaceIntegral(out(value), out(error), tuple(notes))


@dataclass(frozen=True, slots=True)
class Rule:
    """One quadrature rule over the boundary: points (n, 3), weights (n,), unit outward normals
    (n, 3), the face of each point (n,; -1 for the closing pieces) and its parameters (n, 2) on
    that face's surface (the NURBS surface it is integrated on; NaN on the closing pieces)."""

    points: np.ndarray
    weights: np.ndarray
    normals: np.ndarray
    face: np.ndarray
    uv: np.ndarray

    def apply(self, f) -> tuple[np.ndarray, np.ndarray]:
        """(Σ w f, Σ |w f|) for f(x) or f(x, n): (n, 3) points (and unit normals) → (n, ...) values."""
        vals = np.asarray(f(self.points, self.normals) if _takes_normals(f) else f(self.points), dtype=float)
        if vals.shape[:1] != (len(self.weights),):
            raise PropgeoError(f"the field must give one value (or array) per point: {len(self.weights)} points, "
                               f"got an array of shape {vals.shape}")
        w = self.weights.reshape((-1,) + (1,) * (vals.ndim - 1))
        return (w * vals).sum(axis=0), np.abs(w * vals).sum(axis=0)


@dataclass(frozen=True, slots=True)
class BoundaryQuadrature:
    """Quadrature points of a solid's boundary (see the module docstring).

    Attributes
    ----------
    points : (n, 3) float; weights : (n,) float (signed, see above); normals : (n, 3) unit outward
    face : (n,) int, the face of each point (an index into ``face_names``); -1: a closing piece
    uv : (n, 2) each point's parameters on its face's surface (``face.surface``, the exact NURBS
        surface integrated; for faces read from STEP, our NURBS form of OCCT's surface); NaN on
        the closing pieces
    face_names : the faces' names ("face k of <body>" for faces read from CAD data)
    face_area_error : (n_faces,) the rule's error estimate for each face's area
    closure : whether the pieces closing the gaps between faces are included
    lower : the second rule the estimates come from (the rule the refinement compared with)
    factor : 2 where the value rule is the lower one (a fixed ``order``), else 1
    far : 1 + the largest |coordinate| the points carry ulps of over the solid's size (the
        round-off bound's scale, as the moments have it)
    """

    points: np.ndarray
    weights: np.ndarray
    normals: np.ndarray
    face: np.ndarray
    uv: np.ndarray
    face_names: tuple[str, ...]
    face_area_error: np.ndarray
    closure: bool
    lower: Rule
    factor: float = 1.0
    far: float = 1.0

    @property
    def rule(self) -> Rule:
        return Rule(self.points, self.weights, self.normals, self.face, self.uv)

    def __len__(self) -> int:
        return len(self.weights)

    def integrate(self, f) -> SurfaceIntegral:
        """∫ f dA over the boundary; ``f(x)`` or ``f(x, n)`` maps (n, 3) points (and their unit
        outward normals) to (n,) or (n, ...) values: scalar, vector and tensor fields."""
        hi, ab = self.rule.apply(f)
        lo, _ = self.lower.apply(f)
        return SurfaceIntegral(_plain(hi), _plain(self.factor * np.abs(hi - lo) + _rounding(ab, self.far)))

    def flux(self, field) -> SurfaceIntegral:
        """∫ F·n dA over the boundary; ``field`` maps (n, 3) points to (n, 3) vectors."""
        return self.integrate(lambda x, n: np.einsum("ij,ij->i", _vectors(field, x), n))

    def save(self, path: str | Path) -> Path:
        """Write the rule to ``path``: ``.npz`` (numpy arrays and the face names) or ``.vtu``
        (a VTK point cloud with weight, normal and face as point data, for ParaView)."""
        from ..io import atomic_path

        path = Path(path)
        suffix = path.suffix.lower()
        if suffix not in (".npz", ".vtu"):
            raise PropgeoError(f"{path}: the output must end in .npz or .vtu")
        with atomic_path(path, suffix=suffix) as tmp:
            if suffix == ".npz":
                with open(tmp, "wb") as fh:
                    np.savez(fh, points=self.points, weights=self.weights, normals=self.normals, face=self.face, uv=self.uv,
                             face_names=np.array(self.face_names, dtype=str), face_area_error=self.face_area_error)
            else:
                _write_vtu(tmp, self)
        return path


def _takes_normals(f) -> bool:
    """Whether ``f`` takes (x, n) rather than x alone."""
    import inspect

    try:
        params = [p for p in inspect.signature(f).parameters.values()
                  if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD) and p.default is p.empty]
    except (TypeError, ValueError):  # a builtin or a ufunc: one argument
        return False
    return len(params) >= 2


def _rounding(abs_sum, far: float):
    """The round-off bound of a sum of |contributions| ``abs_sum``, as the solid's integrals
    take it (:func:`~propgeo_occ.quadrature.solid.integrate_faces`)."""
    return TOL.roundoff * EPS * abs_sum * far


def _far(solid: Solid) -> float:
    return 1.0 + solid.reach / max(solid.size, np.finfo(float).tiny)


def _vectors(field, x: np.ndarray) -> np.ndarray:
    v = np.asarray(field(x), dtype=float)
    if v.shape != x.shape:
        raise PropgeoError(f"the vector field must give one 3-vector per point: {len(x)} points, got shape {v.shape}")
    return v


def _plain(v):
    return float(v) if np.ndim(v) == 0 else v


def boundary_quadrature_of(solids: list[Solid], *, order: int | None = None, rtol: float = TOL.rtol,
                           closure: bool = True) -> BoundaryQuadrature:
    """The boundary rule of ``solids`` taken together (see :class:`BoundaryQuadrature`).
    ``order``: a fixed Gauss rule of that many points per direction on every block (no
    refinement); else refined until the solids' moments reach ``rtol``. ``closure``: include
    the pieces closing the gaps between faces (what makes Σ w (x·n)/3 the volume of a file's
    solid whose faces do not quite meet)."""
    if order is not None and (int(order) != order or order < 1):
        raise PropgeoError(f"order must be a positive number of Gauss points, got {order!r}")
    if not rtol > 0:
        raise PropgeoError(f"rtol must be positive, got {rtol!r}")
    his: list[Rule] = []
    los: list[Rule] = []
    names: list[str] = []
    errors: list[np.ndarray] = []
    far = 1.0
    for solid in solids:
        hi, lo, err = _solid_rules(solid, order, rtol, closure, base=len(names))
        his.append(hi)
        los.append(lo)
        errors.append(err)
        names += [f.name or f"face {k + 1}" + (f" of {solid.name}" if solid.name else "") for k, f in enumerate(solid.faces)]
        far = max(far, _far(solid))
    hi, lo = _joined(his), _joined(los)
    return BoundaryQuadrature(hi.points, hi.weights, hi.normals, hi.face, hi.uv, tuple(names), np.concatenate(errors),
                              closure, lo, 2.0 if order else 1.0, far)


def _joined(rules: list[Rule]) -> Rule:
    return Rule(*(np.concatenate([getattr(r, k) for r in rules]) for k in ("points", "weights", "normals", "face", "uv")))


def _node_chunks(solid: Solid, order, rtol, closure, base: int, value: bool):
    """The nodes of one solid's value rule (``value``) or of its other rule, chunk by chunk:
    (x (3, n), area-element normal (3, n), parametric weight (n,), face (n,), offset by
    ``base``; -1 on the closing pieces). The plan is the moments' refinement with no direction
    taken as exact (a user's field is no polynomial): every block has two rules, whose
    difference is the estimate."""
    origin = 0.5 * (solid.box()[0] + solid.box()[1])
    integrate_faces(solid, origin, moment_terms, gauss_points=order, rtol=rtol, polynomial=False, closure=closure)
    plan = solid.cache.plans[PlanKey(False, order, 0)]
    for group in plan.groups:
        blocks = group.blocks
        if np.any(blocks.gap == PROBE):  # blocks that only measure a gap are no part of the rule
            blocks = blocks.take(np.flatnonzero(blocks.gap != PROBE))
        if not len(blocks):
            continue
        raised = group.rule.raised()
        r = (group.rule if order else raised) if value else (raised if order else group.rule)
        for x, n, w, b, uv in blocks.nodes(r.a, r.b, origin):
            yield x + origin[:, None], n, w, blocks.face[b] + base, uv
    surface = solid.cache.closures.get(ClosureKey(0, False)) if closure else None
    if surface is not None and not surface.empty:
        keep = surface.rule >= 1 if value else surface.rule != 1
        yield (surface.x[:, keep], surface.n[:, keep], surface.w[keep], np.full(int(keep.sum()), -1),
               np.full((int(keep.sum()), 2), np.nan))


def boundary_chunks(solids: list[Solid], *, order: int | None = None, rtol: float = TOL.rtol,
                    closure: bool = True):
    """The value rule of :func:`boundary_quadrature_of`, streamed: :class:`Rule` chunks of at
    most ``CHUNK_POINTS`` points (by face group; face indices as in the whole rule), so that a
    large file's rule never has to be held at once. No estimate comes with them."""
    base = 0
    for solid in solids:
        for chunk in _node_chunks(solid, order, rtol, closure, base, True):
            yield _rule([chunk])
        base += len(solid.faces)


def _solid_rules(solid: Solid, order, rtol, closure, base: int) -> tuple[Rule, Rule, np.ndarray]:
    """(the value rule, the other rule, per-face area error) of one solid, its face indices
    offset by ``base``."""
    hi, lo = (_rule(list(_node_chunks(solid, order, rtol, closure, base, v))) for v in (True, False))
    n_faces = len(solid.faces)
    area = [np.bincount(r.face[r.face >= 0] - base, r.weights[r.face >= 0], minlength=n_faces) for r in (hi, lo)]
    ab = np.bincount(hi.face[hi.face >= 0] - base, np.abs(hi.weights[hi.face >= 0]), minlength=n_faces)
    err = (2.0 if order else 1.0) * np.abs(area[0] - area[1]) + _rounding(ab, _far(solid))
    return hi, lo, err


def _rule(parts: list) -> Rule:
    """One rule from node chunks (x (3, n), area-element normal (3, n), parametric weight, face):
    weights times |normal|, unit normals; points where the area element vanishes (a pole, a
    collapsed edge) carry no weight and are left out."""
    if not parts:
        z = np.zeros((0, 3))
        return Rule(z, np.zeros(0), z, np.zeros(0, int), np.zeros((0, 2)))
    x = np.concatenate([p[0] for p in parts], axis=1)
    n = np.concatenate([p[1] for p in parts], axis=1)
    w = np.concatenate([p[2] for p in parts])
    face = np.concatenate([p[3] for p in parts]).astype(int)
    uv = np.concatenate([p[4] for p in parts])
    da = np.sqrt((n * n).sum(axis=0))
    keep = (da > 0) & (w != 0)
    return Rule(np.ascontiguousarray(x[:, keep].T), w[keep] * da[keep], np.ascontiguousarray((n[:, keep] / da[keep]).T),
                face[keep], uv[keep])


def _write_vtu(path, q: BoundaryQuadrature) -> None:
    """A VTK XML UnstructuredGrid of vertex cells, with point data: weight, normal, face, uv
    (NaN on the closing pieces). Arrays in VTK's inline binary form (base64 of a 32-bit byte
    count and the little-endian values), which carries NaN and every float64 exactly."""
    import base64

    n = len(q)

    def data(name, values, vtk_type, dtype, components=1):
        raw = np.ascontiguousarray(values, dtype=dtype).tobytes()
        payload = base64.b64encode(np.uint32(len(raw)).tobytes() + raw).decode("ascii")
        named = f' Name="{name}"' if name else ""
        return (f'<DataArray type="{vtk_type}"{named} NumberOfComponents="{components}" format="binary">'
                f"{payload}</DataArray>\n")

    with open(path, "w", encoding="ascii") as fh:
        fh.write('<?xml version="1.0"?>\n<VTKFile type="UnstructuredGrid" version="0.1" byte_order="LittleEndian" '
                 'header_type="UInt32">\n'
                 f'<UnstructuredGrid><Piece NumberOfPoints="{n}" NumberOfCells="{n}">\n'
                 '<PointData Scalars="weight" Normals="normal">\n'
                 + data("weight", q.weights, "Float64", "<f8") + data("normal", q.normals, "Float64", "<f8", 3)
                 + data("face", q.face, "Int32", "<i4") + data("uv", q.uv, "Float64", "<f8", 2)
                 + '</PointData>\n<Points>\n' + data("", q.points, "Float64", "<f8", 3) + '</Points>\n<Cells>\n'
                 + data("connectivity", np.arange(n), "Int32", "<i4") + data("offsets", np.arange(1, n + 1), "Int32", "<i4")
                 + data("types", np.ones(n), "UInt8", "u1")
                 + '</Cells>\n</Piece></UnstructuredGrid>\n</VTKFile>\n')


def double_layer(p):
    """The field (x − p) / |x − p|³ whose flux through a closed surface is the solid angle it
    subtends at ``p`` (3,): 4π for a point inside the bounded material, 0 outside."""
    p = np.asarray(p, dtype=float)

    def field(x):
        d = x - p
        return d / (np.einsum("ij,ij->i", d, d) ** 1.5)[:, None]

    return field


def solid_angle_sum(q: BoundaryQuadrature, p) -> SurfaceIntegral:
    """The potential of a uniform double layer at ``p`` on the rule ``q``: ∫ (x − p)·n / |x − p|³ dA."""
    return q.flux(double_layer(p))


__all__ = ["BoundaryQuadrature", "Rule", "SurfaceIntegral", "boundary_chunks", "boundary_quadrature_of", "double_layer",
           "solid_angle_sum", "surface_integral"]
