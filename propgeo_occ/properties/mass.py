"""Mass properties of a trimmed-NURBS solid by the RIM: volume, area, centroid, the inertia
tensor (OCCT's convention), principal moments and axes, with an error estimate per quantity."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from ..errors import GeometryError, InwardOrientedError
from ..quadrature import moment_terms
from ..quadrature.solid import SolidSums, integrate_faces
from ..brep import Solid
from ..brep.model import MomentKey
from ..nurbs.scale import NORMAL_MIN, unit_scale_exponent
from ..settings import TOL
from .closure import assess, file_band, moment_errors



def _frozen(a) -> np.ndarray:
    a = np.array(a, dtype=np.float64)
    a.flags.writeable = False
    return a


def _dim(d: int | None):
    """A field's length dimension (metadata read by :func:`map_lengths`); None: not a length."""
    return field(metadata={"dim": d})


def _dim_default(d: int | None, default):
    return field(default=default, metadata={"dim": d})


def _dim_zeros(d: int, shape) -> Any:
    return field(default_factory=lambda: _frozen(np.zeros(shape)), metadata={"dim": d})


@dataclass(frozen=True, slots=True)
class MassErrors:
    """Estimated absolute errors of the matching :class:`MassProperties` fields, and what the
    volume's and the area's are made of (they add up to ``volume`` and ``area``):

    * ``quadrature_*``: the rules' differences (faces and closing pieces);
    * ``rounding_*``: the round-off bound;
    * ``closure_volume``: the closing pieces' shape (another admissible closure differs by no
      more), or, for a solid whose gaps cannot be closed, the first-order gap rule;
    * ``conversion_*``: faces without an exact NURBS form (offset surfaces and others), by the
      measured distance and area-element error of their approximation (0 for exact faces).

    ``closure``: |∮ n dS| / area of the faces with their closing pieces (0 when closed);
    ``gaps``: the area of the pieces closing gaps within the faces' own loops, / area.
    """

    volume: float = _dim(3)
    area: float = _dim(2)
    mass: float = _dim(3)
    centroid: np.ndarray = _dim(1)
    inertia: np.ndarray = _dim(5)
    principal_moments: np.ndarray = _dim(5)
    closure: float = _dim_default(0, 0.0)
    gaps: float = _dim_default(0, 0.0)
    quadrature_volume: float = _dim_default(3, 0.0)
    rounding_volume: float = _dim_default(3, 0.0)
    closure_volume: float = _dim_default(3, 0.0)
    quadrature_area: float = _dim_default(2, 0.0)
    rounding_area: float = _dim_default(2, 0.0)
    conversion_volume: float = _dim_default(3, 0.0)
    conversion_area: float = _dim_default(2, 0.0)

    def to_dict(self) -> dict:
        return {f.name: _plain(getattr(self, f.name)) for f in fields(self)}


@dataclass(frozen=True, slots=True)
class FileBand:
    """How far each quantity can move over the solids the file's tolerances admit (absolute, the
    matching :class:`MassProperties` fields): its boundaries within their edges' deviations, its
    tolerance tubes, and any surface spanning the gaps between its faces (an engine that
    integrates the faces open, as OCCT does, lands inside it). Apart from the error estimate,
    which is what the computation leaves open; zeros for exact geometry
    (:func:`~propgeo_occ.properties.closure.file_band`)."""

    volume: float = _dim_default(3, 0.0)
    area: float = _dim_default(2, 0.0)
    mass: float = _dim_default(3, 0.0)
    centroid: np.ndarray = _dim_zeros(1, 3)
    inertia: np.ndarray = _dim_zeros(5, (3, 3))
    principal_moments: np.ndarray = _dim_zeros(5, 3)

    def to_dict(self) -> dict:
        return {f.name: _plain(getattr(self, f.name)) for f in fields(self)}


@dataclass(frozen=True, slots=True)
class MassProperties:
    """Geometric and mass properties of a solid (all fields computed, none optional).

    Attributes
    ----------
    volume, area, mass : float (area: the faces', as OCCT and CAD systems report it)
    centroid : (3,) float
    inertia : (3, 3) float, about the centroid, axes parallel to the global ones; diagonal
        ∫(y² + z²) dm etc., off-diagonal **minus** the products (−∫xy dm): OCCT's
        ``GProp_GProps.MatrixOfInertia`` convention.
    inertia_origin : (3, 3) float, the same tensor about the global origin.
    principal_moments : (3,) float, ascending; principal_axes : (3, 3), row k is the unit axis of
        moment k (right-handed set).
    radii_of_gyration : (3,) float, ``sqrt(principal_moments / mass)``.
    density : float
    error : per-quantity error estimates
    n_points : surface evaluations of the final rules (all faces, both rules where two are used)
    notes : limits the quadrature really met and how the solid closes, in words (empty when
        every block converged and the faces close to round-off)
    reoriented : the faces pointed inward and were reversed
    closing_area : the area of the ribbons and vertex patches that close the gaps between the
        faces (not part of ``area``; 0 for faces that meet exactly)
    file_precision : how far each quantity can move over the solids the file's tolerances admit
        (:class:`FileBand`), apart from ``error``
    """

    volume: float = _dim(3)
    area: float = _dim(2)
    mass: float = _dim(3)
    centroid: np.ndarray = _dim(1)
    inertia: np.ndarray = _dim(5)
    inertia_origin: np.ndarray = _dim(5)
    principal_moments: np.ndarray = _dim(5)
    principal_axes: np.ndarray = _dim(0)
    radii_of_gyration: np.ndarray = _dim(1)
    density: float = _dim(0)
    error: MassErrors = _dim(None)
    n_points: int = _dim_default(None, 0)
    notes: tuple[str, ...] = _dim_default(None, ())
    reoriented: bool = _dim_default(None, False)
    closing_area: float = _dim_default(2, 0.0)
    file_precision: FileBand = field(default_factory=FileBand, metadata={"dim": None})

    @property
    def principal_axes_defined(self) -> bool:
        """False when two principal moments are equal within their error estimate (a sphere, a
        cube, a cylinder's two transverse moments): the axes are then not unique, only the
        eigenspaces are, and the ones returned are arbitrary."""
        m = self.principal_moments
        gap = float(np.min(np.diff(m))) if m.size > 1 else float("inf")
        return gap > max(TOL.isotropy * float(np.abs(m).max()), 2 * float(np.max(self.error.principal_moments)))

    def to_dict(self) -> dict:
        out = {f.name: _plain(getattr(self, f.name)) for f in fields(self) if f.name not in ("error", "file_precision")}
        out["error"] = self.error.to_dict()
        out["file_precision"] = self.file_precision.to_dict()
        out["notes"] = list(self.notes)
        return out


def _plain(v):
    return v.tolist() if isinstance(v, np.ndarray) else v


def map_lengths(obj, fn):
    """``obj`` (a result dataclass whose fields carry their length dimension: MassProperties,
    MassErrors, SurfaceProperties) with every length-carrying field v of dimension d replaced by
    ``fn(v, d)`` (nested results too): the one mechanism for changes of unit and exact
    power-of-two scaling. Fields without a dimension are kept."""
    changes = {}
    for f in fields(obj):
        d = f.metadata.get("dim")
        v = getattr(obj, f.name)
        if dataclasses.is_dataclass(v):
            changes[f.name] = map_lengths(v, fn)
        elif d:
            out = fn(np.asarray(v, dtype=float), d)
            changes[f.name] = _frozen(out) if np.ndim(v) else float(out)
    return dataclasses.replace(obj, **changes)


def inertia_from_second_moments(s: np.ndarray) -> np.ndarray:
    """(3, 3) matrix of ∫x_i x_j → inertia tensor ``tr(S)·1 − S`` (off-diagonals −∫x_i x_j)."""
    return np.trace(s) * np.eye(3) - s


def _second_moment_matrix(m: np.ndarray) -> np.ndarray:
    """(..., 14) moment vectors → (..., 3, 3) matrices of ∫x_i x_j."""
    xx, yy, zz, xy, yz, xz = np.moveaxis(m[..., 5:11], -1, 0)
    return np.stack([np.stack([xx, xy, xz], -1), np.stack([xy, yy, yz], -1), np.stack([xz, yz, zz], -1)], -2)


def _derived(m: np.ndarray, origin: np.ndarray, density: float) -> dict:
    """All reported quantities from moment vectors about ``origin``: m (14,) or (k, 14), the
    results with the same leading shape."""
    vol = m[..., 1]
    c_rel = m[..., 2:5] / vol[..., None]
    outer = lambda a: a[..., :, None] * a[..., None, :]  # noqa: E731
    s_c = _second_moment_matrix(m) - vol[..., None, None] * outer(c_rel)
    centroid = origin + c_rel
    eye = np.eye(3)
    inertia = density * (np.trace(s_c, axis1=-2, axis2=-1)[..., None, None] * eye - s_c)
    s_o = s_c + vol[..., None, None] * outer(centroid)
    inertia_o = density * (np.trace(s_o, axis1=-2, axis2=-1)[..., None, None] * eye - s_o)
    return {
        "volume": vol, "area": m[..., 0], "mass": density * vol, "centroid": centroid,
        "inertia": inertia, "inertia_origin": inertia_o,
        "principal_moments": (np.linalg.eigvalsh(0.5 * (inertia + np.swapaxes(inertia, -1, -2)))
                              if np.all(np.isfinite(inertia)) else np.full(inertia.shape[:-1], np.nan)),
    }


def principal_frame(inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Principal moments (ascending) and axes (rows, right-handed, signs fixed) of an inertia
    tensor. Raises :class:`GeometryError` for a tensor that is not finite (geometry whose
    integrals overflow double precision: no axes to give)."""
    if not np.all(np.isfinite(inertia)):
        raise GeometryError("the inertia tensor is not finite: the solid's integrals overflow double precision")
    vals, vecs = np.linalg.eigh(0.5 * (inertia + inertia.T))
    axes = vecs.T.copy()
    # Deterministic signs: largest component positive; then make the set right-handed.
    idx = np.argmax(np.abs(axes), axis=1)
    axes *= np.sign(axes[np.arange(3), idx])[:, None]
    if np.linalg.det(axes) < 0:
        axes[2] *= -1
    return vals, axes


def _propagate(m: np.ndarray, dm: np.ndarray, origin: np.ndarray, density: float) -> tuple[dict, dict]:
    """The derived quantities and the first-order propagation of the moment errors ``dm`` to
    each: the sum over moments of |effect of perturbing that moment by its error|."""
    which = np.flatnonzero(dm[:11] > 0)
    batch = np.repeat(m[None], 1 + which.size, axis=0)
    batch[1 + np.arange(which.size), which] += dm[which]  # row 0: the values; row 1+j: moment j perturbed
    d = _derived(batch, origin, density)
    return {k: v[0] for k, v in d.items()}, {k: np.abs(v[1:] - v[:1]).sum(axis=0) for k, v in d.items()}


def solid_origin(solid: Solid) -> np.ndarray:
    """The RIM reference point: the centre of the box of the solid's trimmed faces (it keeps
    the moment sums well conditioned wherever the solid lies; never the centre of an
    untrimmed surface's control net, which may lie far from a small face cut from it)."""
    box = solid.box()
    return 0.5 * (box[0] + box[1])


def moment_sums(solid: Solid, *, gauss_points: int | None = None, rtol: float = TOL.rtol, refine: int = 0,
                origin: np.ndarray | None = None, ruling: str = "parameter") -> SolidSums:
    """The solid's moment integrals (:func:`~propgeo_occ.quadrature.moments.moment_terms` about
    ``origin``, default :func:`solid_origin`), over its faces and the pieces closing the gaps
    between them, computed once and kept on the immutable solid: asking again (another density,
    another closure tolerance, the flipped solid) costs no integration."""
    o = solid_origin(solid) if origin is None else np.asarray(origin, dtype=float)
    key = MomentKey(gauss_points, rtol, refine, o.tobytes(), ruling)
    sums = solid.cache.moments.get(key)
    if sums is None:
        sums = integrate_faces(solid, o, moment_terms, gauss_points=gauss_points, rtol=rtol,
                               polynomial=True, refine=refine, closest=ruling == "closest")
        solid.cache.moments[key] = sums
    return sums


def flipped(solid: Solid) -> Solid:
    """The solid with every face's orientation reversed (a file whose faces point inward). Its
    moment sums are those of ``solid`` negated (the area rows stay), so no integration is redone."""
    out = Solid(tuple(dataclasses.replace(f, reversed=not f.reversed) for f in solid.faces), solid.name)
    neg = lambda a: None if a is None else np.concatenate([a[:1], -a[1:]])  # noqa: E731
    for key, sums in solid.cache.moments.items():
        per_face = sums.per_face.copy()
        per_face[:, 1:] = -per_face[:, 1:]
        out.cache.moments[key] = dataclasses.replace(sums, value=neg(sums.value), per_face=per_face,
                                                     closing=neg(sums.closing))
    return out


RULINGS = ("parameter", "closest")


def open_faces_volume(solid: Solid, point) -> tuple[float, float]:
    """(volume, allowance): the volume the solid's faces alone give about ``point`` (what an
    engine that does not close the gaps between them gets, e.g. OCCT about its vertex
    barycentre): the faces' RIM volume about the solid's origin moved to ``point`` by their
    vector area g, ``V(p) = V(o) − (p − o)·g / 3``, equal to the volume when the faces close;
    and what the pieces closing gaps within the faces' own loops (which such an engine also
    leaves open) can be worth about ``point``."""
    o = solid_origin(solid)
    sums = moment_sums(solid)
    faces = sums.faces_value
    d = np.asarray(point, dtype=float) - o
    v = float(faces[1] - d @ faces[11:14] / 3)
    allowance = float(sums.gap[1] + np.linalg.norm(d) * sums.gap[0] / 3)
    return (v if sums.value[1] > 0 else -v), allowance


def mass_properties(
    solid: Solid,
    density: float = 1.0,
    *,
    gauss_points: int | None = None,
    rtol: float = TOL.rtol,
    closure_tol: float | None = None,
    refine: int = 0,
    origin=None,
    ruling: str = "parameter",
) -> MassProperties:
    """Volume, area, centroid and inertia of ``solid`` by the 3D RIM (paper eq. 42-47).

    Parameters
    ----------
    density : uniform density (mass = density · volume; inertia scales with it)
    gauss_points : force this many Gauss points per span in every direction (the paper used 6);
        by default the order is chosen per face from the integrand's degree and rationality and
        spans are bisected until the a-posteriori estimate is below ``rtol`` of the totals.
    closure_tol : by default the closure policy of :mod:`~propgeo_occ.properties.closure`
        decides (gaps between faces are closed; a solid that cannot be closed but is closed to
        its source's precision gets every property, the gap's effect in the estimate); a number
        is a stricter rule of your own: the largest |∮ n dS| / area accepted.
    refine : start from every quadrature block bisected this many times (a rule 2^refine
        times finer everywhere): for checking the error estimate against a finer rule.
    origin : (3,) the point the integrals are taken about (default: the centre of the trimmed
        faces' box). A closed surface's results do not depend on it, to round-off.
    ruling : how the ribbons closing the gaps between faces are ruled: "parameter" (between the
        points of equal edge parameter, the default) or "closest" (each point joined to the
        closest point of the other face's boundary): two admissible closures, whose difference
        shows what the closure's shape is worth.

    Returns
    -------
    MassProperties : every quantity with its error estimate (``error``), the points used and,
        in ``notes``, any limit the quadrature met and how the solid closes. A solid whose faces
        all point inward is computed with them reversed (``reoriented``, and a note).

    Raises
    ------
    NotClosedError : the faces leave a gap that makes the volume meaningless, or one beyond
        ``closure_tol`` (``gap`` and ``area`` on it)
    InwardOrientedError : the faces enclose no volume (zero within its estimate)
    GeometryError : a non-positive density, an invalid ``gauss_points``, ``origin`` or ``ruling``

    The polynomial moment integrands are exact for polynomial faces at the default orders;
    rational faces converge geometrically and are checked by a second, higher-order rule,
    whose difference (plus a round-off bound) is reported in ``error``.
    """
    density = float(density)
    if not (math.isfinite(density) and density > 0):
        raise GeometryError(f"density must be positive and finite, got {density}")
    if gauss_points is not None and not (isinstance(gauss_points, int) and 1 <= gauss_points <= 200):
        raise GeometryError(f"gauss_points must be an integer in 1..200, got {gauss_points!r}")
    if ruling not in RULINGS:
        raise GeometryError(f"ruling must be one of {', '.join(RULINGS)}, got {ruling!r}")
    if origin is not None:
        origin = np.asarray(origin, dtype=float).reshape(-1)
        if origin.shape != (3,) or not np.all(np.isfinite(origin)):
            raise GeometryError(f"origin must be three finite numbers, got {origin!r}")
    work, k = unit_scaled(solid)
    if k:
        props = mass_properties(work, density, gauss_points=gauss_points, rtol=rtol, closure_tol=closure_tol,
                                refine=refine, origin=None if origin is None else np.ldexp(origin, k), ruling=ruling)
        return _representable(_ldexp_lengths(props, -k), solid)
    origin = solid_origin(solid) if origin is None else origin
    opts = dict(gauss_points=gauss_points, rtol=rtol, refine=refine, origin=origin, ruling=ruling)
    sums = moment_sums(solid, **opts)
    closure = assess(solid, sums, origin, closure_tol)
    notes = list(sums.notes) + ([closure.note] if closure.note else []) + approximation_notes(solid)
    reoriented = False
    if not sums.value[1] > sums.error[1]:
        if not -sums.value[1] > sums.error[1]:
            raise InwardOrientedError(f"{solid.name or 'solid'} encloses no volume ({sums.value[1]:.3g}, "
                                      f"± {sums.error[1]:.2g})", volume=float(sums.value[1]))
        notes.append(f"its faces point inward (volume {sums.value[1]:.6g}): computed with them reversed")
        solid, reoriented = flipped(solid), True
        sums = moment_sums(solid, **opts)  # negated, not redone
    errs = moment_errors(solid, sums, origin)
    m = sums.value.copy()
    m[0] = sums.faces_value[0]  # the area is the faces' (the closing pieces' is reported beside it)
    d, e = _propagate(m, errs.total, origin, density)
    vals, axes = principal_frame(d["inertia"])
    # Weyl: eigenvalues move no more than the matrix norm of the perturbation.
    pm_err = np.maximum(e["principal_moments"], np.linalg.norm(e["inertia"]))
    closing_area = float(sums.closing[0]) if sums.closing is not None else 0.0
    errors = MassErrors(
        float(e["volume"]), float(e["area"]), float(e["mass"]),
        _frozen(e["centroid"]), _frozen(e["inertia"]), _frozen(pm_err),
        closure=float(np.linalg.norm(sums.value[11:14]) / m[0]), gaps=float(sums.gap[0] / m[0]),
        quadrature_volume=float(errs.quadrature[1]), rounding_volume=float(errs.rounding[1]),
        closure_volume=float(errs.closure[1]), quadrature_area=float(errs.quadrature[0]),
        rounding_area=float(errs.rounding[0]), conversion_volume=float(errs.conversion[1]),
        conversion_area=float(errs.conversion[0]),
    )
    _, b = _propagate(m, file_band(solid, sums, origin), origin, density)
    band = FileBand(float(b["volume"]), float(b["area"]), float(b["mass"]), _frozen(b["centroid"]), _frozen(b["inertia"]),
                    _frozen(np.maximum(b["principal_moments"], np.linalg.norm(b["inertia"]))))
    return MassProperties(
        volume=float(d["volume"]), area=float(d["area"]), mass=float(d["mass"]),
        centroid=_frozen(d["centroid"]), inertia=_frozen(d["inertia"]),
        inertia_origin=_frozen(d["inertia_origin"]), principal_moments=_frozen(vals),
        principal_axes=_frozen(axes),
        radii_of_gyration=_frozen(np.sqrt(np.maximum(vals, 0.0) / d["mass"])),
        density=density, error=errors, n_points=sums.n_points, notes=tuple(notes), reoriented=reoriented,
        closing_area=closing_area, file_precision=band,
    )


def approximation_notes(solid: Solid) -> list[str]:
    """The note naming the faces that have no exact NURBS form and how close their conversion
    is (empty when every face is exact)."""
    approx = [f for f in solid.faces if f.approximated > 0 or f.approximated_area > 0]
    if not approx:
        return []
    worst = max(approx, key=lambda f: f.approximated)
    names = ", ".join(f.name or "?" for f in approx[:3]) + (f" and {len(approx) - 3} more" if len(approx) > 3 else "")
    return [f"{len(approx)} face(s) without an exact NURBS form ({names}): converted within {worst.approximated:.2g} "
            f"of the true surface (area element within {max(f.approximated_area for f in approx):.1e}); in the "
            "error estimate"]


def empty_mass_properties(density: float = 1.0) -> MassProperties:
    """What nothing has (an empty compound): zero volume, area and inertia, the centroid at the
    origin, as OCCT gives it; its note says so."""
    z3, z33 = _frozen(np.zeros(3)), _frozen(np.zeros((3, 3)))
    errors = MassErrors(0.0, 0.0, 0.0, z3, z33, z3)
    return MassProperties(0.0, 0.0, 0.0, z3, z33, z33, z3, _frozen(np.eye(3)), z3, float(density), errors,
                          notes=("empty: no solid, so every property is zero (as OCCT gives it)",))


def unit_scaled(solid: Solid) -> tuple[Solid, int]:
    """``(solid · 2^k, k)`` with the scaled solid about unit size, or ``(solid, 0)`` when its
    size is moderate (see :mod:`propgeo_occ.nurbs.scale`); the scaled copy is kept on the solid."""
    k = unit_scale_exponent(solid.control_box())
    if k == 0:
        return solid, 0
    work = solid.cache.scaled.get(k)
    if work is None:
        work = solid.transformed(np.ldexp(np.eye(3), k))
        solid.cache.scaled[k] = work
    return work, k


def _ldexp_lengths(props: MassProperties, e: int) -> MassProperties:
    """``props`` with every length multiplied by 2^e: exact (exponents only) where the result
    is representable, inf or 0 where it is not (see :func:`_representable`)."""
    with np.errstate(over="ignore", under="ignore"):
        return map_lengths(props, lambda v, d: np.ldexp(v, e * d))


def _representable(props: MassProperties, solid: Solid) -> MassProperties:
    """Refuse, naming the quantity, properties that float64 cannot hold: a volume or second
    moment that overflows, or one that falls into the subnormal range (where its digits, and
    those of its error, are lost). Never an inf, NaN or silently rounded-away result."""
    checks = {"volume": props.volume, "area": props.area, "mass": props.mass,
              "inertia": float(np.abs(props.principal_moments).max()),
              "centroid": float(np.abs(props.centroid).max()), "inertia about the origin": float(np.abs(props.inertia_origin).max())}
    size = float(np.ptp(solid.control_box(), axis=0).max())  # not the diagonal: its square may overflow
    for name, v in checks.items():
        if not math.isfinite(v):
            raise GeometryError(f"{solid.name or 'solid'} (size {size:.3g}) is too large for float64: its {name} "
                                "overflows; give it in larger units")
        if name in ("volume", "area", "mass", "inertia") and not abs(v) >= NORMAL_MIN:
            raise GeometryError(f"{solid.name or 'solid'} (size {size:.3g}) is too small for float64: its {name} "
                                f"({v:.3g}) underflows; give it in smaller units")
    return props


def scaled(props, factor: float):
    """The same properties (MassProperties, SurfaceProperties) with every length multiplied by
    ``factor`` (a change of unit)."""
    f = float(factor)
    return map_lengths(props, lambda v, d: v * f**d)


def placement_between(a: np.ndarray | None, b: np.ndarray | None) -> np.ndarray:
    """The rigid motion (4 × 4) taking a body placed by ``a`` to the same body placed by ``b``
    (rigid 4 × 4 placements; None: the identity)."""
    a = np.eye(4) if a is None else np.asarray(a, dtype=float)
    b = np.eye(4) if b is None else np.asarray(b, dtype=float)
    inv = np.eye(4)
    inv[:3, :3] = a[:3, :3].T
    inv[:3, 3] = -a[:3, :3].T @ a[:3, 3]
    return b @ inv


def moved(props: MassProperties, rotation, offset) -> MassProperties:
    """The same body's properties after the rigid motion ``x → R x + t`` (``R`` a rotation): a
    repeated instance of an assembly's part, integrated once. The centroid moves, the inertia
    turns (R I Rᵀ), the principal moments stay; the estimates turn by |R| (a component's bound
    mixes into the others) and gain the round-off of the motion itself."""
    R, t = np.asarray(rotation, dtype=float), np.asarray(offset, dtype=float)
    if not (np.allclose(R @ R.T, np.eye(3), rtol=0, atol=1e-12) and np.linalg.det(R) > 0):
        raise GeometryError("moved() takes a rotation (orthonormal, determinant +1)")
    eps = np.finfo(float).eps
    A = np.abs(R)
    c = R @ props.centroid + t
    inertia = R @ props.inertia @ R.T
    inertia = 0.5 * (inertia + inertia.T)
    e = props.error
    c_err = A @ e.centroid + 4 * eps * (A @ np.abs(props.centroid) + np.abs(t))
    i_err = A @ e.inertia @ A.T + 4 * eps * (A @ np.abs(props.inertia) @ A.T)
    err = dataclasses.replace(e, centroid=_frozen(c_err), inertia=_frozen(i_err))
    fb = props.file_precision
    band = dataclasses.replace(fb, centroid=_frozen(A @ fb.centroid), inertia=_frozen(A @ fb.inertia @ A.T))
    shift = props.mass * (c @ c * np.eye(3) - np.outer(c, c))
    return dataclasses.replace(props, centroid=_frozen(c), inertia=_frozen(inertia), inertia_origin=_frozen(inertia + shift),
                               principal_axes=_frozen(props.principal_axes @ R.T), error=err, file_precision=band)


def combined(parts: list[MassProperties]) -> MassProperties:
    """Properties of several bodies taken together (volumes add; the inertia about the common
    centroid by the parallel-axis theorem). Errors add, the relative closure figures take the
    worst part, and the inertia's error carries what the parts' centroid and mass errors do to
    their parallel-axis terms."""
    if not parts:
        raise GeometryError("nothing to combine")
    mass = math.fsum(p.mass for p in parts)
    vol = math.fsum(p.volume for p in parts)
    c: np.ndarray = np.sum([p.mass * p.centroid for p in parts], axis=0) / mass
    inertia = np.zeros((3, 3))
    shift_err = 0.0
    for p in parts:
        d = p.centroid - c
        inertia += p.inertia + p.mass * (d @ d * np.eye(3) - np.outer(d, d))
        dn = float(np.linalg.norm(d))
        # |δ(m (|d|² I − d dᵀ))| ≤ δm |d|² · 2 + m · 4 |d| |δd| (entrywise bound)
        shift_err += 2 * p.error.mass * dn * dn + 4 * p.mass * dn * float(np.linalg.norm(p.error.centroid))
    vals, axes = principal_frame(inertia)
    sums: dict[str, Any] = {}
    for f in fields(MassErrors):
        vs = [getattr(p.error, f.name) for p in parts]
        sums[f.name] = max(vs) if f.name in ("closure", "gaps") else (
            _frozen(np.sum(vs, axis=0)) if np.ndim(vs[0]) else math.fsum(vs))
    # the combined centroid moves by Σ m_i δc_i / M and by the masses' errors
    sums["centroid"] = _frozen(sum(p.mass * p.error.centroid + p.error.mass * np.abs(p.centroid - c) for p in parts) / mass)
    sums["inertia"] = _frozen(sums["inertia"] + shift_err)
    sums["principal_moments"] = _frozen(np.maximum(sums["principal_moments"] + shift_err,
                                                   np.linalg.norm(sums["inertia"])))
    err = MassErrors(**sums)
    shift = mass * (c @ c * np.eye(3) - np.outer(c, c))
    bands = [p.file_precision for p in parts]
    band_shift = sum(2 * b.mass * float(np.linalg.norm(p.centroid - c)) ** 2
                     + 4 * p.mass * float(np.linalg.norm(p.centroid - c)) * float(np.linalg.norm(b.centroid))
                     for p, b in zip(parts, bands))
    band_inertia = np.sum([b.inertia for b in bands], axis=0) + band_shift
    band = FileBand(math.fsum(b.volume for b in bands), math.fsum(b.area for b in bands), math.fsum(b.mass for b in bands),
                    _frozen(sum(p.mass * b.centroid + b.mass * np.abs(p.centroid - c) for p, b in zip(parts, bands)) / mass),
                    _frozen(band_inertia), _frozen(np.maximum(np.sum([b.principal_moments for b in bands], axis=0)
                                                              + band_shift, np.linalg.norm(band_inertia))))
    return MassProperties(
        volume=vol, area=math.fsum(p.area for p in parts), mass=mass, centroid=_frozen(c), inertia=_frozen(inertia),
        inertia_origin=_frozen(inertia + shift), principal_moments=_frozen(vals), principal_axes=_frozen(axes),
        radii_of_gyration=_frozen(np.sqrt(np.maximum(vals, 0) / mass)), density=parts[0].density, error=err,
        n_points=sum(p.n_points for p in parts), notes=tuple(n for p in parts for n in p.notes),
        reoriented=any(p.reoriented for p in parts), closing_area=math.fsum(p.closing_area for p in parts),
        file_precision=band,
    )
