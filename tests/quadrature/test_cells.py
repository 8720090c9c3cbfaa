"""The cell decomposition of trimmed faces: classification of the cells (inside, outside, cut)
and exact integrals over regions that touch knot lines, run along them, sit inside one cell,
cross hundreds of cells, or leave gaps between their curves.

The surfaces are planes x = 2u, y = 3v written as cubic (or quadratic) B-splines with many knot
lines (control points at the Greville abscissae reproduce the linear map exactly), so every
integral has a closed form: the region's moments in (u, v), by the shoelace formulas for
polygons and exactly for discs.
"""

import math

import numpy as np
import pytest

from propgeo_occ.nurbs import NurbsSurface, make_circle, make_line
from propgeo_occ.quadrature import integrate_faces
from propgeo_occ.quadrature.cells import CellStatus, face_cells
from propgeo_occ.brep import Solid, TrimmedFace

SX, SY = 2.0, 3.0  # x = SX u, y = SY v


def plane(knots_inner_u, knots_inner_v, degree=3) -> NurbsSurface:
    def knots(inner):
        return np.concatenate([np.zeros(degree + 1), np.sort(inner), np.ones(degree + 1)])

    ku, kv = knots(knots_inner_u), knots(knots_inner_v)
    gu = np.array([ku[i + 1 : i + 1 + degree].mean() for i in range(ku.size - degree - 1)])  # Greville
    gv = np.array([kv[i + 1 : i + 1 + degree].mean() for i in range(kv.size - degree - 1)])
    ctrl = np.zeros((gu.size, gv.size, 3))
    ctrl[..., 0] = SX * gu[:, None]
    ctrl[..., 1] = SY * gv[None, :]
    return NurbsSurface(degree, degree, ku, kv, ctrl, np.ones(ctrl.shape[:2]))


def polygon(points):
    pts = [np.asarray(p, float) for p in points]
    return tuple(make_line(a, b) for a, b in zip(pts, pts[1:] + pts[:1]))


def terms(x, n):
    """|n| times 1, x, y, x², xy, y² (the plane z = 0 seen from the origin)."""
    da = np.linalg.norm(n, axis=0)
    return np.vstack([da, x[0] * da, x[1] * da, x[0] ** 2 * da, x[0] * x[1] * da, x[1] ** 2 * da])


def integrals(face) -> np.ndarray:
    return integrate_faces(Solid((face,)), np.zeros(3), terms, polynomial=True).value


def mapped(m) -> np.ndarray:
    """(A, ∫u, ∫v, ∫u², ∫uv, ∫v²) in (u, v) → the same in (x, y) on the plane."""
    a, u, v, uu, uv, vv = m
    j = SX * SY
    return j * np.array([a, SX * u, SY * v, SX * SX * uu, SX * SY * uv, SY * SY * vv])


def polygon_moments(points) -> np.ndarray:
    """Shoelace formulas for (A, ∫u, ∫v, ∫u², ∫uv, ∫v²) of a counter-clockwise polygon."""
    p = np.asarray(points, float)
    x, y = p[:, 0], p[:, 1]
    x1, y1 = np.roll(x, -1), np.roll(y, -1)
    c = x * y1 - x1 * y
    return np.array([c.sum() / 2, ((x + x1) * c).sum() / 6, ((y + y1) * c).sum() / 6,
                     ((x * x + x * x1 + x1 * x1) * c).sum() / 12, ((x * y1 + 2 * x * y + 2 * x1 * y1 + x1 * y) * c).sum() / 24,
                     ((y * y + y * y1 + y1 * y1) * c).sum() / 12])


def disc_moments(c, r, sign=1.0) -> np.ndarray:
    a = sign * math.pi * r * r
    return np.array([a, a * c[0], a * c[1], a * (c[0] ** 2 + r * r / 4), a * c[0] * c[1], a * (c[1] ** 2 + r * r / 4)])


def assert_moments(face, exact_uv, rtol=1e-13):
    got, want = integrals(face), mapped(exact_uv)
    scale = np.abs(want).max()
    assert np.abs(got - want).max() <= rtol * scale, (got, want)


GRID = np.linspace(0, 1, 21)[1:-1]  # knot lines every 0.05


def test_cells_inside_outside_and_cut_match_the_geometry():
    c, r = np.array([0.5, 0.5]), 0.4
    face = TrimmedFace(plane(GRID, GRID), ((make_circle(c, r),),))
    cells = face_cells(face)
    status = cells.cell_status()
    gu, gv = cells.grid()
    u0, u1, v0, v1 = gu[:-1, None], gu[1:, None], gv[None, :-1], gv[None, 1:]
    # farthest and nearest points of each cell from the centre
    far = np.hypot(np.maximum(np.abs(u0 - c[0]), np.abs(u1 - c[0])), np.maximum(np.abs(v0 - c[1]), np.abs(v1 - c[1])))
    du = np.maximum(np.maximum(u0 - c[0], c[0] - u1), 0)
    dv = np.maximum(np.maximum(v0 - c[1], c[1] - v1), 0)
    near = np.hypot(du, dv)
    expect = np.where(far < r, CellStatus.INSIDE, np.where(near > r, CellStatus.OUTSIDE, CellStatus.CUT))
    assert np.array_equal(status, expect)
    assert {CellStatus.INSIDE, CellStatus.OUTSIDE, CellStatus.CUT} <= set(np.unique(status).tolist())
    assert_moments(face, disc_moments(c, r))


def test_a_loop_touching_knot_lines_at_vertices():
    # one vertex touches the vertical line u = 0.5 from the left, another the horizontal v = 0.5 from below
    pts = [(0.2, 0.2), (0.5, 0.3), (0.3, 0.5), (0.12, 0.41)]
    face = TrimmedFace(plane(GRID, GRID), (polygon(pts),))
    assert_moments(face, polygon_moments(pts))


def test_a_loop_that_crosses_a_knot_line_at_a_vertex():
    pts = [(0.2, 0.2), (0.5, 0.3), (0.8, 0.2), (0.5, 0.7)]  # vertex (0.5, 0.3) on u = 0.5: the loop goes through
    face = TrimmedFace(plane(GRID, GRID), (polygon(pts),))
    assert_moments(face, polygon_moments(pts))


def test_pieces_lying_along_knot_lines():
    # an L-shape whose edges run along u = 0.25, u = 0.5, v = 0.1 and v = 0.6 (all knot lines)
    pts = [(0.25, 0.1), (0.75, 0.1), (0.75, 0.35), (0.5, 0.35), (0.5, 0.6), (0.25, 0.6)]
    face = TrimmedFace(plane(GRID, GRID), (polygon(pts),))
    assert_moments(face, polygon_moments(pts))
    status = face_cells(face).cell_status()
    assert CellStatus.CUT not in status  # every cell is whole: the trim runs along cell edges only


def test_a_hole_inside_one_cell():
    outer = [(0.05, 0.05), (0.95, 0.05), (0.95, 0.95), (0.05, 0.95)]
    c, r = np.array([0.275, 0.275]), 0.02  # inside the cell [0.25, 0.3]²
    hole = make_circle(c, r).reversed()
    face = TrimmedFace(plane(GRID, GRID), (polygon(outer), (hole,)))
    assert_moments(face, polygon_moments(outer) + disc_moments(c, r, -1.0))
    cells = face_cells(face)
    status = cells.cell_status()
    assert (status == CellStatus.CUT).sum() == 1
    gu, gv = cells.grid()
    k, j = np.argwhere(status == CellStatus.CUT)[0]
    assert gu[k] == pytest.approx(0.25) and gv[j] == pytest.approx(0.25)


def test_a_trim_crossing_hundreds_of_cells():
    grid = np.linspace(0, 1, 129)[1:-1]  # 128 x 128 cells
    c, r = np.array([0.5, 0.48]), 0.41
    face = TrimmedFace(plane(grid, grid, degree=2), ((make_circle(c, r),),))
    status = face_cells(face).cell_status()
    assert (status == CellStatus.CUT).sum() > 400
    assert_moments(face, disc_moments(c, r))


def test_two_regions_and_nested_holes_on_one_face():
    a = [(0.1, 0.1), (0.45, 0.1), (0.45, 0.9), (0.1, 0.9)]
    b = [(0.55, 0.1), (0.9, 0.1), (0.9, 0.9), (0.55, 0.9)]
    c, r = np.array([0.725, 0.5]), 0.1
    face = TrimmedFace(plane(GRID, GRID), (polygon(a), polygon(b), (make_circle(c, r).reversed(),)))
    assert_moments(face, polygon_moments(a) + polygon_moments(b) + disc_moments(c, r, -1.0))


def test_trims_outside_the_surface_domain_extend_its_patches():
    # p-curves slightly beyond the domain (real files): the boundary cells' patches extend
    pts = [(-1e-7, 0.2), (0.6, 0.2), (0.6, 1.0 + 1e-7), (-1e-7, 1.0 + 1e-7)]
    face = TrimmedFace(plane(GRID, GRID), (polygon(pts),))
    assert_moments(face, polygon_moments(pts))


@pytest.mark.parametrize("edge", [0.7, 0.68])  # the gap on a knot line, and inside a strip
def test_a_gap_between_curves_is_closed_and_carried_in_the_estimate(edge):
    gap = 1e-6
    pts = [(0.2, 0.2), (edge, 0.2), (edge, 0.8), (0.2, 0.8)]
    curves = list(polygon(pts))
    curves[1] = make_line(np.array([edge, 0.2 + gap]), np.array([edge, 0.8]))  # starts above where the last ended
    face = TrimmedFace(plane(GRID, GRID), (tuple(curves),))
    sums = integrate_faces(Solid((face,)), np.zeros(3), terms, polynomial=True)
    exact = mapped(polygon_moments(pts))
    # closed by a straight piece: the region is the polygon, whatever the grid
    assert abs(sums.value[0] - exact[0]) <= 1e-13 * exact[0]
    # what the gap is worth, measured from the strip's left edge (0.65), is in the estimate
    assert sums.gap[0] == pytest.approx(SX * SY * (edge - 0.65) * gap, rel=1e-6)
    assert sums.error[0] >= sums.gap[0]
    assert face_cells(face).widest_gap[0] == pytest.approx(gap, rel=1e-6)


def test_the_result_does_not_depend_on_the_knot_lines():
    c, r = np.array([0.43, 0.57]), 0.31
    loops = ((make_circle(c, r),),)
    coarse = integrals(TrimmedFace(plane([], []), loops))
    fine = integrals(TrimmedFace(plane(np.linspace(0, 1, 37)[1:-1], np.sort(np.random.default_rng(3).random(23))), loops))
    assert np.abs(coarse - fine).max() <= 1e-13 * np.abs(coarse).max()


@pytest.mark.parametrize("angle", [1e-12, 1e-9, 1e-6])
def test_almost_iso_parametric_trims_are_not_snapped(angle):
    """Edges a hair off the knot lines (a rotated rectangle): treating them as lying on the
    lines would lose slivers worth angle × size² (seen at 1e-13 on a rotated section)."""
    c, s = math.cos(angle), math.sin(angle)
    square = np.array([(0.25, 0.25), (0.75, 0.25), (0.75, 0.75), (0.25, 0.75)]) - 0.5
    pts = [tuple(np.array([[c, -s], [s, c]]) @ p + 0.5) for p in square]
    face = TrimmedFace(plane(GRID, GRID), (polygon(pts),))
    assert_moments(face, polygon_moments(pts))
