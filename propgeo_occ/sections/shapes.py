"""Section builders for common shapes: polygons with exact tangent fillets, rounded
rectangles, circles, annuli. Each returns a validated :class:`Section` in the paper's table form."""

from __future__ import annotations

import math

import numpy as np

from ..errors import SectionError
from .section import Section


def _fillet_loop(vertices: np.ndarray, radii: np.ndarray, first_point: int):
    """Points and segments of one closed polygon with a tangent fillet of radius ``radii[k]``
    at vertex k (0 = sharp corner). Returns (points, segments) with 1-based numbering starting
    at ``first_point``."""
    n = len(vertices)
    pts, segs = [], []
    prev_dir = vertices - np.roll(vertices, 1, axis=0)
    next_dir = np.roll(vertices, -1, axis=0) - vertices
    for k in range(n):  # a loop over polygon corners (section input), not over quadrature points
        a = prev_dir[k] / np.linalg.norm(prev_dir[k])
        b = next_dir[k] / np.linalg.norm(next_dir[k])
        turn = math.atan2(a[0] * b[1] - a[1] * b[0], float(a @ b))
        r = float(radii[k])
        if r == 0.0 or abs(turn) < 1e-12:
            pts.append(vertices[k])
            continue
        t = r * math.tan(abs(turn) / 2)
        if t >= min(np.linalg.norm(prev_dir[k]), np.linalg.norm(next_dir[k])):
            raise SectionError(f"fillet radius {r:g} at corner {k + 1} does not fit its edges")
        pts.append(vertices[k] - a * t)
        pts.append(vertices[k] + b * t)
        segs.append((len(pts) - 1, len(pts), math.copysign(r, turn)))
    m = len(pts)
    arc_starts = {s[0]: s[2] for s in segs}
    table = []
    for i in range(1, m + 1):
        j = i % m + 1
        table.append([i + first_point - 1, j + first_point - 1, arc_starts.get(i, 0.0)])
    return pts, table


def filleted_polygons(polygons, radii=None, *, units: str | None = None) -> Section:
    """A section from one or more polygons (outer boundaries and holes, any orientation), with
    an exact tangent fillet of the given radius at each vertex (0: sharp)."""
    points: list = []
    segments: list = []
    for k, poly in enumerate(polygons):
        v = np.asarray(poly, dtype=float)
        r = np.zeros(len(v)) if radii is None or radii[k] is None else np.broadcast_to(np.asarray(radii[k], float), (len(v),))
        p, s = _fillet_loop(v, r, len(points) + 1)
        points.extend(p)
        segments.extend(s)
    return Section.from_table(points, segments, units=units)


def rectangle(width: float, height: float, *, center=(0.0, 0.0), corner_radius: float = 0.0) -> list:
    """Vertices of an axis-aligned rectangle (counter-clockwise)."""
    cx, cy = center
    w, h = width / 2, height / 2
    return [[cx - w, cy - h], [cx + w, cy - h], [cx + w, cy + h], [cx - w, cy + h]]


def circle(radius: float, center=(0.0, 0.0), *, units: str | None = None) -> Section:
    """A full circle as two half-circle arcs."""
    cx, cy = center
    return Section.from_table([[cx + radius, cy], [cx - radius, cy]], [[1, 2, radius], [2, 1, radius]], units=units)


def ellipse(a: float, b: float, center=(0.0, 0.0)):
    """An ellipse with semi-axes a (along x) and b, exactly (a circle's rational arcs scaled:
    NURBS are affine invariant). A :class:`~.figure.PlaneFigure`, since sections hold circular
    arcs only."""
    from ..nurbs import NurbsCurve
    from .figure import FigureLoop, PlaneFigure

    base = PlaneFigure.from_section(circle(1.0))
    scale, shift = np.array([a, b], float), np.asarray(center, float)
    return PlaneFigure(tuple(FigureLoop(tuple(NurbsCurve(c.degree, c.knots, c.ctrl * scale + shift, c.weights)
                                              for c in lp.curves), lp.labels, lp.depth) for lp in base.loops),
                       source=f"ellipse {a:g} x {b:g}")


def annulus(outer: float, inner: float, center=(0.0, 0.0)) -> Section:
    """A ring: outer circle and a circular hole."""
    cx, cy = center
    pts = [[cx + outer, cy], [cx - outer, cy], [cx + inner, cy], [cx - inner, cy]]
    return Section.from_table(pts, [[1, 2, outer], [2, 1, outer], [3, 4, inner], [4, 3, inner]])


def i_section(d: float, b: float, t_f: float, t_w: float, r: float, *, units: str | None = None) -> Section:
    """A doubly symmetric I-section with root fillets (sectionproperties' ``i_section`` with exact
    arcs), its bottom-left corner at the origin."""
    x0, x1 = (b - t_w) / 2, (b + t_w) / 2
    v = [[0, 0], [b, 0], [b, t_f], [x1, t_f], [x1, d - t_f], [b, d - t_f], [b, d], [0, d], [0, d - t_f],
         [x0, d - t_f], [x0, t_f], [0, t_f]]
    radii = [0, 0, 0, r, r, 0, 0, 0, 0, r, r, 0]
    return filleted_polygons([v], [radii], units=units)


def channel_section(d: float, b: float, t_f: float, t_w: float, r: float, *, units: str | None = None) -> Section:
    """A channel with root fillets, web on the left (sectionproperties' ``channel_section``)."""
    v = [[0, 0], [b, 0], [b, t_f], [t_w, t_f], [t_w, d - t_f], [b, d - t_f], [b, d], [0, d]]
    return filleted_polygons([v], [[0, 0, 0, r, r, 0, 0, 0]], units=units)


def angle_section(d: float, b: float, t: float, r_r: float, r_t: float, *, units: str | None = None) -> Section:
    """An angle with root and toe fillets (sectionproperties' ``angle_section``)."""
    v = [[0, 0], [b, 0], [b, t], [t, t], [t, d], [0, d]]
    return filleted_polygons([v], [[0, 0, r_t, r_r, r_t, 0]], units=units)
