"""Saint-Venant torsion and flexure of a plane figure by isogeometric BEM on its exact boundary.

The warping function ω (about the centroid) is harmonic with ``∂ω/∂n = y n_x − x n_y`` on every
loop; sectionproperties' shear functions Ψ, Φ solve Poisson problems with polynomial right-hand
sides, split here into a polynomial particular solution and a harmonic rest with Neumann data.
All three harmonic problems share one boundary-element matrix (:mod:`.bem`). Every derived
quantity is a boundary integral:

* ``J = Ixx + Iyy − ∮ ω ∂ω/∂n ds`` (Green: ``∮ ω ∂ω/∂n = ∫∫ |∇ω|²``);
* area integrals of ω times a polynomial p by Green's second identity with ``Δu = p``:
  ``∫∫ ω p dA = ∮ (ω ∂u/∂n − u ∂ω/∂n) ds``;
* ``∫∫ ω² dA`` from the analytic function h = ω + iψ (ψ = r²/2 + c_k on loop k, the constants
  fixed by Cauchy's theorem at a point inside each hole): ``∫∫ h² dA = (1/2i) ∮ z̄ h² dz`` and
  ``∫∫ |h|² dA = (1/2i) ∮ h Φ̄ dz`` with ``∂Φ̄/∂z̄ = h̄`` single-valued (an antiderivative plus a
  logarithm per hole);
* polynomial area integrals ``∫∫ x^a y^b dA = ∮ x^(a+1) y^b n_x /(a+1) ds``.

Each quantity is solved twice, on a coarser and a finer discretisation (fewer nodes per panel,
shallower corner grading); the finer is reported and their difference, plus a round-off bound,
is its error estimate.

Names and conventions are sectionproperties': ``j``, ``gamma`` (about the elastic shear
centre), ``x_se``/``y_se`` (elastic shear centre, Poisson's ratio ``nu``), ``x_st``/``y_st``
(Trefftz), ``a_sx``/``a_sy`` (shear areas); positions here are global (sectionproperties'
``get_sc()``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType
from typing import ClassVar

import numpy as np

from ..errors import SectionError
from ..quadrature.rules import gauss_legendre
from .bem import Boundary, boundary, build_panels, cumulative_matrix, operators
from .figure import PlaneFigure

EPS = np.finfo(float).eps
ORDER = 12            # Gauss nodes per panel of the reported solve
COARSE_ORDER = 8      # ... and of the check solve
DEFAULT_RTOL = 1e-10  # the corner grading aims at this relative accuracy
COARSE_RTOL_FACTOR = 1e4


@dataclass(frozen=True, slots=True)
class TorsionProperties:
    """Torsion and shear properties of a plane figure (sectionproperties' names).

    ``j`` torsion constant; ``gamma`` warping constant (about the elastic shear centre);
    ``x_se, y_se`` elastic shear centre for Poisson's ratio ``nu``; ``x_st, y_st`` Trefftz's shear
    centre; ``a_sx, a_sy`` shear areas (about the centroidal axes). Positions are global.
    ``errors`` holds an absolute error estimate for each; ``unknowns`` the boundary-element
    nodes of the reported solve.
    """

    j: float
    gamma: float
    x_se: float
    y_se: float
    x_st: float
    y_st: float
    a_sx: float
    a_sy: float
    nu: float
    errors: MappingProxyType
    unknowns: int
    note: str = ""

    NAMES: ClassVar[tuple[str, ...]] = ("j", "gamma", "x_se", "y_se", "x_st", "y_st", "a_sx", "a_sy")
    DIMENSION: ClassVar[MappingProxyType] = MappingProxyType(
        {"j": 4, "gamma": 6, "x_se": 1, "y_se": 1, "x_st": 1, "y_st": 1, "a_sx": 2, "a_sy": 2})

    def as_dict(self) -> dict:
        out: dict[str, object] = {k: getattr(self, k) for k in self.NAMES}
        out.update(nu=self.nu, errors=dict(self.errors), unknowns=self.unknowns, note=self.note)
        return out


def torsion_properties(figure: PlaneFigure, *, nu: float = 0.0, rtol: float = DEFAULT_RTOL,
                       geometry=None) -> TorsionProperties:
    """Torsion constant, warping constant, shear centres and shear areas of a connected figure.

    Parameters
    ----------
    figure : the plane figure (one outer loop, any number of holes)
    nu : Poisson's ratio for the elastic shear centre and the shear areas
    rtol : relative accuracy the corner grading aims at (the estimate says what was reached)
    geometry : the figure's :class:`~.properties.SectionProperties`, if already computed

    Raises
    ------
    SectionError : a figure of several separate regions (each is its own member in torsion), or
        one whose boundary cannot be resolved
    """
    check_options(nu, rtol)
    outer = [lp for lp in figure.loops if lp.depth == 0]
    if len(outer) != 1 or any(lp.depth > 1 for lp in figure.loops):
        raise SectionError(f"torsion needs one connected region; this figure has {len(outer)} outer "
                           f"loops{' and islands inside holes' if any(lp.depth > 1 for lp in figure.loops) else ''}")
    if geometry is None:
        from .properties import section_properties
        geometry = section_properties(figure)
    g = geometry
    frame = _Frame.of(figure, g)
    e = frame.e
    fine = _solve(figure, frame, nu, ORDER, rtol)
    coarse = _solve(figure, frame, nu, COARSE_ORDER, min(1e-3, rtol * COARSE_RTOL_FACTOR))
    dim = TorsionProperties.DIMENSION
    values: dict[str, float] = {}
    errors: dict[str, float] = {}
    for k in TorsionProperties.NAMES:
        v, c, r = fine.values[k], coarse.values[k], fine.rounding[k]
        with np.errstate(over="ignore"):
            values[k] = float(np.ldexp(float(v), -e * dim[k]))
            errors[k] = float(np.ldexp(float(abs(v - c) + r), -e * dim[k]))
        if not (math.isfinite(values[k]) and math.isfinite(errors[k])):
            raise SectionError(f"the figure is too large for float64: its {k} overflows")
    for k, c0 in (("x_se", g.cx), ("x_st", g.cx), ("y_se", g.cy), ("y_st", g.cy)):
        values[k] += c0
        errors[k] += g.errors["cx" if k[0] == "x" else "cy"] + EPS * abs(values[k])
    return TorsionProperties(values["j"], values["gamma"], values["x_se"], values["y_se"], values["x_st"],
                             values["y_st"], values["a_sx"], values["a_sy"], nu=nu,
                             errors=MappingProxyType(errors), unknowns=fine.unknowns)


def check_options(nu: float, rtol: float) -> None:
    if not (-1.0 < nu < 0.5):
        raise SectionError(f"Poisson's ratio nu = {nu} is outside (-1, 0.5)")
    if not (1e-15 <= rtol < 1e-2):
        raise SectionError(f"rtol = {rtol} is outside [1e-15, 1e-2)")


@dataclass(frozen=True, slots=True)
class _Frame:
    """Where the solves work: coordinates about the centroid, scaled by 2^e to unit size (exact);
    the centroidal second moments and the area in those units."""

    origin: np.ndarray
    e: int
    ixx: float
    iyy: float
    ixy: float
    area: float

    @classmethod
    def of(cls, figure: PlaneFigure, g) -> "_Frame":
        ctrl = np.concatenate([c.ctrl for c in figure.curves])
        e = -int(math.floor(math.log2(float(np.max(np.ptp(ctrl, axis=0))))))
        ixx, iyy, ixy = (float(np.ldexp(v, 4 * e)) for v in (g.ixx_c, g.iyy_c, g.ixy_c))
        return cls(np.array([g.cx, g.cy]), e, ixx, iyy, ixy, float(np.ldexp(g.area, 2 * e)))

    def boundary(self, figure: PlaneFigure, order: int, rtol: float) -> Boundary:
        return boundary(build_panels(figure, self.origin, self.e, rtol=rtol, size=1.0), order)


def _neumann(b: Boundary, data: np.ndarray) -> np.ndarray:
    """The harmonic functions (N, k) on the boundary with normal derivatives ``data`` (N, k),
    each with ∮ u ds = 0 (the rank-one term fixes the free constant of the Neumann problem)."""
    D, single = operators(b, data)
    D += np.outer(np.ones(b.size), b.w / b.w.sum())
    D[np.diag_indices(b.size)] += 0.5
    return np.linalg.solve(D, single)


def _green(b: Boundary, u: np.ndarray, dudn: np.ndarray, f: np.ndarray, dfdn: np.ndarray) -> float:
    """∫∫ f Δu dA for a harmonic f, from the boundary: ∮ (f ∂u/∂n − u ∂f/∂n) ds."""
    return float(np.sum(b.w * (f * dudn - u * dfdn)))


@dataclass(frozen=True, slots=True)
class _Solution:
    values: dict
    rounding: dict
    unknowns: int


def _solve(figure: PlaneFigure, frame: _Frame, nu: float, order: int, rtol: float) -> _Solution:
    ixx, iyy, ixy, area = frame.ixx, frame.iyy, frame.ixy, frame.area
    b = frame.boundary(figure, order, rtol)
    x, y = b.x[:, 0], b.x[:, 1]
    nx, ny = b.n[:, 0], b.n[:, 1]
    w = b.w
    q = y * nx - x * ny
    r, q2 = x * x - y * y, 2 * x * y
    dn = (ixx * r - ixy * q2) * nx + (ixy * r + ixx * q2) * ny   # d·n
    hn = (-ixy * r + iyy * q2) * nx + (-iyy * r - ixy * q2) * ny  # h·n
    psi_p = -(ixx * x ** 3 - ixy * y ** 3) / 3
    phi_p = -(iyy * y ** 3 - ixy * x ** 3) / 3
    g_psi = 0.5 * nu * dn - (-ixx * x * x * nx + ixy * y * y * ny)
    g_phi = 0.5 * nu * hn - (ixy * x * x * nx - iyy * y * y * ny)
    omega, psi_h, phi_h = _neumann(b, np.column_stack([q, g_psi, g_phi])).T

    def area_int(a: int, c: int) -> float:  # ∫∫ x^a y^c dA
        return float(np.sum(w * x ** (a + 1) * y ** c * nx) / (a + 1))

    def green(u_vals, dudn, f, dfdn) -> float:
        return _green(b, u_vals, dudn, f, dfdn)

    j_def = float(np.sum(w * omega * q))
    ip = ixx + iyy
    j = ip - j_def
    i_w = green((x * x + y * y) / 4, (x * nx + y * ny) / 2, omega, q)
    i_xw = green(x ** 3 / 6, x * x * nx / 2, omega, q)
    i_yw = green(y ** 3 / 6, y * y * ny / 2, omega, q)
    det = ixx * iyy - ixy * ixy
    x_st = (ixy * i_xw - iyy * i_yw) / det
    y_st = (ixx * i_xw - ixy * i_yw) / det
    psi, phi = psi_h + psi_p, phi_h + phi_p
    delta_s = 2 * (1 + nu) * det
    r4 = {k: area_int(*k) for k in ((3, 0), (1, 2), (2, 1), (0, 3), (4, 0), (3, 1), (2, 2), (1, 3), (0, 4))}
    sc_xint = iyy * (r4[3, 0] + r4[1, 2]) + ixy * (r4[2, 1] + r4[0, 3])
    sc_yint = ixx * (r4[2, 1] + r4[0, 3]) + ixy * (r4[3, 0] + r4[1, 2])
    x_se = (0.5 * nu * sc_xint - float(np.sum(w * phi * q))) / delta_s
    y_se = (0.5 * nu * sc_yint + float(np.sum(w * psi * q))) / delta_s
    i_ww = _omega_squared(b, omega, (x * x + y * y) / 2)
    gamma = i_ww - i_w * i_w / area - y_se * i_xw + x_se * i_yw
    # shear deformation coefficients (sectionproperties 6.133, 6.137)
    rr = r4[4, 0] + 2 * r4[2, 2] + r4[0, 4]  # ∫∫ (x² + y²)²
    psi_x = -(ixx * r4[4, 0] - ixy * r4[1, 3]) / 3 + green(x ** 3 / 6, x * x * nx / 2, psi_h, g_psi)
    psi_y = -(ixx * r4[3, 1] - ixy * r4[0, 4]) / 3 + green(y ** 3 / 6, y * y * ny / 2, psi_h, g_psi)
    phi_x = -(iyy * r4[1, 3] - ixy * r4[4, 0]) / 3 + green(x ** 3 / 6, x * x * nx / 2, phi_h, g_phi)
    phi_y = -(iyy * r4[0, 4] - ixy * r4[3, 1]) / 3 + green(y ** 3 / 6, y * y * ny / 2, phi_h, g_phi)
    lap_psi = -2 * (ixx * psi_x - ixy * psi_y)   # ∫∫ Ψ ΔΨ
    lap_phi = -2 * (iyy * phi_y - ixy * phi_x)
    kappa_x = (float(np.sum(w * psi * 0.5 * nu * dn)) - lap_psi
               - nu * (float(np.sum(w * psi * dn)) + 2 * lap_psi) + 0.25 * nu * nu * (ixx * ixx + ixy * ixy) * rr)
    kappa_y = (float(np.sum(w * phi * 0.5 * nu * hn)) - lap_phi
               - nu * (float(np.sum(w * phi * hn)) + 2 * lap_phi) + 0.25 * nu * nu * (iyy * iyy + ixy * ixy) * rr)
    values = dict(j=j, gamma=gamma, x_se=x_se, y_se=y_se, x_st=x_st, y_st=y_st,
                  a_sx=delta_s ** 2 / kappa_x, a_sy=delta_s ** 2 / kappa_y)
    size_w = float(np.sum(w * np.abs(omega * q))) + ip
    rounding = {k: 64 * EPS * math.sqrt(b.size) * s for k, s in (
        ("j", size_w), ("gamma", abs(gamma) + abs(i_ww)), ("x_se", 1.0), ("y_se", 1.0), ("x_st", 1.0),
        ("y_st", 1.0), ("a_sx", abs(values["a_sx"])), ("a_sy", abs(values["a_sy"])))}
    return _Solution(values, rounding, b.size)


# --- ∫∫ ω² dA from the boundary ----------------------------------------------------------------
def _omega_squared(b: Boundary, omega: np.ndarray, psi0: np.ndarray) -> float:
    """``∫∫ ω² dA`` for a harmonic ω given on the boundary with its conjugate ψ = psi0 + c_k on
    loop k (c_k unknown; see the module docstring)."""
    z = b.x[:, 0] + 1j * b.x[:, 1]
    dz = (b.t[:, 0] + 1j * b.t[:, 1]) * b.w  # dz at each node, times its weight
    holes = [k for k in np.unique(b.loop) if _is_hole(b, k)]
    zk = {k: _inside_hole(b, k) for k in holes}
    h = omega + 1j * psi0
    for k in holes:  # Cauchy: ∮ h/(ζ − z_k) dζ = 0 fixes ψ's constant on hole k
        on = b.loop == k
        c = -np.sum(h * dz / (z - zk[k])) / (2 * math.pi)
        h = h + 1j * c.real * on
    a = {k: -np.sum((h * dz)[b.loop == k]) / (2j * math.pi) for k in holes}
    f = h - sum((a[k] / (z - zk[k]) for k in holes), np.zeros_like(z))
    big = _loop_antiderivative(b, f)  # H̃ up to one constant per loop
    for k in holes:
        on = b.loop == k
        e = np.sum(big * dz / (z - zk[k])) / (2j * math.pi)
        big = big + e * on  # e = d_k − d_outer from Cauchy's theorem: the hole's constant made the outer one
    phibar = np.conj(big) + sum((np.conj(a[k]) * np.log(np.abs(z - zk[k]) ** 2) for k in holes), np.zeros_like(z))
    hh = np.sum(np.conj(z) * h * h * dz) / 2j
    habs = np.sum(h * phibar * dz) / 2j
    return float((0.5 * hh + 0.5 * habs).real)


def _is_hole(b: Boundary, k: int) -> bool:
    on = b.loop == k
    return bool(np.sum((b.x[on, 0] * b.n[on, 0]) * b.w[on]) < 0)  # signed area of the loop's region


def _loop_antiderivative(b: Boundary, f: np.ndarray) -> np.ndarray:
    """∫ f dz from each loop's first node along the loop, at every node."""
    p = b.order
    c = cumulative_matrix(p)
    dzdu = (b.t[:, 0] + 1j * b.t[:, 1]) * b.speed
    g = (f * dzdu).reshape(-1, p)
    within = g @ c.T  # from each panel's start
    totals = g @ gauss_legendre(p)[1]
    loops = b.panels.loop
    start = np.zeros(totals.size, dtype=complex)
    for k in np.unique(loops):  # per loop: panel start values by a cumulative sum
        sel = np.flatnonzero(loops == k)
        start[sel] = np.concatenate([[0.0], np.cumsum(totals[sel])[:-1]])
    return (within + start[:, None]).ravel()


HOLE_CANDIDATES = 256  # points tried inside a hole


def _inside_hole(b: Boundary, k: int) -> complex:
    """A point inside hole k, as far from the boundary as the candidates allow, in units of the
    nearest panel's length (the contour integrals about it use the panels' own Gauss rules):
    the hole's centroid and its boundary points moved into the hole by three distances, a
    strided sample of them."""
    on = b.loop == k
    pts = b.x[on]
    ln = b.w[on].sum()
    cands = [pts.mean(axis=0, keepdims=True)]
    for f in (0.3, 0.1, 0.03):
        cands.append(pts + f * ln / (2 * math.pi) * b.n[on])
    c = np.concatenate(cands)
    c = c[np.unique(np.linspace(0, len(c) - 1, min(len(c), 4 * HOLE_CANDIDATES)).astype(int))]
    wind = _winding(b.x[on][:: max(1, on.sum() // 2048)], c)  # the loop's polygon, at most 2048 points
    c = c[np.abs(wind + 1) < 0.5]  # inside the hole (its loop runs clockwise)
    if not len(c):
        raise SectionError("no point inside a hole was found for the warping integrals")
    c = c[np.unique(np.linspace(0, len(c) - 1, min(len(c), HOLE_CANDIDATES)).astype(int))]
    panel_len = np.repeat(b.w.reshape(-1, b.order).sum(axis=1), b.order)
    score = np.array([np.min(np.linalg.norm(b.x - p, axis=1) / panel_len) for p in c])
    best = c[int(np.argmax(score))]
    return complex(best[0], best[1])


def _winding(poly: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Winding numbers of the closed polygon through ``poly`` about each point."""
    d = poly[None] - pts[:, None]
    ang = np.arctan2(d[..., 1], d[..., 0])
    turn = np.diff(np.concatenate([ang, ang[:, :1]], axis=1), axis=1)
    turn = (turn + np.pi) % (2 * np.pi) - np.pi
    return turn.sum(axis=1) / (2 * math.pi)


PLOT_SUBPANELS = 2  # a plot's interior values use each panel split into 2^2 (density interpolated)


def warping_function(figure: PlaneFigure, points: np.ndarray, *, geometry=None, rtol: float = 1e-8) -> np.ndarray:
    """The warping function ω about the centroid (mean over the area removed) at ``points``
    (n, 2) inside the figure, by the representation formula ``ω(x) = ∫ G ∂ω/∂n ds − ∫ ω ∂G/∂n ds``
    on the boundary solution. For pictures: accurate to the solve's tolerance except within a
    sub-panel's length of the boundary, where values are held to the boundary's range (ω is
    harmonic: its extremes are on the boundary). Points outside the figure get meaningless
    values; mask them."""
    from .bem import _kernels, _subdivided_rule, rule_points

    if geometry is None:
        from .properties import section_properties
        geometry = section_properties(figure, warping=False)
    frame = _Frame.of(figure, geometry)
    e, origin = frame.e, frame.origin
    b = frame.boundary(figure, ORDER, rtol)
    x, y = b.x[:, 0], b.x[:, 1]
    q = y * b.n[:, 0] - x * b.n[:, 1]
    omega = _neumann(b, q[:, None])[:, 0]
    mean = _green(b, (x * x + y * y) / 4, (x * b.n[:, 0] + y * b.n[:, 1]) / 2, omega, q) / frame.area
    # the boundary on sub-panels, the density interpolated
    p = b.order
    u, w, interp = _subdivided_rule(p, PLOT_SUBPANELS)
    ys, sp_, ny = rule_points(b.panels.pw, u)
    ws = (w * sp_).ravel()
    om = np.einsum("gj,mj->mg", interp, omega.reshape(-1, p)).ravel()
    qs = (ys[..., 1] * ny[..., 0] - ys[..., 0] * ny[..., 1]).ravel()
    ys, ny = ys.reshape(-1, 2), ny.reshape(-1, 2)
    pts = np.ldexp(np.asarray(points, float) - origin, e)
    out = np.empty(len(pts))
    for s0 in range(0, len(pts), 256):  # chunks of target points
        gk, kk = _kernels(pts[s0:s0 + 256, None], ys[None], ny[None])
        out[s0:s0 + 256] = gk @ (ws * qs) - kk @ (ws * om)
    out = np.clip(out, omega.min(), omega.max())
    return np.ldexp(out - mean, -2 * e)
