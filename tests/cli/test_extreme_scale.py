"""Geometry far from unit size: integrated at unit size by exact powers of two and scaled back,
or refused by name where float64 cannot hold the result. Never inf, NaN or lost digits."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest

import propgeo_occ as pg
from propgeo_occ import GeometryError, Section, SectionError
from propgeo_occ.properties import surface_properties


def _square(s):
    return {"points": [[0, 0], [s, 0], [s, s], [0, s]], "segments": [[1, 2, 0], [2, 3, 0], [3, 4, 0], [4, 1, 0]]}


def _disc(r):
    return {"points": [[r, 0], [-r, 0]], "segments": [[1, 2, r], [2, 1, r]]}


def _run(*args):
    return subprocess.run([sys.executable, "-m", "propgeo_occ.cli", *args], capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize("scale", [1e-70, 1e-45, 1e-25, 1e25, 1e45, 1e70])
def test_section_properties_are_exact_at_any_representable_scale(scale):
    p = pg.section_properties(Section.from_dict(_disc(scale)))
    assert p.area == pytest.approx(math.pi * scale**2, rel=1e-14)
    assert p.ixx_c == pytest.approx(math.pi * scale**4 / 4, rel=1e-14)
    assert p.errors["area"] <= 1e-13 * p.area and p.errors["area"] > 0


@pytest.mark.parametrize("scale, word", [(1e300, "overflow"), (1e80, "overflow"), (1e-160, "underflow"), (1e-80, "underflow")])
def test_sections_beyond_float64_are_refused_by_name(tmp_path, scale, word):
    path = tmp_path / "sq.json"
    path.write_text(json.dumps(_square(scale)))
    for cmd in (["section", str(path)], ["section", str(path), "--json"], ["extrude", str(path), "--length", "1"]):
        res = _run(*cmd)
        assert res.returncode == 2, (cmd, res.stdout, res.stderr)
        line = res.stderr.strip()
        assert len(line.splitlines()) == 1 and word in line and "sq.json" in line, line
        assert "Warning" not in res.stderr and res.stdout == ""
    with pytest.raises(SectionError, match=word):
        Section.from_dict(_square(scale))


@pytest.mark.parametrize("scale", [1e-55, 1e-35, 1e35, 1e55])
def test_solid_properties_are_exact_at_extreme_scales(scale):
    cube = pg.extrude(Section.from_dict(_square(1.0)), 1.0)
    solid = cube.transformed(scale * np.eye(3))
    p = pg.mass_properties(solid)
    s = float(np.diag(scale * np.eye(3))[0])
    assert p.volume == pytest.approx(s**3, rel=1e-14)
    assert p.area == pytest.approx(6 * s**2, rel=1e-14)
    np.testing.assert_allclose(p.centroid, 0.5 * s, rtol=1e-14)
    np.testing.assert_allclose(p.principal_moments, s**5 / 6, rtol=1e-13)
    # the estimate is scaled with the value: neither zero nor lost in the subnormal range
    assert 0 < p.error.volume <= 1e-13 * p.volume
    assert 0 < p.error.area <= 1e-13 * p.area
    assert np.all(np.isfinite(p.error.inertia))
    sp = surface_properties(solid)
    assert sp.area == pytest.approx(6 * s**2, rel=1e-14) and 0 < sp.area_error <= 1e-13 * sp.area


@pytest.mark.parametrize("scale, word", [(1e-70, "too small"), (1e70, "too large"), (1e-160, "too small"), (1e160, "too large")])
def test_solids_whose_moments_leave_float64_are_refused(scale, word):
    cube = pg.extrude(Section.from_dict(_square(1.0)), 1.0)
    solid = cube.transformed(scale * np.eye(3))
    with pytest.raises(GeometryError, match=word):
        pg.mass_properties(solid)


def test_far_from_origin_small_part_keeps_its_digits():
    # a 1e-40 cube at 1e-30 from the origin: the RIM works about the part's own box centre, so
    # the volume is that of the cube the (rounded) control points define, to round-off
    cube = pg.extrude(Section.from_dict(_square(1.0)), 1.0)
    solid = cube.transformed(1e-40 * np.eye(3), offset=(1e-30, 0, 0))
    width = (1e-30 + 1e-40) - 1e-30  # the x extent the rounded coordinates give (exact difference)
    exact = width * 1e-40 * 1e-40
    p = pg.mass_properties(solid)
    assert p.volume == pytest.approx(exact, rel=1e-13)
    assert p.error.volume >= abs(p.volume - exact)
    assert p.centroid[0] == pytest.approx(1e-30 + 0.5 * width, rel=1e-15)
