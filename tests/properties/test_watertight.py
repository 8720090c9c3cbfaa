"""Watertight integrals: faces that do not close are closed by ribbons along their shared edges
and patches at the vertices, so volume, centroid and inertia are those of a closed surface,
independent of the point they are taken about, with an estimate of the closure's own shape.

The constructed solids are leaky on purpose (their faces share edges but their geometry does
not meet); each closes to a solid with a closed form, which is the truth."""

import math
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("OCP")

import propgeo_occ as pg  # noqa: E402
from occ_builders import leaky_box  # noqa: E402

REF = Path(__file__).resolve().parents[2] / "reference"
A, B, H = 40.0, 20.0, 10.0


def _frustum(d: float, e: float):
    """Volume and centroid height of the frustum over an A × B rectangle whose top is scaled by
    1 + e, height d."""
    a1, a2 = A * B, A * B * (1 + e) ** 2
    r = math.sqrt(a1 * a2)
    return d / 3 * (a1 + a2 + r), d * (a1 + 2 * r + 3 * a2) / (4 * (a1 + r + a2))


def closed_form(kind: str, d: float, e: float = 0.0):
    """(volume, centroid, gap length P) of the closed solid a leaky box closes to."""
    if kind == "top":
        return A * B * (H + d), np.array([A / 2, B / 2, (H + d) / 2]), 2 * (A + B)
    if kind == "two":
        parts = [(A * B * (H + d), (A / 2, B / 2, (H + d) / 2)), (d * B * H, (A + d / 2, B / 2, H / 2)),
                 (B * d * d / 2, (A + d / 3, B / 2, H + d / 3))]
        v = sum(p[0] for p in parts)
        return v, sum(p[0] * np.array(p[1]) for p in parts) / v, 2 * (A + B) + 2 * H + B
    vf, zf = _frustum(d, e)
    v = A * B * H + vf
    return v, np.array([A / 2, B / 2, (A * B * H * H / 2 + vf * (H + zf)) / v]), 2 * (A + B)


def _placed(shape, rotate: bool):
    """The shape and the rigid map (R, t) applied: none, or rotated and moved 1e4 mm away."""
    if not rotate:
        return shape, np.eye(3), np.zeros(3)
    from OCP.gp import gp_Ax1, gp_Dir, gp_Pnt, gp_Trsf, gp_Vec
    from OCP.TopLoc import TopLoc_Location

    t = gp_Trsf()
    t.SetRotation(gp_Ax1(gp_Pnt(0, 0, 0), gp_Dir(1, 2, 3)), 0.7)
    move = gp_Trsf()
    move.SetTranslation(gp_Vec(1e4, -1e4, 1e4))
    t = move.Multiplied(t)
    r = np.array([[t.Value(i, j) for j in (1, 2, 3)] for i in (1, 2, 3)])
    return shape.Moved(TopLoc_Location(t)), r, np.array([t.Value(i, 4) for i in (1, 2, 3)])


@pytest.mark.parametrize("rotate", [False, True], ids=["in place", "rotated, 1e4 away"])
@pytest.mark.parametrize("delta", [1e-6, 1e-4, 1e-2])
@pytest.mark.parametrize("kind", ["top", "two", "scaled"])
def test_leaky_boxes_close_to_their_closed_form(kind, delta, rotate):
    eps = delta / A if kind == "scaled" else 0.0
    shape, r, t = _placed(leaky_box(delta, kind, eps=eps), rotate)
    (solid,) = pg.solids_of(shape)
    p = pg.mass_properties(solid)
    v, c, gap = closed_form(kind, delta, eps)
    c = r @ c + t
    size = math.sqrt(A * A + B * B + H * H)
    bound = delta * delta * gap / v + 1e-12
    assert abs(p.volume - v) / v <= bound, (p.volume - v) / v
    assert np.abs(p.centroid - c).max() / size <= bound
    # the estimate covers the error and stays of the gaps' second order
    assert abs(p.volume - v) <= p.error.volume
    assert np.all(np.abs(p.centroid - c) <= p.error.centroid + 1e-12 * size)
    assert p.error.volume / v <= 10 * delta * delta * gap / v + 1e-12
    assert p.error.centroid.max() / size <= 10 * delta * delta * gap / v + 1e-12
    # the faces' area is the area (the ribbons' beside it), and the note says what was closed
    assert p.closing_area > 0 and any("closed by ribbons" in n for n in p.notes)


@pytest.mark.parametrize("kind", ["top", "two", "scaled"])
def test_a_leaky_box_gives_one_value_about_any_point(kind):
    (solid,) = pg.solids_of(leaky_box(1e-2, kind, eps=1e-2 / A))
    p = pg.mass_properties(solid)
    for o in ([1e4, 0, 0], [-300, 200, 100], [20, 10, 5]):
        q = pg.mass_properties(solid, origin=o)
        assert abs(q.volume - p.volume) <= 1e-12 * p.volume + p.error.volume + q.error.volume
        assert np.abs(q.centroid - p.centroid).max() <= 1e-12 * solid.size + (p.error.centroid + q.error.centroid).max()
        # the open faces alone would move by the gap's vector area times the shift
    assert np.linalg.norm(p.inertia - pg.mass_properties(solid, origin=[20, 10, 5]).inertia) <= 1e-10 * np.abs(p.inertia).max()


def _mutated(tmp_path, name, old, new):
    text = (REF / name).read_text()
    assert old in text
    path = tmp_path / f"gap_{name}"
    path.write_text(text.replace(old, new))
    return path


@pytest.mark.parametrize("delta", [1e-6, 1e-4, 1e-2])
def test_a_cylinder_whose_lateral_radius_grew_closes_to_the_larger_cylinder(tmp_path, delta):
    path = _mutated(tmp_path, "cylinder_twin.step", "#31 = CYLINDRICAL_SURFACE('',#32,2.);",
                    f"#31 = CYLINDRICAL_SURFACE('',#32,{2 + delta:.17E});")
    (solid,) = pg.load_step(path).solids()
    p = pg.mass_properties(solid)
    v = math.pi * (2 + delta) ** 2 * 5  # the caps' annuli closed by flat ribbons
    gap = 2 * 2 * math.pi * 2
    assert abs(p.volume - v) / v <= delta * delta * gap / v + 1e-12
    assert abs(p.volume - v) <= p.error.volume <= 10 * delta * delta * gap + 1e-12 * v
    assert p.area == pytest.approx(2 * math.pi * (2 + delta) * 5 + 2 * math.pi * 4, rel=1e-13)  # the faces'


@pytest.mark.parametrize("delta", [1e-6, 1e-3])
def test_a_box_face_moved_off_its_edges_closes_to_the_longer_box(tmp_path, delta):
    path = _mutated(tmp_path, "box_twin.step", "#183 = CARTESIAN_POINT('',(6.,0.,0.));",
                    f"#183 = CARTESIAN_POINT('',(6.,{delta:.17E},0.));")
    (solid,) = pg.load_step(path).solids()
    p = pg.mass_properties(solid)
    # the face moved out by δ, its p-curves the edges' projections; the side faces still end at
    # its old place, and the ribbons in their planes extend them: the box 3 × (2 + δ) × 5
    v = 3 * (2 + delta) * 5
    assert abs(p.volume - v) <= 1e-13 * v
    assert abs(p.volume - v) <= p.error.volume <= 10 * delta * delta * 16 + 1e-12 * v


def test_size_and_reference_point_come_from_the_trimmed_faces():
    """A face cut small from a huge surface (a plane over a ±1e6 parameter rectangle, an
    infinite cylinder): the solid's box, size and RIM origin are those of its trimmed faces."""
    cube = pg.extrude(pg.Section.from_dict({"points": [[0, 0], [1, 0], [1, 1], [0, 1]],
                                            "segments": [[1, 2, 0], [2, 3, 0], [3, 4, 0], [4, 1, 0]]}), 1.0)
    big = []
    for f in cube.faces:
        if f.is_trimmed:  # a cap: the same plane, its net stretched to ±1e6 in parameter space
            s = f.surface
            assert s.degree_u == s.degree_v == 1 and s.domain == ((0.0, 1.0), (0.0, 1.0))
            # the same bilinear map at (±1e6, ±1e6), in exact arithmetic then rounded once: evaluating the
            # NURBS 1e6 outside its domain cancels digits, by how much depends on the CPU's vector path
            c = [[[Fraction(x) for x in s.ctrl[i, j]] for j in (0, 1)] for i in (0, 1)]
            corners = np.array([[[float(c[0][0][d] * (1 - u) * (1 - v) + c[1][0][d] * u * (1 - v) + c[0][1][d] * (1 - u) * v
                                        + c[1][1][d] * u * v) for d in range(3)] for v in (-10**6, 10**6)]
                                for u in (-10**6, 10**6)])
            huge = pg.nurbs.NurbsSurface(1, 1, [-1e6, -1e6, 1e6, 1e6], [-1e6, -1e6, 1e6, 1e6], corners, np.ones((2, 2)))
            f = pg.TrimmedFace(huge, f.loops, f.reversed, f.name)
        big.append(f)
    solid = pg.Solid(tuple(big), "cube on huge planes")
    assert np.abs(solid.box()).max() <= 1.0 + 1e-9 and solid.size == pytest.approx(math.sqrt(3), rel=1e-9)
    p = pg.mass_properties(solid)
    assert p.volume == pytest.approx(1.0, rel=1e-9)  # the huge net itself costs digits (ulps of 1e6) ...
    assert abs(p.volume - 1.0) <= p.error.volume <= 1e-6  # ... and the estimate says how many


def test_uv_bounds_far_beyond_the_loops_are_not_used():
    """OCCT's UV bounds of a face made on an infinite surface before its p-curves existed are
    ±2e100: the analytic surface is built over the loops' box instead (it keeps its digits)."""
    from propgeo_occ.nurbs import make_line
    from propgeo_occ.occ.face_convert import _trim_bounds

    loop = (make_line(np.array([0.0, 0.0]), np.array([6.28, 0.0])), make_line(np.array([6.28, 0.0]), np.array([6.28, 5.0])))
    assert _trim_bounds((0.0, 6.28, -2e100, 2e100), (loop,)) == (0.0, 6.28, 0.0, 5.0)
    assert _trim_bounds((0.0, 6.28, -0.5, 5.5), (loop,)) == (0.0, 6.28, -0.5, 5.5)  # ordinary bounds stay


def test_the_estimate_names_its_parts():
    (solid,) = pg.solids_of(leaky_box(1e-3, "scaled", eps=1e-3 / A))
    p = pg.mass_properties(solid)
    e = p.error
    parts = e.quadrature_volume + e.rounding_volume + e.closure_volume + e.conversion_volume
    assert parts == pytest.approx(e.volume, rel=1e-9)
    assert e.closure_volume >= 0 and e.quadrature_volume >= 0 and e.rounding_volume > 0 and e.conversion_volume == 0
    # the file's part is not in the error but in its band: its p-curves stray from the 3D edges
    # (first order in the area) and its faces are integrable open about any point of the box
    assert p.file_precision.area > 1e3 * e.area and p.file_precision.volume > 1e3 * e.volume


def test_the_other_admissible_ruling_agrees_within_the_closure_estimate():
    (solid,) = pg.solids_of(leaky_box(1e-2, "scaled", eps=1e-2 / A))
    p = pg.mass_properties(solid)
    q = pg.mass_properties(solid, ruling="closest")
    assert abs(p.volume - q.volume) <= p.error.volume
    with pytest.raises(pg.GeometryError, match="ruling"):
        pg.mass_properties(solid, ruling="diagonal")
    with pytest.raises(pg.GeometryError, match="origin"):
        pg.mass_properties(solid, origin=[0, 1])


def test_an_open_shell_stays_open():
    """A box with a face missing has free edges: no ribbon can close it; area only, as before."""
    from OCP.BRep import BRep_Builder
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox
    from OCP.TopAbs import TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS_Shell

    box = BRepPrimAPI_MakeBox(2.0, 3.0, 4.0).Shape()
    b, shell = BRep_Builder(), TopoDS_Shell()
    b.MakeShell(shell)
    exp = TopExp_Explorer(box, TopAbs_FACE)
    exp.Next()
    while exp.More():
        b.Add(shell, exp.Current())
        exp.Next()
    from propgeo_occ.occ.step_read import _bodies_of

    out = []
    _bodies_of(shell, "open", out)
    solid = pg.Solid(out[0].faces, "open box")
    with pytest.raises(pg.NotClosedError, match="used by one face only"):
        pg.mass_properties(solid)


def test_the_readme_part_fails_on_volume_for_a_1e_6_larger_fillet():
    from build123d import Box, Cylinder, Mode, fillet

    from propgeo_occ.testing import PropertiesMismatch, assert_same_properties

    def part(r):
        return fillet(Box(40, 20, 10).edges().group_by()[-1], r) - Cylinder(4, 10, mode=Mode.PRIVATE)

    p = pg.mass_properties(part(3))
    assert p.error.volume <= 1e-12 * p.volume  # its faces meet within 3e-7: closed, not widened
    with pytest.raises(PropertiesMismatch) as info:
        assert_same_properties(part(3), part(3 + 1e-6))
    assert "volume" in [r.quantity for r in info.value.rows if not r.ok]


def _checks_with(body, face_index, change):
    """The per-face cross-check of ``body`` with one of our faces altered (OCCT keeps its own)."""
    import dataclasses

    from propgeo_occ.analysis.faces import face_checks

    faces = list(body.faces)
    faces[face_index] = change(faces[face_index])
    return face_checks(dataclasses.replace(body, faces=tuple(faces)))


def test_the_face_check_finds_a_face_in_the_wrong_place_or_turned_over():
    (body,) = pg.load_step(REF / "box_twin.step").bodies
    from propgeo_occ.analysis.faces import face_checks

    assert not [c for c in face_checks(body) if c.cause] and max(c.moment_difference for c in face_checks(body)) <= 1e-12
    # the same face moved within its plane: the same area, in another place
    def moved(f):
        ctrl = f.surface.ctrl
        along = ctrl[1, 0] - ctrl[0, 0]  # a direction inside the face's plane
        return dataclasses.replace(f, surface=f.surface.transformed(np.eye(3), 0.5 * along / np.linalg.norm(along)))

    import dataclasses

    checks = _checks_with(body, 0, moved)
    assert checks[0].difference <= 1e-12 * checks[0].rim  # the area agrees ...
    assert "another place" in checks[0].cause and checks[0].moment_difference > 1e-3  # ... the moments do not
    flipped = _checks_with(body, 0, lambda f: dataclasses.replace(f, reversed=not f.reversed))
    assert "oriented the other way" in flipped[0].cause




def test_ribbons_whose_faces_cross_are_not_refined_for_their_own_area(corpus):
    """dm1-id's bolt: its faces' boundaries cross each other in 3D along four edges (the gap
    passes through zero), where the ribbons' |n| has a kink. The ribbons' own area is reported
    beside the faces' area, never in it: the area's estimate is the faces' (it was 4e-10 of the
    area, from the ribbons' rule difference) and still covers a rule twice as fine; the closing
    area stays good for what it is (a diagnostic) and the volume for its estimate."""
    bolt = next(s for s in pg.load_step(corpus / "dm1-id-214.stp").solids() if "bolt" in s.name)
    p, fine = pg.mass_properties(bolt), pg.mass_properties(bolt, refine=1)
    assert p.error.area <= 1e-12 * p.area
    assert abs(p.area - fine.area) <= p.error.area
    assert abs(p.volume - fine.volume) <= p.error.volume <= 1e-12 * p.volume
    assert p.closing_area == pytest.approx(fine.closing_area, rel=1e-4)  # printed to two digits
