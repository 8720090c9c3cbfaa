"""The quadrature as a product (pg.boundary_quadrature, integrate_surface, flux, the exports and
``propgeo quadrature``): its points and weights reproduce the solids' own integrals, Gauss's
law holds with an honest estimate, and the files open."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

import propgeo_occ as pg
from propgeo_occ.cli import main
from propgeo_occ.errors import PropgeoError
from propgeo_occ.properties.boundary import solid_angle_sum

ROOT = Path(__file__).resolve().parents[2]
BEAM = ROOT / "examples" / "c_beam.step"


def _moments_agree(solid, q, tol=1e-12):
    """Σw = the faces' area; Σw (x·n)/3, Σw x (x·n)/4, Σw x xᵀ (x·n)/5 = the volume and its first
    and second moments from mass_properties (Euler's identity div(x^α x) = (|α| + 3) x^α)."""
    p = pg.mass_properties(solid)
    faces = q.face >= 0
    assert abs(q.weights[faces].sum() - p.area) <= tol * p.area
    xn = lambda x, n: np.einsum("ij,ij->i", x, n)  # noqa: E731
    vol = q.integrate(lambda x, n: xn(x, n) / 3)
    first = q.integrate(lambda x, n: x * (xn(x, n) / 4)[:, None])
    second = q.integrate(lambda x, n: x[:, :, None] * x[:, None, :] * (xn(x, n) / 5)[:, None, None])
    size = solid.size
    io = p.inertia_origin
    s = np.trace(io) / 2 * np.eye(3) - io  # ∫ x xᵀ dV from the inertia about the origin
    scale = p.volume * (size + np.abs(p.centroid).max()) ** 2
    assert abs(vol.value - p.volume) <= tol * p.volume
    assert np.abs(first.value - p.volume * p.centroid).max() <= tol * p.volume * (size + np.abs(p.centroid).max())
    assert np.abs(second.value - s).max() <= tol * scale
    return p


def test_the_c_beam_rule_gives_its_area_volume_and_moments():
    model = pg.load_step(BEAM)
    (solid,) = model.solids()
    q = pg.boundary_quadrature(model)
    assert q.points.shape == (len(q), 3) and q.normals.shape == (len(q), 3) and q.face.shape == (len(q),)
    assert np.allclose(np.linalg.norm(q.normals, axis=1), 1.0, atol=1e-14)
    assert len(q.face_names) == len(solid.faces) and q.face_area_error.shape == (len(solid.faces),)
    _moments_agree(solid, q)


CLOSED = ["as1-oc-214.stp", "occt_screw.step", "kicad_sot-23.step", "b123d_m6_countersunk_screw.step", "dm1-id-214.stp"]


@pytest.mark.parametrize("name", CLOSED)
def test_corpus_solids(name, corpus):
    model = pg.load_step(corpus / name)
    for solid in model.solids()[:3]:
        q = pg.boundary_quadrature(solid)
        _moments_agree(solid, q)


@pytest.mark.parametrize("name", ["c_beam.step", "occt_caxif_b2-oc-214.stp", "as1-oc-214.stp"])
def test_each_point_is_its_face_surface_at_its_uv(name, corpus):
    path = BEAM if name == "c_beam.step" else corpus / name
    model = pg.load_step(path)
    faces = [f for s in model.solids() for f in s.faces]
    q = pg.boundary_quadrature(model)
    on = q.face >= 0
    assert np.isnan(q.uv[~on]).all() and not np.isnan(q.uv[on]).any()
    size = max(s.size for s in model.solids())
    for k in np.unique(q.face[on]):
        sel = q.face == k
        x = faces[k].surface.points(q.uv[sel, 0], q.uv[sel, 1])
        assert np.abs(x - q.points[sel]).max() <= 1e-14 * size, (k, faces[k].name)


def test_a_leaky_box_needs_its_closing_pieces():
    from occ_builders import leaky_box

    (solid,) = pg.solids_of(leaky_box(1e-3, "top"))
    closed = pg.boundary_quadrature(solid)
    assert np.any(closed.face < 0)
    p = _moments_agree(solid, closed)
    open_ = pg.boundary_quadrature(solid, closure=False)
    assert not np.any(open_.face < 0)
    vol = open_.flux(lambda x: x / 3)
    assert abs(vol.value - p.volume) > 1e-9 * p.volume  # the faces alone leave the gaps' volume out


def _filleted_box():
    from build123d import Box, fillet

    return fillet(Box(40, 20, 10).edges(), 2.0)


def _double_layer(p):
    p = np.asarray(p, dtype=float)

    def field(x):
        d = x - p
        return d / (np.einsum("ij,ij->i", d, d) ** 1.5)[:, None]

    return field


def test_gauss_law_inside_and_outside_a_filleted_box():
    """The solid angle, refined for the kernel itself (pg.flux): 4π inside the material, 0
    outside, to 1e-10 of 4π at points 1 % of the size or more from the surface (near the planes,
    the edge fillets and the corner patches), and still with the estimate covering the error
    down to 1e-4 mm from a face."""
    (solid,) = pg.solids_of(_filleted_box())
    size = solid.size
    inside = [(0, 0, 0), (15, 5, 2), (-18.5, 0, 0), (-4.3, -1.9, -2.5), (0, 0, 5 - 0.01 * size)]
    outside = [(0, 0, 5 + 0.01 * size), (30, 0, 0), (19.5, 9.5, 4.5)]  # the last: off a corner's fillets
    for p, expected in [(p, 4 * math.pi) for p in inside] + [(p, 0.0) for p in outside]:
        r = pg.flux(solid, _double_layer(p), rtol=1e-13)
        assert abs(r.value - expected) <= 1e-10 * 4 * math.pi, (p, r.value - expected)
        assert abs(r.value - expected) <= r.error, (p, r)
    for d in (1e-2, 1e-3, 1e-4):
        for side, expected in ((-1, 4 * math.pi), (1, 0.0)):
            r = pg.flux(solid, _double_layer((-4.3, -1.9, -5 - side * d)), rtol=1e-13)
            assert abs(r.value - expected) <= r.error, (d, side, r)


def test_the_point_set_carries_an_honest_estimate_for_a_kernel():
    """The moments' rule (no field known in advance), used for the solid angle: its value is
    what its points give, and the second rule's difference covers the error."""
    q = pg.boundary_quadrature(_filleted_box())
    for p, expected in [((0, 0, 0), 4 * math.pi), ((15, 5, 2), 4 * math.pi), ((30, 0, 0), 0.0)]:
        r = solid_angle_sum(q, p)
        assert abs(r.value - expected) <= r.error, (p, r)


def test_vector_and_tensor_fields_and_bad_fields():
    q = pg.boundary_quadrature(pg.load_step(BEAM))
    a = pg.integrate_surface(pg.load_step(BEAM), lambda x: np.ones(len(x)))
    assert abs(a.value - q.weights[q.face >= 0].sum() - q.weights[q.face < 0].sum()) <= 1e-12 * a.value
    n = q.integrate(lambda x, n: n)  # ∮ n dA = 0 on a closed surface
    assert n.value.shape == (3,) and np.abs(n.value).max() <= 1e-12 * a.value
    t = q.integrate(lambda x, n: x[:, :, None] * n[:, None, :])  # ∮ x nᵀ dA = V · I
    v = pg.mass_properties(pg.load_step(BEAM).solids()[0]).volume
    assert np.abs(t.value - v * np.eye(3)).max() <= 1e-12 * v
    with pytest.raises(PropgeoError, match="one value"):
        q.integrate(lambda x: np.ones(3))
    with pytest.raises(PropgeoError, match="3-vector"):
        q.flux(lambda x: np.ones(len(x)))
    with pytest.raises(PropgeoError, match="order"):
        pg.boundary_quadrature(pg.load_step(BEAM), order=0)


def test_a_fixed_order_is_covered_by_its_estimate():
    model = pg.load_step(BEAM)
    exact = pg.mass_properties(model.solids()[0])
    q = pg.boundary_quadrature(model, order=3)
    area = q.weights[q.face >= 0].sum()
    assert abs(area - exact.area) <= q.face_area_error.sum()
    vol = q.flux(lambda x: x / 3)
    assert abs(vol.value - exact.volume) <= vol.error


def test_npz_and_vtu_exports_and_the_command(tmp_path, capsys):
    vtk = pytest.importorskip("vtk")
    q = pg.boundary_quadrature(pg.load_step(BEAM))
    data = np.load(q.save(tmp_path / "q.npz"))
    assert np.array_equal(data["points"], q.points) and np.array_equal(data["weights"], q.weights)
    assert list(data["face_names"]) == list(q.face_names)
    assert main(["quadrature", str(BEAM), "-o", str(tmp_path / "q.vtu"), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["points"] == len(q)
    reader = vtk.vtkXMLUnstructuredGridReader()
    reader.SetFileName(str(tmp_path / "q.vtu"))
    reader.Update()
    grid = reader.GetOutput()
    assert grid.GetNumberOfPoints() == len(q) and grid.GetNumberOfCells() == len(q)
    pd = grid.GetPointData()
    assert {pd.GetArrayName(i) for i in range(pd.GetNumberOfArrays())} == {"weight", "normal", "face", "uv"}
    uv = np.array([pd.GetArray("uv").GetTuple2(i) for i in range(len(q))])
    assert np.array_equal(np.isnan(uv), np.isnan(q.uv)) and np.array_equal(uv[~np.isnan(uv)], q.uv[~np.isnan(q.uv)])
    w = np.array([pd.GetArray("weight").GetValue(i) for i in range(len(q))])
    assert np.array_equal(w, q.weights)
    assert main(["quadrature", str(BEAM), "-o", str(tmp_path / "q.txt")]) == 2


def test_the_streamed_rule_is_the_whole_rule_in_chunks():
    model = pg.load_step(BEAM)
    q = pg.boundary_quadrature(model)
    chunks = list(pg.boundary_quadrature_chunks(model))
    assert len(chunks) >= 2 and sum(len(c.weights) for c in chunks) == len(q)
    assert np.array_equal(np.concatenate([c.weights for c in chunks]), q.weights)
    assert np.array_equal(np.concatenate([c.face for c in chunks]), q.face)
