"""Mass properties of a trimmed-NURBS solid by the RIM: volume, area, centroid, the inertia
tensor (OCCT's convention), principal moments and axes, with an error estimate per quantity."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import GeometryError, InwardOrientedError
from ..quadrature import moment_terms
from ..quadrature.solid import SolidSums, integrate_faces
from ..brep import Solid
from ..nurbs.scale import NORMAL_MIN, unit_scale_exponent
from ..settings import TOL
from .closure import assess, moment_errors, tolerance_errors



def _frozen(a) -> np.ndarray:
    a = np.array(a, dtype=np.float64)
    a.flags.writeable = False
    return a


@dataclass(frozen=True, slots=True)
class MassErrors:
    """Estimated absolute errors of the matching :class:`MassProperties` fields."""

    volume: float
    area: float
    mass: float
    centroid: np.ndarray
    inertia: np.ndarray
    principal_moments: np.ndarray
    closure: float = 0.0  # |∮ n dS| / area: how far the faces are from closing (0 for OCCT)
    gaps: float = 0.0  # area the pieces closing gaps between trimming curves may be worth, / area
    # the parts of the area and volume errors that the source's imperfections contribute: the
    # area its edge tolerances leave undefined and what the pieces closing gaps between its
    # p-curves are worth (with what they can do to the volume); the rest is the quadrature's
    tolerance_area: float = 0.0
    tolerance_volume: float = 0.0

    def to_dict(self) -> dict:
        return {
            "volume": self.volume, "area": self.area, "mass": self.mass,
            "centroid": self.centroid.tolist(), "inertia": self.inertia.tolist(),
            "principal_moments": self.principal_moments.tolist(), "closure": self.closure, "gaps": self.gaps,
            "tolerance_area": self.tolerance_area, "tolerance_volume": self.tolerance_volume,
        }


@dataclass(frozen=True, slots=True)
class MassProperties:
    """Geometric and mass properties of a solid (all fields computed, none optional).

    Attributes
    ----------
    volume, area, mass : float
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
    """

    volume: float
    area: float
    mass: float
    centroid: np.ndarray
    inertia: np.ndarray
    inertia_origin: np.ndarray
    principal_moments: np.ndarray
    principal_axes: np.ndarray
    radii_of_gyration: np.ndarray
    density: float
    error: MassErrors
    n_points: int = 0
    notes: tuple[str, ...] = ()
    reoriented: bool = False

    @property
    def principal_axes_defined(self) -> bool:
        """False when two principal moments are equal within their error estimate (a sphere, a
        cube, a cylinder's two transverse moments): the axes are then not unique, only the
        eigenspaces are, and the ones returned are arbitrary."""
        m = self.principal_moments
        gap = float(np.min(np.diff(m))) if m.size > 1 else float("inf")
        return gap > max(TOL.isotropy * float(np.abs(m).max()), 2 * float(np.max(self.error.principal_moments)))

    def to_dict(self) -> dict:
        return {
            "volume": self.volume, "area": self.area, "mass": self.mass, "density": self.density,
            "centroid": self.centroid.tolist(), "inertia": self.inertia.tolist(),
            "inertia_origin": self.inertia_origin.tolist(),
            "principal_moments": self.principal_moments.tolist(),
            "principal_axes": self.principal_axes.tolist(),
            "radii_of_gyration": self.radii_of_gyration.tolist(),
            "error": self.error.to_dict(), "n_points": self.n_points, "notes": list(self.notes),
            "reoriented": self.reoriented,
        }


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
        "principal_moments": np.linalg.eigvalsh(0.5 * (inertia + np.swapaxes(inertia, -1, -2))),
    }


def principal_frame(inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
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
    """The RIM reference point: the centre of the solid's control box (keeps the moment sums
    well conditioned for solids far from the global origin)."""
    box = solid.control_box()
    return 0.5 * (box[0] + box[1])


def moment_sums(solid: Solid, *, gauss_points: int | None = None, rtol: float = TOL.rtol, refine: int = 0) -> SolidSums:
    """The solid's moment integrals (:func:`~propgeo_occ.quadrature.moments.moment_terms` about
    :func:`solid_origin`), computed once and kept on the immutable solid: asking again (another
    density, another closure tolerance, the flipped solid) costs no integration."""
    key = ("moments", gauss_points, rtol, refine)
    sums = solid.cache.get(key)
    if sums is None:
        sums = integrate_faces(solid, solid_origin(solid), moment_terms, gauss_points=gauss_points, rtol=rtol,
                               polynomial=True, refine=refine)
        solid.cache[key] = sums
    return sums


def flipped(solid: Solid) -> Solid:
    """The solid with every face's orientation reversed (a file whose faces point inward). Its
    moment sums are those of ``solid`` negated (the area rows stay), so no integration is redone."""
    out = Solid(tuple(dataclasses.replace(f, reversed=not f.reversed) for f in solid.faces), solid.name)
    for key, sums in list(solid.cache.items()):
        if isinstance(key, tuple) and key[0] == "moments":
            value = sums.value.copy()
            value[1:] = -value[1:]
            per_face = sums.per_face.copy()
            per_face[:, 1:] = -per_face[:, 1:]
            out.cache[key] = dataclasses.replace(sums, value=value, per_face=per_face)
    return out


def mass_properties(
    solid: Solid,
    density: float = 1.0,
    *,
    gauss_points: int | None = None,
    rtol: float = TOL.rtol,
    closure_tol: float | None = None,
    refine: int = 0,
) -> MassProperties:
    """Volume, area, centroid and inertia of ``solid`` by the 3D RIM (paper eq. 42-47).

    Parameters
    ----------
    density : uniform density (mass = density · volume; inertia scales with it)
    gauss_points : force this many Gauss points per span in every direction (the paper used 6);
        by default the order is chosen per face from the integrand's degree and rationality and
        spans are bisected until the a-posteriori estimate is below ``rtol`` of the totals.
    closure_tol : by default the closure policy of :mod:`~propgeo_occ.properties.closure`
        decides (a solid closed to its source's precision gets every property, the gap's effect
        in the estimate); a number is a stricter rule of your own: the largest |∮ n dS| / area
        accepted.
    refine : start from every quadrature block bisected this many times (a rule 2^refine
        times finer everywhere): for checking the error estimate against a finer rule.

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
    GeometryError : a non-positive density or an invalid ``gauss_points``

    The polynomial moment integrands are exact for polynomial faces at the default orders;
    rational faces converge geometrically and are checked by a second, higher-order rule,
    whose difference (plus a round-off bound) is reported in ``error``.
    """
    density = float(density)
    if not (math.isfinite(density) and density > 0):
        raise GeometryError(f"density must be positive and finite, got {density}")
    if gauss_points is not None and not (isinstance(gauss_points, int) and 1 <= gauss_points <= 200):
        raise GeometryError(f"gauss_points must be an integer in 1..200, got {gauss_points!r}")
    work, k = unit_scaled(solid)
    if k:
        props = mass_properties(work, density, gauss_points=gauss_points, rtol=rtol, closure_tol=closure_tol,
                                refine=refine)
        return _representable(_ldexp_lengths(props, -k), solid)
    origin = solid_origin(solid)
    sums = moment_sums(solid, gauss_points=gauss_points, rtol=rtol, refine=refine)
    closure = assess(solid, sums, closure_tol)
    notes = list(sums.notes) + ([closure.note] if closure.note else [])
    reoriented = False
    if not sums.value[1] > sums.error[1]:
        if not -sums.value[1] > sums.error[1]:
            raise InwardOrientedError(f"{solid.name or 'solid'} encloses no volume ({sums.value[1]:.3g}, "
                                      f"± {sums.error[1]:.2g})", volume=float(sums.value[1]))
        notes.append(f"its faces point inward (volume {sums.value[1]:.6g}): computed with them reversed")
        solid, reoriented = flipped(solid), True
        sums = moment_sums(solid, gauss_points=gauss_points, rtol=rtol, refine=refine)  # negated, not redone
    d, e = _propagate(sums.value, moment_errors(solid, sums), origin, density)
    vals, axes = principal_frame(d["inertia"])
    # Weyl: eigenvalues move no more than the matrix norm of the perturbation.
    pm_err = np.maximum(e["principal_moments"], np.linalg.norm(e["inertia"]))
    errors = MassErrors(
        float(e["volume"]), float(e["area"]), float(e["mass"]),
        _frozen(e["centroid"]), _frozen(e["inertia"]), _frozen(pm_err),
        float(np.linalg.norm(sums.value[11:14]) / sums.value[0]), float(sums.gap[0] / sums.value[0]),
        *tolerance_errors(solid, sums),
    )
    return MassProperties(
        volume=float(d["volume"]), area=float(d["area"]), mass=float(d["mass"]),
        centroid=_frozen(d["centroid"]), inertia=_frozen(d["inertia"]),
        inertia_origin=_frozen(d["inertia_origin"]), principal_moments=_frozen(vals),
        principal_axes=_frozen(axes),
        radii_of_gyration=_frozen(np.sqrt(np.maximum(vals, 0.0) / d["mass"])),
        density=density, error=errors, n_points=sums.n_points, notes=tuple(notes), reoriented=reoriented,
    )


def unit_scaled(solid: Solid) -> tuple[Solid, int]:
    """``(solid · 2^k, k)`` with the scaled solid about unit size, or ``(solid, 0)`` when its
    size is moderate (see :mod:`propgeo_occ.nurbs.scale`); the scaled copy is kept on the solid."""
    k = unit_scale_exponent(solid.control_box())
    if k == 0:
        return solid, 0
    work = solid.cache.get(("unit_scaled", k))
    if work is None:
        work = solid.transformed(np.ldexp(np.eye(3), k))
        solid.cache[("unit_scaled", k)] = work
    return work, k


def _ldexp_lengths(props: MassProperties, e: int) -> MassProperties:
    """``props`` with every length multiplied by 2^e: exact (exponents only) where the result
    is representable, inf or 0 where it is not (see :func:`_representable`)."""
    def sc(v, dim: int) -> Any:
        return _frozen(np.ldexp(np.asarray(v, dtype=float), e * dim))

    with np.errstate(over="ignore", under="ignore"):
        er = props.error
        err = MassErrors(float(sc(er.volume, 3)), float(sc(er.area, 2)), float(sc(er.mass, 3)), sc(er.centroid, 1),
                         sc(er.inertia, 5), sc(er.principal_moments, 5), er.closure, er.gaps,
                         float(sc(er.tolerance_area, 2)), float(sc(er.tolerance_volume, 3)))
        return dataclasses.replace(
            props, volume=float(sc(props.volume, 3)), area=float(sc(props.area, 2)), mass=float(sc(props.mass, 3)),
            centroid=sc(props.centroid, 1), inertia=sc(props.inertia, 5), inertia_origin=sc(props.inertia_origin, 5),
            principal_moments=sc(props.principal_moments, 5), radii_of_gyration=sc(props.radii_of_gyration, 1),
            error=err)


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


def scaled(props: MassProperties, factor: float) -> MassProperties:
    """The same properties with every length multiplied by ``factor`` (a change of unit)."""
    f = float(factor)
    e = props.error
    err = MassErrors(e.volume * f**3, e.area * f**2, e.mass * f**3, _frozen(e.centroid * f),
                     _frozen(e.inertia * f**5), _frozen(e.principal_moments * f**5), e.closure, e.gaps,
                     e.tolerance_area * f**2, e.tolerance_volume * f**3)
    return MassProperties(
        volume=props.volume * f**3, area=props.area * f**2, mass=props.mass * f**3,
        centroid=_frozen(props.centroid * f), inertia=_frozen(props.inertia * f**5),
        inertia_origin=_frozen(props.inertia_origin * f**5),
        principal_moments=_frozen(props.principal_moments * f**5), principal_axes=props.principal_axes,
        radii_of_gyration=_frozen(props.radii_of_gyration * f), density=props.density, error=err,
        n_points=props.n_points, notes=props.notes, reoriented=props.reoriented,
    )


def combined(parts: list[MassProperties]) -> MassProperties:
    """Properties of several bodies taken together (volumes add; the inertia about the common
    centroid by the parallel-axis theorem; errors add)."""
    if not parts:
        raise GeometryError("nothing to combine")
    mass = sum(p.mass for p in parts)
    vol = sum(p.volume for p in parts)
    c: np.ndarray = np.sum([p.mass * p.centroid for p in parts], axis=0) / mass
    inertia = np.zeros((3, 3))
    for p in parts:
        d = p.centroid - c
        inertia += p.inertia + p.mass * (d @ d * np.eye(3) - np.outer(d, d))
    vals, axes = principal_frame(inertia)
    err = MassErrors(
        sum(p.error.volume for p in parts), sum(p.error.area for p in parts), sum(p.error.mass for p in parts),
        _frozen(sum(p.error.centroid for p in parts)), _frozen(sum(p.error.inertia for p in parts)),
        _frozen(sum(p.error.principal_moments for p in parts)), max(p.error.closure for p in parts),
        max(p.error.gaps for p in parts), sum(p.error.tolerance_area for p in parts),
        sum(p.error.tolerance_volume for p in parts),
    )
    shift = mass * (c @ c * np.eye(3) - np.outer(c, c))
    return MassProperties(
        volume=vol, area=sum(p.area for p in parts), mass=mass, centroid=_frozen(c), inertia=_frozen(inertia),
        inertia_origin=_frozen(inertia + shift), principal_moments=_frozen(vals), principal_axes=_frozen(axes),
        radii_of_gyration=_frozen(np.sqrt(np.maximum(vals, 0) / mass)), density=parts[0].density, error=err,
        n_points=sum(p.n_points for p in parts), notes=tuple(n for p in parts for n in p.notes),
        reoriented=any(p.reoriented for p in parts),
    )
