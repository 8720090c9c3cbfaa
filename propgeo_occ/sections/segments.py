"""Exact plane geometry of a section's segments: straight lines and minor circular arcs given by
a signed radius (the paper's Table 2 form). Closed-form lengths, areas, extents, winding angles
and pairwise intersections; no sampling anywhere."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..nurbs import NurbsCurve, make_arc, make_line

TWO_PI = 2.0 * math.pi


def _cross(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


@dataclass(frozen=True, slots=True, eq=False)
class Segment:
    """One directed boundary segment.

    ``radius == 0``: straight. ``radius > 0``: the minor arc with its centre left of the directed
    chord, running counter-clockwise; ``radius < 0``: the mirror case (clockwise).
    ``number`` and ``labels`` (point names such as ``P26``) are kept for error messages.
    """

    start: np.ndarray
    end: np.ndarray
    radius: float
    number: int
    labels: tuple[str, str]

    @property
    def where(self) -> str:
        return f"segment {self.number} ({self.labels[0]}-{self.labels[1]})"

    @property
    def is_arc(self) -> bool:
        return self.radius != 0.0

    @property
    def chord(self) -> float:
        return float(math.hypot(*(self.end - self.start)))

    def reversed(self) -> "Segment":
        return Segment(self.end, self.start, -self.radius, self.number, self.labels[::-1])

    # --- arc data (only meaningful when is_arc) -------------------------------------------
    @property
    def center(self) -> np.ndarray:
        a, b, r = self.start, self.end, self.radius
        d = b - a
        c = math.hypot(*d)
        h = math.sqrt(max((abs(r) - 0.5 * c) * (abs(r) + 0.5 * c), 0.0))
        left = np.array([-d[1], d[0]]) / c
        return 0.5 * (a + b) + math.copysign(h, r) * left

    @property
    def sweep(self) -> float:
        """Signed sweep angle in radians (positive = counter-clockwise), |sweep| <= π."""
        half = 0.5 * self.chord
        r = abs(self.radius)
        h = math.sqrt(max((r - half) * (r + half), 0.0))
        return math.copysign(2.0 * math.atan2(half, h), self.radius)

    @property
    def start_angle(self) -> float:
        v = self.start - self.center
        return math.atan2(v[1], v[0])

    # --- exact measures ----------------------------------------------------------------------
    @property
    def length(self) -> float:
        return abs(self.radius) * abs(self.sweep) if self.is_arc else self.chord

    def area_term(self, origin: np.ndarray | None = None) -> float:
        """This segment's share of the loop's signed area, ``½∮(x dy − y dx)`` (exact), with x
        and y taken from ``origin`` (a closed loop's sum does not depend on it; a point near the
        loop keeps the digits of a figure far from the origin)."""
        a, b = (self.start, self.end) if origin is None else (self.start - origin, self.end - origin)
        term = 0.5 * _cross(a, b)
        if self.is_arc:
            t = abs(self.sweep)
            term += math.copysign(0.5 * self.radius**2 * (t - math.sin(t)), self.radius)
        return term

    def angle_in_sweep(self, phi: np.ndarray, tol: float = 0.0) -> np.ndarray:
        """Whether polar angles ``phi`` (about the centre) lie on the arc."""
        s = np.mod((np.asarray(phi) - self.start_angle) * math.copysign(1.0, self.sweep), TWO_PI)
        return (s <= abs(self.sweep) + tol) | (s >= TWO_PI - tol)

    def extent(self, direction: np.ndarray) -> tuple[float, float]:
        """Exact min and max of ``direction · x`` over the segment."""
        vals = [float(direction @ self.start), float(direction @ self.end)]
        if self.is_arc:
            phi = math.atan2(direction[1], direction[0])
            c = self.center
            r = abs(self.radius)
            nrm = math.hypot(*direction)
            for ang, sgn in ((phi, 1.0), (phi + math.pi, -1.0)):
                if self.angle_in_sweep(np.array([ang]))[0]:
                    vals.append(float(direction @ c) + sgn * r * nrm)
        return min(vals), max(vals)

    def winding_angle(self, q: np.ndarray) -> float:
        """Angle the segment subtends as seen from ``q`` (exact; sums to 2π·winding number)."""
        a, b = self.start - q, self.end - q
        cr, dot = _cross(a, b), float(a @ b)
        if self.is_arc and dot < 0 and abs(cr) <= 1e-14 * math.hypot(*a) * math.hypot(*b):
            # q on the chord, between the ends: the arc passes it on its bulge side.
            return math.copysign(math.pi, self.radius)
        ang = math.atan2(cr, dot)
        if self.is_arc:
            c = self.center
            inside_disc = math.hypot(*(q - c)) < abs(self.radius)
            side = _cross(self.end - self.start, q - self.start)
            bulge = side < 0 if self.radius > 0 else side > 0
            if inside_disc and bulge:
                ang += math.copysign(TWO_PI, self.radius)
        return ang

    def point_at(self, t: float) -> np.ndarray:
        """The point at fraction ``t`` of the segment (by angle on an arc)."""
        if not self.is_arc:
            return self.start + t * (self.end - self.start)
        ang = self.start_angle + t * self.sweep
        return self.center + abs(self.radius) * np.array([math.cos(ang), math.sin(ang)])

    def to_nurbs(self) -> NurbsCurve:
        """The exact NURBS curve: degree 1 for a line, rational quadratic for an arc."""
        if not self.is_arc:
            return make_line(self.start, self.end)
        return make_arc(
            self.center, abs(self.radius), self.start_angle, self.sweep,
            endpoints=(self.start, self.end),
        )


def _line_points(a0, a1, b0, b1, tol) -> list[np.ndarray] | str:
    """Intersection points of two segments (lines), or 'overlap' for collinear overlap."""
    da, db = a1 - a0, b1 - b0
    la, lb = math.hypot(*da), math.hypot(*db)
    den = _cross(da, db)
    if abs(den) <= 1e-12 * la * lb:
        if abs(_cross(da, b0 - a0)) / la > tol:
            return []
        ua = da / la
        s0, s1 = sorted((float(ua @ (b0 - a0)), float(ua @ (b1 - a0))))
        lo, hi = max(0.0, s0), min(la, s1)
        if hi - lo > tol:
            return "overlap"
        if hi - lo >= -tol:
            return [a0 + ua * 0.5 * (lo + hi)]
        return []
    t = _cross(b0 - a0, db) / den
    u = _cross(b0 - a0, da) / den
    if -tol / la <= t <= 1 + tol / la and -tol / lb <= u <= 1 + tol / lb:
        return [a0 + t * da]
    return []


def _circle_line_points(seg_arc: Segment, a0, a1, tol) -> list[np.ndarray]:
    c, r = seg_arc.center, abs(seg_arc.radius)
    d = a1 - a0
    L = math.hypot(*d)
    f = a0 - c
    A, B, C = float(d @ d), 2.0 * float(f @ d), float(f @ f) - r * r
    disc = B * B - 4 * A * C
    # Tangency within tol counts as contact.
    dist = abs(_cross(d, f)) / L
    if dist > r + tol:
        return []
    roots = [-B / (2 * A)] if disc <= 0 else [(-B - math.sqrt(disc)) / (2 * A), (-B + math.sqrt(disc)) / (2 * A)]
    out = []
    for t in roots:
        if -tol / L <= t <= 1 + tol / L:
            p = a0 + t * d
            phi = math.atan2(*(p - c)[::-1])
            if seg_arc.angle_in_sweep(np.array([phi]), tol / r)[0]:
                out.append(p)
    return out


def _circle_circle_points(s: Segment, t: Segment, tol) -> list[np.ndarray] | str:
    c1, r1, c2, r2 = s.center, abs(s.radius), t.center, abs(t.radius)
    d = math.hypot(*(c2 - c1))
    if d <= tol and abs(r1 - r2) <= tol:
        # Same circle: overlap if their angular ranges share more than a point.
        probe = np.linspace(0.0, 1.0, 33)[1:-1]
        phis = t.start_angle + t.sweep * probe
        if np.any(s.angle_in_sweep(phis, -tol / r1)):
            return "overlap"
        ends = [p for p in (t.start, t.end) if s.angle_in_sweep(np.array([math.atan2(*(p - c1)[::-1])]), tol / r1)[0]]
        return ends
    if d > r1 + r2 + tol or d < abs(r1 - r2) - tol or d == 0.0:
        return []
    a = (r1 * r1 - r2 * r2 + d * d) / (2 * d)
    h = math.sqrt(max(r1 * r1 - a * a, 0.0))
    e = (c2 - c1) / d
    base = c1 + a * e
    perp = np.array([-e[1], e[0]])
    cands = [base] if h <= tol else [base + h * perp, base - h * perp]
    out = []
    for p in cands:
        phi1 = math.atan2(*(p - c1)[::-1])
        phi2 = math.atan2(*(p - c2)[::-1])
        if s.angle_in_sweep(np.array([phi1]), tol / r1)[0] and t.angle_in_sweep(np.array([phi2]), tol / r2)[0]:
            out.append(p)
    return out


def contact_points(s: Segment, t: Segment, tol: float) -> list[np.ndarray] | str:
    """Points where two segments meet (within ``tol``), or ``'overlap'`` if they share a piece."""
    if not s.is_arc and not t.is_arc:
        return _line_points(s.start, s.end, t.start, t.end, tol)
    if s.is_arc and t.is_arc:
        return _circle_circle_points(s, t, tol)
    arc, line = (s, t) if s.is_arc else (t, s)
    return _circle_line_points(arc, line.start, line.end, tol)
