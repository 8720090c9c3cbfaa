"""Section inputs (JSON, DXF, planar STEP faces, OCCT caps), `propgeo section`, the plot, and bad
input: exit 2 with one line naming the problem and where it is."""

import json
import math
import subprocess
import sys

import ezdxf
import numpy as np
import pytest

from propgeo_occ.cli import main
from propgeo_occ.errors import SectionError
from propgeo_occ.sections.dxf import read_dxf
from propgeo_occ.sections.properties import section_properties
from propgeo_occ.sections.shapes import annulus
from propgeo_occ.suite.cases import c_beam_section, ipe200_section

KEYS = ("area", "perimeter", "cx", "cy", "ixx_c", "iyy_c", "ixy_c", "i11_c", "i22_c", "zxx_plus", "zyy_minus",
        "sxx", "syy", "s11", "s22")


def _close(a, b, rel=1e-13):
    for k in KEYS:
        va, vb = getattr(a, k), getattr(b, k)
        scale = max(abs(vb), math.sqrt(b.area) if k in ("cx", "cy") else b.ip_c if k == "ixy_c" else 0.0)
        assert abs(va - vb) <= rel * scale, (k, va, vb)


def _dxf_lines_arcs(section, path):
    doc = ezdxf.new()
    msp = doc.modelspace()
    for loop in section.loops:
        for s in loop.segments:
            if s.is_arc:
                a0 = math.degrees(s.start_angle)
                a1 = a0 + math.degrees(s.sweep)
                msp.add_arc(s.center, abs(s.radius), *((a1, a0) if s.sweep < 0 else (a0, a1)))
            else:
                msp.add_line(s.start, s.end)
    doc.saveas(path)
    return path


def _dxf_polylines(section, path):
    doc = ezdxf.new()
    msp = doc.modelspace()
    for loop in section.loops:
        msp.add_lwpolyline([(*s.start, math.tan(s.sweep / 4) if s.is_arc else 0.0) for s in loop.segments],
                           format="xyb", close=True)
    doc.saveas(path)
    return path


@pytest.mark.parametrize("writer", [_dxf_lines_arcs, _dxf_polylines], ids=["line_arc", "lwpolyline_bulge"])
@pytest.mark.parametrize("make", [c_beam_section, ipe200_section, lambda: annulus(2.0, 1.6, (0.3, -0.2))],
                         ids=["c_beam", "ipe200", "annulus"])
def test_dxf_matches_the_section(tmp_path, writer, make):
    section = make()
    fig = read_dxf(writer(section, str(tmp_path / "s.dxf")))
    _close(section_properties(fig), section_properties(section))


def test_dxf_ellipse_with_a_hole_and_ocs_circle(tmp_path):
    doc = ezdxf.new()
    msp = doc.modelspace()
    msp.add_ellipse((1, 2), major_axis=(3, 0), ratio=0.5)
    # a circle drawn with extrusion (0, 0, -1): OCS centre (-1, -2) is WCS (1, 2)
    msp.add_circle((-1, 2), 0.5, dxfattribs={"extrusion": (0, 0, -1)})
    path = str(tmp_path / "e.dxf")
    doc.saveas(path)
    p = section_properties(read_dxf(path))
    a, b, r = 3.0, 1.5, 0.5
    assert p.area == pytest.approx(math.pi * (a * b - r * r), rel=1e-14)
    assert p.cx == pytest.approx(1.0, rel=1e-14) and p.cy == pytest.approx(2.0, rel=1e-14)
    assert p.ixx_c == pytest.approx(math.pi / 4 * (a * b**3 - r**4), rel=1e-14)
    assert p.iyy_c == pytest.approx(math.pi / 4 * (a**3 * b - r**4), rel=1e-14)
    assert p.sxx == pytest.approx(4 / 3 * (a * b * b - r**3), rel=1e-13)  # 4ab²/3 for an ellipse


def test_dxf_rational_spline_circle_and_periodic_spline(tmp_path):
    from propgeo_occ.nurbs import make_circle

    c = make_circle(np.array([0.5, -0.5]), 2.0)
    doc = ezdxf.new()
    msp = doc.modelspace()
    msp.add_rational_spline(np.column_stack([c.ctrl, np.zeros(len(c.ctrl))]), c.weights, degree=2, knots=c.knots)
    path = str(tmp_path / "s.dxf")
    doc.saveas(path)
    p = section_properties(read_dxf(path))
    assert p.area == pytest.approx(4 * math.pi, rel=1e-14)
    assert p.perimeter == pytest.approx(4 * math.pi, rel=1e-14)
    assert p.sxx == pytest.approx(4.0**3 / 6, rel=1e-13)
    # a closed periodic (unclamped) cubic spline: clamped exactly, against ezdxf's own evaluator
    from ezdxf.math import closed_uniform_bspline

    doc = ezdxf.new()
    pts = [(3, 0, 0), (2, 2, 0), (-1, 2.5, 0), (-3, 0, 0), (-1, -2, 0), (2, -1.5, 0)]
    sp = doc.modelspace().add_spline()
    sp.apply_construction_tool(closed_uniform_bspline(pts, order=4))  # uniform knots 0..12
    path = str(tmp_path / "p.dxf")
    doc.saveas(path)
    p = section_properties(read_dxf(path))
    xy = np.array([(v.x, v.y) for v in sp.construction_tool().approximate(200000)])
    area = 0.5 * abs(np.sum(xy[:-1, 0] * xy[1:, 1] - xy[1:, 0] * xy[:-1, 1]))
    assert p.area == pytest.approx(area, rel=1e-9)


def _bad_dxf(tmp_path, build):
    doc = ezdxf.new()
    build(doc.modelspace())
    path = str(tmp_path / "bad.dxf")
    doc.saveas(path)
    return path


SQUARE = [(0, 0), (2, 0), (2, 2), (0, 2)]


def _square_lines(msp, pts=SQUARE, skip=None):
    for i in range(4):
        if i != skip:
            msp.add_line(pts[i], pts[(i + 1) % 4])


BAD = {
    "open chain": (lambda m: _square_lines(m, skip=2), "open chain"),
    "gap": (lambda m: (_square_lines(m, skip=2), m.add_line((2, 2.001), (0, 2))), "gap"),
    "duplicate": (lambda m: (_square_lines(m), m.add_line((0, 0), (2, 0))), "curve ends meet"),
    "crossing": (lambda m: [m.add_line(a, b) for a, b in [((0, 0), (2, 2)), ((2, 2), (2, 0)), ((2, 0), (0, 2)), ((0, 2), (0, 0))]],
                 "self-intersection"),
    "overlapping loops": (lambda m: (m.add_circle((0, 0), 1.0), m.add_circle((1.5, 0), 1.0)), "overlapping loops"),
    "out of plane": (lambda m: [m.add_line((*a, 0), (*b, 0.5 if i == 1 else 0)) for i, (a, b) in
                                enumerate(zip(SQUARE, SQUARE[1:] + SQUARE[:1]))], "out of the drawing plane"),
    "unsupported": (lambda m: (_square_lines(m), m.add_text("hello")), "unsupported entity TEXT #"),
    "fit-point spline": (lambda m: m.add_spline([(0, 0), (1, 1), (2, 0), (0, 0)]), "fit points only"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_dxf_exits_2_with_one_named_line(tmp_path, case, capsys):
    build, words = BAD[case]
    path = _bad_dxf(tmp_path, build)
    with pytest.raises(SectionError, match=words):
        read_dxf(path)
    assert main(["section", path]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("propgeo: error:") and words.split()[0] in err


def test_duplicate_closed_entities_are_named(tmp_path):
    path = _bad_dxf(tmp_path, lambda m: (m.add_circle((0, 0), 1.0), m.add_circle((0, 0), 1.0)))
    with pytest.raises(SectionError, match=r"duplicate curves: CIRCLE #\w+ and CIRCLE #\w+"):
        read_dxf(path)


@pytest.mark.parametrize("content", ["", "0\nSECTION\n2\nENTITIES\n0\nLINE\n8\n", "not a dxf at all\n"])
def test_unreadable_dxf(tmp_path, content, capsys):
    path = tmp_path / "broken.dxf"
    path.write_text(content)
    assert main(["section", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "broken.dxf" in err


def test_section_json_errors_keep_their_names(tmp_path, capsys):
    data = c_beam_section().to_dict()
    data["points"][25] = [2.0, 1.0]  # the paper's typo at P26
    p = tmp_path / "typo.json"
    p.write_text(json.dumps(data))
    assert main(["section", str(p)]) == 2
    err = capsys.readouterr().err
    assert "segment 26 (P26-P27)" in err and "half the chord" in err


def test_step_face_of_the_twin_is_the_c_beam_section(capsys):
    """The C-beam twin written by OCCT: its end caps are planar faces with the exact section."""
    from propgeo_occ.occ.plane_face import step_face_figure
    from pathlib import Path

    path = Path(__file__).parents[2] / "reference" / "c_beam_twin.step"
    ref = section_properties(c_beam_section(), warping=False)
    found = []
    for n in range(1, 60):
        try:
            fig = step_face_figure(path, n)
        except SectionError as exc:
            if "no face" in str(exc):
                break
            assert "not planar" in str(exc)
            continue
        p = section_properties(fig, warping=False)
        if abs(p.area - ref.area) < 1e-9 * ref.area:
            # the cap's plane frame is OCCT's, not the section's: compare what is frame-free
            for k in ("area", "perimeter", "ip_c", "i11_c", "i22_c", "s11", "s22", "r11_c", "r22_c"):
                assert getattr(p, k) == pytest.approx(getattr(ref, k), rel=1e-13), k
            o, ex, ey = fig.frame
            centroid = o + p.cx * ex + p.cy * ey
            assert centroid[:2] == pytest.approx([ref.cx, ref.cy], abs=1e-13)
            found.append(n)
    assert len(found) == 2
    assert main(["section", str(path), "--face", str(found[0]), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["area"] == pytest.approx(ref.area, rel=1e-13) and "frame" in out
    # the principal axis is an axis: phi in (−90°, 90°], the same as the section's whatever the
    # plane frame; the part's frame gives the section's own centroid and shear centre
    assert -90 < out["phi"] <= 90 and out["phi"] == pytest.approx(ref.phi, abs=1e-9)
    assert out["in_part"]["centroid"][:2] == pytest.approx([ref.cx, ref.cy], abs=1e-13)
    twin = section_properties(c_beam_section())
    assert out["j"] == pytest.approx(twin.j, rel=1e-9)  # frame-free
    assert out["in_part"]["shear_centre"][:2] == pytest.approx([twin.x_se, twin.y_se], abs=1e-9)


def test_non_planar_face_and_missing_face_number(capsys):
    from pathlib import Path

    path = str(Path(__file__).parents[2] / "reference" / "cylinder_twin.step")
    codes = [main(["section", path, "--face", str(n)]) for n in (1, 2, 3)]
    err = capsys.readouterr().err
    assert 2 in codes and "not planar" in err
    assert main(["section", path]) == 2 and "--face" in capsys.readouterr().err
    assert main(["section", path, "--face", "99"]) == 2 and "no face 99" in capsys.readouterr().err


def test_cap_of_a_build123d_solid():
    from build123d import Box, Cylinder, Axis

    from propgeo_occ.occ.plane_face import figure_from_occ_face

    solid = Box(4, 3, 2) - Cylinder(0.5, 2)
    cap = solid.faces().sort_by(Axis.Z)[-1]
    p = section_properties(figure_from_occ_face(cap.wrapped))
    assert p.area == pytest.approx(12 - math.pi * 0.25, rel=1e-14)
    assert p.ip_c == pytest.approx((4 * 3 * (16 + 9)) / 12 - math.pi * 0.5**4 / 2, rel=1e-14)


def test_plot_is_written_and_shows_the_section(tmp_path):
    from PIL import Image

    from propgeo_occ.sections.plot import PLOT_DPI, PLOT_SIZE_IN

    out = tmp_path / "c.png"
    path = tmp_path / "c.json"
    path.write_text(json.dumps(c_beam_section().to_dict()))
    assert main(["section", str(path), "--plot", str(out), "--no-warping"]) == 0
    img = np.asarray(Image.open(out).convert("RGB")).astype(float)
    assert img.shape == (int(PLOT_SIZE_IN[1] * PLOT_DPI), int(PLOT_SIZE_IN[0] * PLOT_DPI), 3)
    assert img.std() > 10  # not blank
    fill = np.all(np.abs(img - [0x9e, 0xca, 0xe1]) < 8, axis=2).mean()
    assert 0.05 < fill < 0.6  # the filled section covers part of the picture
    assert not list(tmp_path.glob(".*.tmp"))  # written atomically
    # with the torsion solve: the warping function as a colour map in place of the fill
    assert main(["section", str(path), "--plot", str(out)]) == 0
    img = np.asarray(Image.open(out).convert("RGB")).astype(float)
    colour = (img.max(axis=2) - img.min(axis=2)) > 40  # saturated pixels: the map (and its bar)
    assert 0.05 < colour.mean() < 0.6
    assert np.all(np.abs(img - [0x9e, 0xca, 0xe1]) < 8, axis=2).mean() < 0.01


def test_cli_section_subprocess_table():
    from importlib import resources

    src = resources.files("propgeo_occ.suite") / "data" / "c_beam.json"
    r = subprocess.run([sys.executable, "-m", "propgeo_occ.cli", "section", str(src)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "plastic sxx" in r.stdout and "10.251061869541" in r.stdout
