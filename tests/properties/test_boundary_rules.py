"""The boundary rule of several solids at once (face indices, names, per-face areas and their
estimates), its streamed form, its options, the round-off scale of far-away solids, and the
.vtu export read back array by array."""

import base64
import dataclasses
import math
import re

import numpy as np
import pytest

from propgeo_occ import PropgeoError, Solid, extrude
from propgeo_occ.properties.boundary import boundary_chunks, boundary_quadrature_of
from propgeo_occ.sections.shapes import circle, filleted_polygons, rectangle


def _box(a, b, c, x0=0.0):
    return extrude(filleted_polygons([rectangle(a, b, center=(x0 + a / 2, b / 2))]), c)


def _cylinder(r, h, cx=0.0):
    return extrude(circle(r, (cx, 0.0)), h)


@pytest.fixture(scope="module")
def pair():
    box = _box(1.0, 2.0, 3.0)
    cyl = _cylinder(1.5, 2.0, cx=10.0)
    cyl = Solid(tuple(dataclasses.replace(f, name="") for f in cyl.faces), "cyl")
    return box, cyl


def test_two_solids_in_one_rule_keep_their_faces_apart(pair):
    box, cyl = pair
    q = boundary_quadrature_of([box, cyl])
    nb, nc = len(box.faces), len(cyl.faces)
    assert set(np.unique(q.face)) == set(range(nb + nc))
    assert q.face_names[:nb] == tuple(f.name for f in box.faces)
    assert q.face_names[nb:] == tuple(f"face {k + 1} of cyl" for k in range(nc))
    area = np.bincount(q.face, q.weights, minlength=nb + nc)
    np.testing.assert_allclose(area[:nb].sum(), 2 * (2 + 3 + 6), rtol=1e-14)
    np.testing.assert_allclose(area[nb:].sum(), 2 * math.pi * 1.5**2 + 2 * math.pi * 1.5 * 2.0, rtol=1e-13)
    assert q.face_area_error.shape == (nb + nc,) and np.all(q.face_area_error < 1e-12 * area)
    assert np.all(q.face_area_error > 0)  # round-off at least
    volume = q.integrate(lambda x, n: np.einsum("ij,ij->i", x, n) / 3)
    assert volume.value == pytest.approx(6.0 + math.pi * 1.5**2 * 2.0, rel=1e-13)
    assert volume.error < 1e-11 * volume.value
    # the lower rule is a real second rule, on the same faces
    assert len(q.lower.weights) != len(q.weights) or not np.array_equal(q.lower.points, q.points)
    assert set(np.unique(q.lower.face)) == set(range(nb + nc))


def test_the_streamed_rule_is_the_whole_rule_of_several_solids(pair):
    q = boundary_quadrature_of(list(pair))
    chunks = list(boundary_chunks(list(pair)))
    np.testing.assert_array_equal(np.concatenate([c.face for c in chunks]), q.face)
    np.testing.assert_array_equal(np.concatenate([c.weights for c in chunks]), q.weights)
    np.testing.assert_array_equal(np.concatenate([c.points for c in chunks]), q.points)


def test_a_fixed_order_from_one_point_and_bad_options(pair):
    box, _ = pair
    q1 = boundary_quadrature_of([box], order=1)  # one point per direction: planar faces' areas exact
    assert q1.factor == 2.0 and set(np.unique(q1.face)) == set(range(len(box.faces)))
    assert np.bincount(q1.face, q1.weights).sum() == pytest.approx(22.0, rel=1e-14)
    assert boundary_quadrature_of([box]).factor == 1.0
    for bad in (0, -2, 1.5):
        with pytest.raises(PropgeoError, match=re.escape(f"order must be a positive number of Gauss points, got {bad!r}")):
            boundary_quadrature_of([box], order=bad)
    for bad in (0.0, -1e-9, float("nan")):
        with pytest.raises(PropgeoError, match=r"^rtol must be positive, got "):
            boundary_quadrature_of([box], rtol=bad)


def test_far_from_the_origin_the_round_off_bound_grows_with_the_distance():
    near, far = _box(1.0, 1.0, 1.0), _box(1.0, 1.0, 1.0, x0=1e6)
    qn, qf = boundary_quadrature_of([near]), boundary_quadrature_of([far])
    assert qn.far == pytest.approx(1.0 + near.reach / near.size)
    assert qf.far == pytest.approx(1.0 + far.reach / far.size) and qf.far > 1e5
    one = lambda x: np.ones(len(x))  # noqa: E731
    en, ef = qn.integrate(one).error, qf.integrate(one).error
    assert ef > 1e5 * en * 0.5
    assert abs(qf.integrate(one).value - 6.0) <= ef  # and it still covers the exact area


def _vtu_arrays(text: str) -> dict:
    out = {}
    for m in re.finditer(r'<DataArray type="(\w+)"(?: Name="(\w+)")? NumberOfComponents="(\d)" format="binary">([^<]*)</DataArray>', text):
        vtk, name, comps, payload = m.groups()
        raw = base64.b64decode(payload)
        (size,) = np.frombuffer(raw[:4], "<u4")
        dtype = {"Float64": "<f8", "Int32": "<i4", "UInt8": "u1"}[vtk]
        vals = np.frombuffer(raw[4:], dtype)
        assert len(raw) - 4 == size
        out[name or "points"] = vals.reshape(-1, int(comps)) if int(comps) > 1 else vals
    return out


def test_the_vtu_export_reads_back_exactly(pair, tmp_path):
    q = boundary_quadrature_of(list(pair))
    text = q.save(tmp_path / "rule.vtu").read_text()
    n = len(q)
    assert f'NumberOfPoints="{n}" NumberOfCells="{n}"' in text and text.startswith('<?xml version="1.0"?>')
    a = _vtu_arrays(text)
    np.testing.assert_array_equal(a["weight"], q.weights)
    np.testing.assert_array_equal(a["normal"], q.normals)
    np.testing.assert_array_equal(a["face"], q.face)
    np.testing.assert_array_equal(a["uv"], q.uv)
    np.testing.assert_array_equal(a["points"], q.points)
    np.testing.assert_array_equal(a["connectivity"], np.arange(n))
    np.testing.assert_array_equal(a["offsets"], np.arange(1, n + 1))
    np.testing.assert_array_equal(a["types"], np.ones(n))
    d = np.load(q.save(tmp_path / "rule.npz"))
    for k in ("points", "weights", "normals", "face", "uv", "face_area_error"):
        np.testing.assert_array_equal(d[k], getattr(q, k), err_msg=k)
    assert tuple(d["face_names"]) == q.face_names
    with pytest.raises(PropgeoError, match=r"rule\.csv: the output must end in \.npz or \.vtu"):
        q.save(tmp_path / "rule.csv")


def test_a_sphere_rule_has_unit_outward_normals_and_no_point_at_its_poles():
    """The revolved sphere (r = 3 about the origin): its poles have a vanishing area element;
    the rule carries no point there, positive weights, unit normals along the radius, and the
    solid angle it subtends is 4π inside and 0 outside."""
    from propgeo_occ.properties.boundary import double_layer, solid_angle_sum
    from propgeo_occ.suite.cases import builtin_cases

    sphere = {c.name: c for c in builtin_cases()}["sphere"].solid()
    q = boundary_quadrature_of([sphere])
    r = np.linalg.norm(q.points, axis=1)
    np.testing.assert_allclose(r, 3.0, rtol=1e-14)
    assert np.all(q.weights > 0)
    np.testing.assert_allclose(np.linalg.norm(q.normals, axis=1), 1.0, rtol=1e-15)
    np.testing.assert_allclose(q.normals, q.points / r[:, None], atol=1e-13)
    assert np.abs(q.points[:, 1]).max() < 3.0  # the poles (0, ±3, 0) are not among the points
    assert q.weights.sum() == pytest.approx(4 * math.pi * 9.0, rel=1e-13)
    inside = solid_angle_sum(q, (0.5, -0.3, 1.0))
    assert abs(inside.value - 4 * math.pi) <= max(inside.error, 1e-12)
    outside = solid_angle_sum(q, (7.0, 1.0, 0.0))
    assert abs(outside.value) <= max(outside.error, 1e-12)
    f = double_layer((1.0, 2.0, 3.0))(np.array([[2.0, 2.0, 3.0], [1.0, 0.0, 3.0]]))
    np.testing.assert_allclose(f, [[1.0, 0.0, 0.0], [0.0, -0.25, 0.0]], rtol=1e-15)
