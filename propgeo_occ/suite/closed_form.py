"""Closed-form properties of extruded and revolved sections, independent of the NURBS path.

Section integrals ∫∫ x^a y^b dA come from Green's theorem evaluated exactly on each segment:
on a line the integrand is a polynomial in the chord parameter (integrated exactly in power
form); on an arc, x = cx + r cos θ and y = cy + r sin θ make it a trigonometric polynomial,
expanded as a Laurent polynomial in e^{iθ} and integrated term by term. The solids' moments
then follow from those by Pappus-Guldinus-type formulas (extrusion: products with powers of
the length; revolution: products with ∫cos^i φ sin^j φ dφ over the sweep).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.polynomial import Polynomial

from ..properties.mass import inertia_from_second_moments
from ..sections import Section


@dataclass(frozen=True, slots=True)
class _Piece:
    """A segment in a given frame: a line (start, end) or an arc (center, radius, angles)."""

    start: np.ndarray
    end: np.ndarray
    center: np.ndarray | None = None
    radius: float = 0.0
    start_angle: float = 0.0
    sweep: float = 0.0

    @property
    def is_arc(self) -> bool:
        return self.center is not None


def _pieces(section: Section, origin=(0.0, 0.0), direction=(1.0, 0.0)) -> list[_Piece]:
    """The section's segments in the frame whose x axis runs along ``direction`` from
    ``origin``. Arc data are mapped directly (centre, start angle), never recomputed from the
    mapped end points, so half circles stay exact."""
    o = np.asarray(origin, float)
    d = np.asarray(direction, float)
    d = d / math.hypot(*d)
    rot = np.array([d, [-d[1], d[0]]])
    turn = math.atan2(d[1], d[0])
    out = []
    for loop in section.loops:
        for s in loop.segments:
            a, b = rot @ (s.start - o), rot @ (s.end - o)
            if s.is_arc:
                out.append(_Piece(a, b, rot @ (s.center - o), abs(s.radius), s.start_angle - turn, s.sweep))
            else:
                out.append(_Piece(a, b))
    return out


def _line_term(seg: _Piece, a: int, b: int) -> float:
    """∫ x^(a+1) y^b / (a+1) dy along a straight segment."""
    (x0, y0), (x1, y1) = seg.start, seg.end
    x = Polynomial([x0, x1 - x0])
    y = Polynomial([y0, y1 - y0])
    integrand = x ** (a + 1) * y**b * (y1 - y0) / (a + 1)
    anti = integrand.integ()
    return float(anti(1.0) - anti(0.0))


def _laurent_mul(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Product of Laurent polynomials stored centred (index k ↔ power k − (len−1)/2)."""
    return np.convolve(p, q)


def _arc_term(seg: _Piece, a: int, b: int) -> float:
    """∫ x^(a+1) y^b / (a+1) dy along an arc, exactly (trigonometric polynomial)."""
    c, r = seg.center, seg.radius
    th0 = seg.start_angle
    th1 = th0 + seg.sweep
    # x = cx + r/2 (z + 1/z), y = cy + r/(2i) (z − 1/z), dy/dθ = r/2 (z + 1/z): coefficients of z^-1, z^0, z^1.
    x = np.array([r / 2, c[0], r / 2], dtype=complex)
    y = np.array([-r / (2j), c[1], r / (2j)], dtype=complex)
    dy = np.array([r / 2, 0.0, r / 2], dtype=complex)
    poly = dy
    for _ in range(a + 1):
        poly = _laurent_mul(poly, x)
    for _ in range(b):
        poly = _laurent_mul(poly, y)
    half = (len(poly) - 1) // 2
    k = np.arange(-half, half + 1)
    total = poly[half] * (th1 - th0)
    nz = k != 0
    total += np.sum(poly[nz] * (np.exp(1j * k[nz] * th1) - np.exp(1j * k[nz] * th0)) / (1j * k[nz]))
    return float(total.real) / (a + 1)


def section_monomial(pieces: list[_Piece], a: int, b: int) -> float:
    """∫∫ x^a y^b dA over the region bounded by oriented loops (material on the left)."""
    return math.fsum(_arc_term(s, a, b) if s.is_arc else _line_term(s, a, b) for s in pieces)


def section_moment(section: Section, a: int, b: int) -> float:
    """∫∫ x^a y^b dA over ``section``, exactly."""
    return section_monomial(_pieces(section), a, b)


def _clip_upper(seg: _Piece) -> list[_Piece]:
    """The parts of a piece with y > 0 (exact crossing points of lines and arcs with y = 0)."""
    if seg.is_arc:
        c, r = seg.center, seg.radius
        ratio = -c[1] / r
        cuts = []
        if -1 < ratio < 1:
            for th in (math.asin(ratio), math.pi - math.asin(ratio)):
                f = ((th - seg.start_angle) * math.copysign(1, seg.sweep)) % (2 * math.pi) / abs(seg.sweep)
                if 0 < f < 1:
                    cuts.append(f)
        fr = [0.0, *sorted(cuts), 1.0]
        out = []
        for f0, f1 in zip(fr[:-1], fr[1:]):
            # a generic interior point (not the middle: that is where a tangent touches)
            th_mid = seg.start_angle + (f0 + (f1 - f0) / math.pi) * seg.sweep
            if c[1] + r * math.sin(th_mid) > 0:
                a0, a1 = seg.start_angle + f0 * seg.sweep, seg.start_angle + f1 * seg.sweep
                p0 = c + r * np.array([math.cos(a0), math.sin(a0)])
                p1 = c + r * np.array([math.cos(a1), math.sin(a1)])
                out.append(_Piece(p0, p1, c, r, a0, (f1 - f0) * seg.sweep))
        return out
    y0, y1 = seg.start[1], seg.end[1]
    if y0 >= 0 and y1 >= 0:
        return [seg]
    if y0 <= 0 and y1 <= 0:
        return []
    t = y0 / (y0 - y1)
    mid = seg.start + t * (seg.end - seg.start)
    return [_Piece(mid, seg.end)] if y1 > 0 else [_Piece(seg.start, mid)]


def clipped_moment(section: Section, a: int, b: int, origin=(0.0, 0.0), direction=(1.0, 0.0)) -> float:
    """∫∫ x'^a y'^b dA over the part of ``section`` with y' > 0, in the frame whose x' axis runs
    along ``direction`` from ``origin`` (exact). The clipping line y' = 0 adds nothing to the
    ∮ x^(a+1) y^b dy form, so only the clipped boundary pieces are summed."""
    pieces = [q for s in _pieces(section, origin, direction) for q in _clip_upper(s)]
    return section_monomial(pieces, a, b)


def perimeter(section: Section) -> float:
    return math.fsum(s.length for loop in section.loops for s in loop.segments)


@dataclass(frozen=True, slots=True)
class ClosedForm:
    """Closed-form volume, surface area, centroid and centroidal inertia (OCCT convention)."""

    volume: float
    area: float
    centroid: np.ndarray
    inertia: np.ndarray

    def as_dict(self) -> dict:
        return {"volume": self.volume, "area": self.area, "centroid": self.centroid.tolist(), "inertia": self.inertia.tolist()}


def _from_moments(vol: float, area: float, first: np.ndarray, second: np.ndarray) -> ClosedForm:
    c = first / vol
    s_c = second - vol * np.outer(c, c)
    return ClosedForm(vol, area, c, inertia_from_second_moments(s_c))


def extruded(section: Section, length: float) -> ClosedForm:
    """``section`` in z = 0 extruded by ``length`` along +z."""
    segs = _pieces(section)
    m = {(a, b): section_monomial(segs, a, b) for a, b in ((0, 0), (1, 0), (0, 1), (2, 0), (0, 2), (1, 1))}
    L = length
    A = m[0, 0]
    vol = L * A
    first = np.array([L * m[1, 0], L * m[0, 1], L * L / 2 * A])
    xz, yz = L * L / 2 * m[1, 0], L * L / 2 * m[0, 1]
    second = np.array([
        [L * m[2, 0], L * m[1, 1], xz],
        [L * m[1, 1], L * m[0, 2], yz],
        [xz, yz, L**3 / 3 * A],
    ])
    return _from_moments(vol, 2 * A + L * perimeter(section), first, second)


def revolved(section: Section, axis_point, axis_direction, angle_deg: float = 360.0) -> ClosedForm:
    """``section`` revolved by ``angle_deg`` about the in-plane line through ``axis_point``
    along ``axis_direction`` (right-hand rule)."""
    a = np.asarray(axis_point, float)
    d = np.asarray(axis_direction, float)
    d = d / math.hypot(*d)
    n = np.array([-d[1], d[0]])
    local = _pieces(section, a, d)  # (x, y) -> (h, ρ)
    lo, hi = section.extent(n)
    sigma = 1.0 if hi - n @ a > section.tol else -1.0
    # Work about the point of the axis level with the centroid, so that only the radial offset
    # of the centroid (inherent to the revolution) costs cancellation.
    h_bar = section_monomial(local, 1, 1) / section_monomial(local, 0, 1)
    a = a + h_bar * d
    local = _pieces(section, a, d)
    th = math.radians(angle_deg)
    m = {k: sigma * section_monomial(local, *k) for k in ((0, 1), (1, 1), (0, 2), (2, 1), (0, 3), (1, 2))}
    # ∫ cos^i φ sin^j φ dφ over [0, θ]
    c1, s1 = math.sin(th), 1 - math.cos(th)
    cc, ss, cs = th / 2 + math.sin(2 * th) / 4, th / 2 - math.sin(2 * th) / 4, math.sin(th) ** 2 / 2
    vol = th * m[0, 1]
    first_l = np.array([th * m[1, 1], c1 * m[0, 2], s1 * m[0, 2]])
    second_l = np.array([
        [th * m[2, 1], c1 * m[1, 2], s1 * m[1, 2]],
        [c1 * m[1, 2], cc * m[0, 3], cs * m[0, 3]],
        [s1 * m[1, 2], cs * m[0, 3], ss * m[0, 3]],
    ])
    frame = np.array([[d[0], d[1], 0.0], [n[0], n[1], 0.0], [0.0, 0.0, 1.0]])  # rows: h, ρ, binormal
    local_form = _from_moments(vol, 0.0, first_l, second_l)
    centroid = np.array([a[0], a[1], 0.0]) + frame.T @ local_form.centroid
    inertia = frame.T @ local_form.inertia @ frame
    # Pappus: side area = θ ∫ |ρ| ds; partial revolutions add the two caps.
    rho_ds = 0.0
    for s in local:
        if s.is_arc:
            r = s.radius
            t0 = s.start_angle
            t1 = t0 + s.sweep
            rho_ds += r * (s.center[1] * abs(s.sweep) - math.copysign(r, s.sweep) * (math.cos(t1) - math.cos(t0)))
        else:
            rho_ds += math.hypot(*(s.end - s.start)) * 0.5 * (s.start[1] + s.end[1])
    area = th * sigma * rho_ds + (0.0 if angle_deg >= 360 else 2 * section_monomial(local, 0, 0))
    return ClosedForm(vol, area, centroid, inertia)
