"""Exact section properties of a plane figure from its NURBS boundary (the paper's 2D program).

Every area integral is a boundary integral (Green's theorem in its radial form, the 2D RIM):
for a monomial m of degree d about a reference point, ``∫∫ m dA = 1/(d+2) ∮ m (x dy − y dx)``.
The boundary is cut into rational Bezier pieces and integrated with Gauss rules: exact for
polynomial pieces, geometrically convergent for rational ones, with pieces bisected until two
rules agree. Extreme fibres are the exact extrema of ``d·C(t)`` (roots of a Bernstein
polynomial), and plastic neutral axes the lines that bisect the area, found by clipping the
exact boundary against the line: with u the signed distance from the line and v along it,
``A₊ = ∮_{u>0} u dv`` and ``∫_{u>0} u dA = ∮_{u>0} u²/2 dv`` (the line itself contributes
nothing since u = 0 on it), solved for ``A₊ = A/2`` by safeguarded Newton (``dA₊/ds = −L``, the
chord length).

Names follow sectionproperties (``ixx_c``, ``z11_plus``, ``sxx`` ...); ``ixy`` is ∫xy dA.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, fields
from types import MappingProxyType
from typing import Any, ClassVar

import numpy as np

from ..errors import SectionError
from ..nurbs.bezier import (
    bernstein_derivative, bernstein_eval, bernstein_product, bernstein_roots,
    bezier_segments, split_bezier, split_intervals,
)
from ..nurbs import NurbsCurve
from ..nurbs.scale import NORMAL_MIN, unit_scale_exponent
from ..quadrature.rules import gauss_bernstein, gauss_legendre
from ..settings import TOL
from .figure import FigureLoop, PlaneFigure
from .section import Section
from .torsion import TorsionProperties

EPS = np.finfo(float).eps


@dataclass(frozen=True, slots=True)
class SectionProperties:
    """Geometric properties of a plane figure (sectionproperties' names and conventions).

    Global axes: ``qx = ∫y dA``, ``qy = ∫x dA``, ``ixx_g = ∫y² dA``, ``iyy_g = ∫x² dA``,
    ``ixy_g = ∫xy dA``; ``_c`` = about the centroid. Principal axis 1 carries the larger moment
    ``i11_c``; ``phi`` is its angle from x in degrees, in (−90°, 90°]. ``perimeter`` is the outer boundary's
    length (as in sectionproperties), ``boundary_length`` includes the holes.
    Elastic moduli divide by the extreme fibre distance on the exact boundary; plastic moduli
    ``sxx`` ... are about the area-bisecting axes, whose positions are in ``x_pc``, ``y_pc``
    (the global coordinates of the x and y plastic neutral axes) and ``pna_11``, ``pna_22``
    (offsets of the principal plastic neutral axes from the centroid, along axes 2 and 1).
    ``errors`` holds an absolute error estimate for every number (two Gauss rules compared,
    plus a round-off bound).
    """

    area: float
    perimeter: float
    boundary_length: float
    qx: float
    qy: float
    cx: float
    cy: float
    ixx_g: float
    iyy_g: float
    ixy_g: float
    ixx_c: float
    iyy_c: float
    ixy_c: float
    ip_c: float
    i11_c: float
    i22_c: float
    phi: float
    rx_c: float
    ry_c: float
    r11_c: float
    r22_c: float
    zxx_plus: float
    zxx_minus: float
    zyy_plus: float
    zyy_minus: float
    z11_plus: float
    z11_minus: float
    z22_plus: float
    z22_minus: float
    sxx: float
    syy: float
    s11: float
    s22: float
    x_pc: float
    y_pc: float
    pna_11: float
    pna_22: float
    principal_axes_defined: bool
    extreme_fibres: MappingProxyType  # axis -> ((min, max), (point at min, point at max))
    errors: MappingProxyType
    units: str | None = None
    note: str = ""
    torsion: TorsionProperties | None = None  # j, gamma, shear centres, shear areas (warping=True)

    VALUE_NAMES: ClassVar[tuple[str, ...]] = ()  # filled below

    def __getattr__(self, name: str):
        """``j``, ``gamma``, ``x_se`` ... (sectionproperties' names) from the torsion solve."""
        if name in TorsionProperties.NAMES:
            t = object.__getattribute__(self, "torsion")
            if t is None:
                why = object.__getattribute__(self, "note") or "computed with warping=False"
                raise AttributeError(f"{name}: no torsion properties ({why})")
            return getattr(t, name)
        raise AttributeError(name)

    def as_dict(self) -> dict:
        out: dict[str, object] = {f: getattr(self, f) for f in self.VALUE_NAMES}
        out["principal_axes_defined"] = self.principal_axes_defined
        out["extreme_fibres"] = {
            k: {"min": v[0][0], "max": v[0][1], "at_min": list(v[1][0]), "at_max": list(v[1][1])}
            for k, v in self.extreme_fibres.items()
        }
        out["errors"] = dict(self.errors)
        out["max_relative_error"] = self.max_relative_error
        out["units"] = self.units
        out["note"] = self.note
        if self.torsion is not None:
            t = self.torsion
            out.update({k: getattr(t, k) for k in t.NAMES})
            out["errors"] = {**dict(self.errors), **dict(t.errors)}
            out["nu"] = t.nu
            out["warping_unknowns"] = t.unknowns
        return out

    def relative_errors(self) -> dict[str, float]:
        """Each error estimate over the quantity's natural scale: the quantity itself, or, for
        those that vanish by symmetry, the section's size (√A for positions, A√A for first
        moments, the polar moment for products). ``phi`` (degrees) is left out."""
        size = math.sqrt(self.area)
        floor = {"qx": self.area * size, "qy": self.area * size, "ixy_g": self.ip_c, "ixy_c": self.ip_c}
        out: dict[str, float] = {}
        for k in self.VALUE_NAMES:
            if k == "phi":
                continue
            scale = max(abs(getattr(self, k)), floor.get(k, size if k in _POSITIONS else 0.0))
            out[k] = self.errors[k] / scale if scale > 0 else 0.0
        return out

    @property
    def max_relative_error(self) -> float:
        return max(self.relative_errors().values())


_POSITIONS = ("cx", "cy", "x_pc", "y_pc", "pna_11", "pna_22")
SectionProperties.VALUE_NAMES = tuple(
    f.name for f in fields(SectionProperties) if f.type == "float" and f.name not in ("units",)
)


# --- the boundary as Bezier pieces ----------------------------------------------------------
@dataclass(frozen=True, slots=True)
class _Pieces:
    """All Bezier pieces of one degree: homogeneous control (m, p+1, 3), owning loop (m,)."""

    pw: np.ndarray
    loop: np.ndarray
    rational: bool


def _pieces(figure: PlaneFigure, origin: np.ndarray) -> list[_Pieces]:
    by_degree: dict[int, list] = {}
    for li, loop in enumerate(figure.loops):
        for c in loop.curves:
            pw = _shift(bezier_segments(c)[0], origin)  # coordinates about the reference point
            by_degree.setdefault(c.degree, []).append((pw, np.full(pw.shape[0], li), c.is_rational))
    out = []
    for p, items in sorted(by_degree.items()):
        pw = np.concatenate([i[0] for i in items])
        out.append(_Pieces(pw, np.concatenate([i[1] for i in items]), any(i[2] for i in items)))
    return out


def _order(p: int, rational: bool) -> int:
    """Gauss points: exact for polynomial pieces (degree ≤ 4p − 1 integrands), else the fixed
    rational order (checked by the second rule and bisection)."""
    return TOL.rational_order if rational or p > 1 else 2 * p


def _kernels(h: np.ndarray, dh: np.ndarray) -> np.ndarray:
    """Integrands (…, 7): area, x, y, xx, xy, yy kernels of the radial Green form, and speed."""
    w = h[..., 2]
    x, y = h[..., 0] / w, h[..., 1] / w
    xd = (dh[..., 0] - x * dh[..., 2]) / w
    yd = (dh[..., 1] - y * dh[..., 2]) / w
    f = x * yd - y * xd
    return np.stack([f / 2, x * f / 3, y * f / 3, x * x * f / 4, x * y * f / 4, y * y * f / 4,
                     np.hypot(xd, yd)], axis=-1)


def _piece_integrals(pw: np.ndarray, n: int) -> np.ndarray:
    b, db, w = gauss_bernstein(pw.shape[1] - 1, n)
    h = np.einsum("np,mpd->mnd", b, pw)
    dh = np.einsum("np,mpd->mnd", db, pw)
    return np.einsum("n,mnk->mk", w, _kernels(h, dh))


@dataclass(frozen=True, slots=True)
class _Integrals:
    hi: np.ndarray  # (7,) area, Sx, Sy, Mxx, Mxy, Myy, boundary length (about the origin)
    lo: np.ndarray
    roundoff: np.ndarray
    outer_length: tuple[float, float, float]  # hi, lo, roundoff
    pieces: list[_Pieces]


def _fsum(rows: np.ndarray) -> np.ndarray:
    """Column sums without summation error (math.fsum per column)."""
    return np.array([math.fsum(col) for col in np.asarray(rows).T])


def _boundary_integrals(groups: list[_Pieces], n_loops: int, outer: np.ndarray) -> _Integrals:
    hi_sum, lo_sum, absum = np.zeros(7), np.zeros(7), np.zeros(7)
    outer_len = np.zeros(3)
    refined = []
    for g in groups:
        pw, loop = g.pw, g.loop
        n = _order(pw.shape[1] - 1, g.rational)
        exact = not g.rational and pw.shape[1] == 2
        for level in range(TOL.section_max_bisections + 1):  # bisect pieces whose two rules disagree
            hi = _piece_integrals(pw, n + TOL.section_check_extra)
            lo = hi if exact else _piece_integrals(pw, n)
            diff = np.abs(hi - lo)
            scale = np.maximum(np.abs(hi).sum(0), 1e-300)
            bad = np.any(diff > TOL.section_rtol * scale, axis=1)
            if exact or not np.any(bad) or level == TOL.section_max_bisections:
                break
            left, right = split_bezier(pw[bad])
            pw = np.concatenate([pw[~bad], left, right])
            loop = np.concatenate([loop[~bad], loop[bad], loop[bad]])
        refined.append(_Pieces(pw, loop, g.rational))
        hi_sum += _fsum(hi)  # exact sums of the pieces' rounded values: only their own rounding is left
        lo_sum += _fsum(lo)
        absum += np.abs(hi).sum(0)
        is_outer = outer[loop]
        outer_len += [hi[is_outer, 6].sum(), lo[is_outer, 6].sum(), np.abs(hi[is_outer, 6]).sum()]
    return _Integrals(hi_sum, lo_sum, TOL.roundoff * EPS * absum,
                      (outer_len[0], outer_len[1], TOL.roundoff * EPS * outer_len[2]), refined)


# --- extreme fibres ---------------------------------------------------------------------------
def _extremes(groups: list[_Pieces], d: np.ndarray, offset: float):
    """Exact min and max of ``d·x − offset`` over the boundary, and where they are attained."""
    vals, pts = [], []
    for g in groups:
        pw = g.pw
        a = pw[..., :2] @ d
        w = pw[..., 2]
        num = bernstein_product(bernstein_derivative(a), w) - bernstein_product(a, bernstein_derivative(w))
        rows, t = bernstein_roots(num)
        ends = np.concatenate([pw[:, 0], pw[:, -1]])
        cand = [ends[:, :2] / ends[:, 2:]]
        if rows.size:
            h = bernstein_eval(pw[rows], t[:, None])[:, 0]
            cand.append(h[:, :2] / h[:, 2:])
        c = np.concatenate(cand)
        pts.append(c)
        vals.append(c @ d - offset)
    v, p = np.concatenate(vals), np.concatenate(pts)
    i, j = int(np.argmin(v)), int(np.argmax(v))
    return (float(v[i]), float(v[j])), (p[i], p[j])


# --- clipping against a line: plastic neutral axes --------------------------------------------
def _clipped(groups: list[_Pieces], n_dir: np.ndarray, s: float, rules: tuple[int, ...]):
    """For the line ``n·x = s``: ∫_{u>0} dA, ∫_{u>0} u dA (per rule) and the chord length."""
    t_dir = np.array([-n_dir[1], n_dir[0]])
    area, moment, chord = np.zeros(len(rules)), np.zeros(len(rules)), 0.0
    for g in groups:
        pw = g.pw
        w = pw[..., 2]
        u_num = pw[..., :2] @ n_dir - s * w  # u · w as a Bernstein polynomial
        rows, t = bernstein_roots(u_num)
        # intervals between consecutive roots on each piece, keep those with u > 0
        owner, starts, ends = split_intervals(pw.shape[0], rows, t)
        mid = bernstein_eval(u_num[owner], (0.5 * (starts + ends))[:, None])[:, 0]
        keep = mid > 0
        owner, t0, t1 = owner[keep], starts[keep], ends[keep]
        if owner.size == 0:
            continue
        for r, n in enumerate(rules):
            x, wq = gauss_legendre(n)
            tt = t0[:, None] + (t1 - t0)[:, None] * x
            h = bernstein_eval(pw[owner], tt)
            dh = bernstein_eval(bernstein_derivative(pw[owner]), tt)
            xy = h[..., :2] / h[..., 2:]
            dxy = (dh[..., :2] - xy * dh[..., 2:]) / h[..., 2:]
            u = xy @ n_dir - s
            dv = dxy @ t_dir
            jac = (t1 - t0)[:, None] * wq
            area[r] += np.sum(jac * u * dv)
            moment[r] += np.sum(jac * 0.5 * u * u * dv)
        e0 = bernstein_eval(pw[owner], np.stack([t0, t1], axis=1))
        v = (e0[..., :2] / e0[..., 2:]) @ t_dir
        chord += float(np.sum(v[:, 1] - v[:, 0]))
    return area, moment, chord


def _plastic(groups, n_dir, area, lo_hi: tuple[float, float], rules):
    """Plastic modulus about the area-bisecting line normal to ``n_dir`` (coordinates about the
    centroid): returns (modulus per rule, offset s of the line, its error bound)."""
    a, b = lo_hi
    s = 0.0 if a < 0 < b else 0.5 * (a + b)
    target = 0.5 * area
    for _ in range(80):  # safeguarded Newton; a few steps in practice
        ap, _, chord = _clipped(groups, n_dir, s, rules[:1])
        f = ap[0] - target
        if f > 0:
            a = s
        else:
            b = s
        if abs(f) <= 4 * EPS * area or b - a <= 4 * EPS * max(abs(a), abs(b)):
            break
        step = s + f / chord if chord > 0 else 0.5 * (a + b)
        s = step if a < step < b else 0.5 * (a + b)
    ap, mom, _ = _clipped(groups, n_dir, s, rules)
    return 2.0 * mom + s * area, s


# --- the result ---------------------------------------------------------------------------------
def section_properties(figure: PlaneFigure | Section, *, warping: bool = True, nu: float = 0.0,
                       rtol: float | None = None) -> SectionProperties:
    """All section properties of a plane figure, each with an error estimate.

    Parameters
    ----------
    figure : a :class:`Section` (points and signed radii) or a :class:`PlaneFigure` (from a DXF
        drawing or a planar STEP face, see :func:`propgeo_occ.load_figure`)
    warping : also solve Saint-Venant torsion and flexure by boundary elements on the exact
        boundary (:mod:`.torsion`): ``j``, ``gamma``, ``x_se``, ``y_se``, ``x_st``, ``y_st``,
        ``a_sx``, ``a_sy`` in ``.torsion`` and as attributes. A figure of several separate regions
        gets none (with a note).
    nu : Poisson's ratio for the elastic shear centre and the shear areas
    rtol : relative accuracy the torsion solve aims at (default ``torsion.DEFAULT_RTOL``)

    Returns
    -------
    SectionProperties : area, centroid, second moments (global and centroidal), principal
        moments and angle, radii of gyration, elastic and plastic moduli, with ``errors``

    Raises
    ------
    SectionError : a figure that bounds no area
    """
    if isinstance(figure, Section):
        figure = PlaneFigure.from_section(figure)
    if not figure.loops:
        raise SectionError("the figure has no boundary loops")
    k = unit_scale_exponent(np.concatenate([c.ctrl for c in figure.curves]))
    if k == 0:
        geometric = _checked(_section_properties(figure))
    else:
        scaled = PlaneFigure(tuple(FigureLoop(tuple(NurbsCurve(c.degree, c.knots, np.ldexp(c.ctrl, k), c.weights)
                                                    for c in loop.curves), loop.labels, loop.depth)
                                   for loop in figure.loops), figure.units, figure.source, figure.frame)
        geometric = _checked(_rescaled(_section_properties(scaled), -k))
    if not warping:
        return geometric
    from .torsion import DEFAULT_RTOL, check_options, torsion_properties

    rtol = DEFAULT_RTOL if rtol is None else rtol
    check_options(nu, rtol)  # bad options are the caller's error; a figure BEM cannot take is a note
    try:
        t = torsion_properties(figure, nu=nu, rtol=rtol, geometry=geometric)
    except SectionError as exc:
        note = "; ".join(x for x in (geometric.note, f"no torsion properties: {exc}") if x)
        return dataclasses.replace(geometric, note=note)
    return dataclasses.replace(geometric, torsion=t)


_DIMENSION = {"area": 2, "qx": 3, "qy": 3, "phi": 0} | {k: 4 for k in ("ixx_g", "iyy_g", "ixy_g", "ixx_c", "iyy_c", "ixy_c",
                                                                         "ip_c", "i11_c", "i22_c")} \
    | {k: 3 for k in ("zxx_plus", "zxx_minus", "zyy_plus", "zyy_minus", "z11_plus", "z11_minus", "z22_plus", "z22_minus",
                      "sxx", "syy", "s11", "s22")}


def _rescaled(p: SectionProperties, e: int) -> SectionProperties:
    """The same properties with lengths multiplied by 2^e (exact; overflow gives inf)."""
    dim = {k: _DIMENSION.get(k, 1) for k in SectionProperties.VALUE_NAMES}
    with np.errstate(over="ignore", under="ignore"):
        sc = lambda v, d: float(np.ldexp(v, e * d))  # noqa: E731
        fibres = {k: ((sc(v[0][0], 1), sc(v[0][1], 1)), (tuple(sc(x, 1) for x in v[1][0]), tuple(sc(x, 1) for x in v[1][1])))
                  for k, v in p.extreme_fibres.items()}
        values: dict[str, Any] = {k: sc(getattr(p, k), dim[k]) for k in dim}
        return dataclasses.replace(p, **values,
                                   errors=MappingProxyType({k: sc(v, dim.get(k, 1)) for k, v in p.errors.items()}),
                                   extreme_fibres=MappingProxyType(fibres))


def _checked(p: SectionProperties) -> SectionProperties:
    """Never a non-finite or precision-less number as a result: a figure whose properties
    overflow float64, or underflow into its subnormal range (where digits are lost), is
    refused, naming the first quantity that does."""
    for k in SectionProperties.VALUE_NAMES:
        v = getattr(p, k)
        if not math.isfinite(v):
            raise SectionError(f"the figure is too large for float64: its {k} overflows (area {p.area:.3g}); scale the input")
        if k in ("area", "ip_c", "i11_c") and not abs(v) >= NORMAL_MIN:
            raise SectionError(f"the figure is too small for float64: its {k} ({v:.3g}) underflows; scale the input")
    return p


def _section_properties(figure: PlaneFigure) -> SectionProperties:
    """:func:`section_properties` of a figure of moderate size."""
    ctrl = np.concatenate([c.ctrl for c in figure.curves])
    origin = 0.5 * (ctrl.min(0) + ctrl.max(0))
    outer = np.array([not l.is_hole for l in figure.loops])
    groups = _pieces(figure, origin)
    ints = _boundary_integrals(groups, len(figure.loops), outer)
    props: dict[str, float] = {}
    err: dict[str, float] = {}

    def derive(v, outer_len):
        A, Sx, Sy, Mxx, Mxy, Myy, blen = v
        return {"area": A, "cx_o": Sx / A, "cy_o": Sy / A, "ixx_c": Myy - Sy * Sy / A,
                "iyy_c": Mxx - Sx * Sx / A, "ixy_c": Mxy - Sx * Sy / A, "boundary_length": blen,
                "perimeter": outer_len}

    hi = derive(ints.hi, ints.outer_length[0])
    lo = derive(ints.lo, ints.outer_length[1])
    A = hi["area"]
    if not A > 0:
        raise SectionError(f"the figure encloses no area (signed area {A:.3g})")
    r = ints.roundoff
    cxo, cyo = hi["cx_o"], hi["cy_o"]
    rnd = {"area": r[0], "cx_o": (r[1] + abs(cxo) * r[0]) / A, "cy_o": (r[2] + abs(cyo) * r[0]) / A,
           "ixx_c": r[5] + 2 * abs(cyo) * r[2] + cyo * cyo * r[0],
           "iyy_c": r[3] + 2 * abs(cxo) * r[1] + cxo * cxo * r[0],
           "ixy_c": r[4] + abs(cxo) * r[2] + abs(cyo) * r[1] + abs(cxo * cyo) * r[0],
           "boundary_length": r[6], "perimeter": ints.outer_length[2]}
    for k in hi:
        err[k] = abs(hi[k] - lo[k]) + rnd[k]
    ox, oy = origin
    cx, cy = ox + cxo, oy + cyo
    props.update(area=A, perimeter=hi["perimeter"], boundary_length=hi["boundary_length"],
                 cx=cx, cy=cy, qx=A * cy, qy=A * cx,
                 ixx_c=hi["ixx_c"], iyy_c=hi["iyy_c"], ixy_c=hi["ixy_c"])
    err.update(cx=err.pop("cx_o"), cy=err.pop("cy_o"))
    err["qx"] = abs(A) * err["cy"] + abs(cy) * err["area"]
    err["qy"] = abs(A) * err["cx"] + abs(cx) * err["area"]
    props["ixx_g"] = props["ixx_c"] + A * cy * cy
    props["iyy_g"] = props["iyy_c"] + A * cx * cx
    props["ixy_g"] = props["ixy_c"] + A * cx * cy
    e_area, e_cx, e_cy = err["area"], err["cx"], err["cy"]
    for g, c, (a_, ea), (b_, eb) in (("ixx_g", "ixx_c", (cy, e_cy), (cy, e_cy)),
                                      ("iyy_g", "iyy_c", (cx, e_cx), (cx, e_cx)),
                                      ("ixy_g", "ixy_c", (cx, e_cx), (cy, e_cy))):
        err[g] = (err[c] + abs(a_ * b_) * e_area + A * (abs(a_) * eb + abs(b_) * ea)
                  + 4 * EPS * abs(props[g]))
    ixx, iyy, ixy = props["ixx_c"], props["iyy_c"], props["ixy_c"]
    e_sec = err["ixx_c"] + err["iyy_c"] + err["ixy_c"]
    half = 0.5 * (ixx - iyy)
    delta = math.hypot(half, ixy)
    mean = 0.5 * (ixx + iyy)
    defined = delta > max(TOL.isotropy * mean, 4 * e_sec)
    note = ""
    if defined:
        d_minus = -ixy * ixy / (half + delta) if half >= 0 else half - delta  # ixx − i11, stable
        phi = math.degrees(math.atan2(d_minus, ixy))
        # an axis, not a direction: phi and phi ± 180° are the same axis; (−90°, 90°] always
        # (a figure and its copy in another frame, or the same face read from STEP and from DXF,
        # then agree)
        phi = phi - 180.0 if phi > 90.0 else phi + 180.0 if phi <= -90.0 else phi
        err["phi"] = math.degrees(e_sec / (2 * delta))
        i11, i22 = mean + delta, mean - delta
    else:
        phi, err["phi"] = 0.0, 0.0
        i11 = i22 = mean
        note = ("principal moments equal (I11 = I22 within round-off): every centroidal axis is "
                "principal; phi is reported as 0 and the 11/22 axes as x/y")
    props.update(ip_c=ixx + iyy, i11_c=i11, i22_c=i22, phi=phi)
    err["ip_c"] = err["ixx_c"] + err["iyy_c"]
    err["i11_c"] = err["i22_c"] = e_sec
    for name, i_name in (("rx_c", "ixx_c"), ("ry_c", "iyy_c"), ("r11_c", "i11_c"), ("r22_c", "i22_c")):
        props[name] = math.sqrt(props[i_name] / A)
        err[name] = 0.5 * props[name] * (err[i_name] / props[i_name] + err["area"] / A)

    # extreme fibres (coordinates about the centroid; pieces are about the reference point)
    c_o = np.array([cxo, cyo])
    ph = math.radians(phi)
    e1, e2 = np.array([math.cos(ph), math.sin(ph)]), np.array([-math.sin(ph), math.cos(ph)])
    dirs = {"x": np.array([1.0, 0.0]), "y": np.array([0.0, 1.0]), "1": e1, "2": e2}
    fibres = {}
    for k, d in dirs.items():
        (vmin, vmax), (pmin, pmax) = _extremes(ints.pieces, d, float(d @ c_o))
        fibres[k] = ((vmin, vmax), (tuple(pmin + origin), tuple(pmax + origin)))
    size = float(np.max(np.ptp(ctrl, axis=0)))
    e_fib = 16 * EPS * size + max(err["cx"], err["cy"])
    for z, i_name, axis, sign in (("zxx_plus", "ixx_c", "y", 1), ("zxx_minus", "ixx_c", "y", 0),
                                  ("zyy_plus", "iyy_c", "x", 1), ("zyy_minus", "iyy_c", "x", 0),
                                  ("z11_plus", "i11_c", "2", 1), ("z11_minus", "i11_c", "2", 0),
                                  ("z22_plus", "i22_c", "1", 1), ("z22_minus", "i22_c", "1", 0)):
        dist = abs(fibres[axis][0][sign])
        props[z] = props[i_name] / dist
        err[z] = props[z] * (err[i_name] / props[i_name] + e_fib / dist)

    # plastic moduli about the area-bisecting axes
    groups_c = [_Pieces(_shift(g.pw, c_o), g.loop, g.rational) for g in ints.pieces]
    rules = (TOL.rational_order + TOL.section_check_extra, TOL.rational_order)
    for name, axis, d in (("sxx", "y", dirs["y"]), ("syy", "x", dirs["x"]), ("s11", "2", e2), ("s22", "1", e1)):
        mod, s = _plastic(groups_c, d, A, fibres[axis][0], rules)
        props[name] = float(mod[0])
        err[name] = float(abs(mod[0] - mod[1])) + TOL.roundoff * EPS * abs(props[name]) * 4 + \
            props[name] * err["area"] / A
        if name == "sxx":
            props["y_pc"], err["y_pc"] = cy + s, err["cy"] + 8 * EPS * size
        elif name == "syy":
            props["x_pc"], err["x_pc"] = cx + s, err["cx"] + 8 * EPS * size
        else:
            key = "pna_11" if name == "s11" else "pna_22"
            props[key], err[key] = s, max(err["cx"], err["cy"]) + 8 * EPS * size
    return SectionProperties(
        **{k: float(props[k]) for k in SectionProperties.VALUE_NAMES},  # type: ignore[arg-type]  # the float fields
        principal_axes_defined=bool(defined),
        extreme_fibres=MappingProxyType(fibres),
        errors=MappingProxyType({k: float(err[k]) for k in SectionProperties.VALUE_NAMES}),
        units=figure.units,
        note=note,
    )


def _shift(pw: np.ndarray, c: np.ndarray) -> np.ndarray:
    out = pw.copy()
    out[..., :2] -= c * out[..., 2:3]
    return out
