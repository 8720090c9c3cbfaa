"""Mass of parts and assemblies with their materials: a constructed assembly of known closed form
(three boxes and a cylinder of four densities, rotated, nested two levels), the densities the
corpus's files carry in each unit form, a unit that does not resolve, and two overlapping boxes."""

import math
import re

import numpy as np
import pytest

pytest.importorskip("cadquery")

import cadquery as cq  # noqa: E402

from propgeo_occ.analysis.files import analyse_step  # noqa: E402
from propgeo_occ.analysis.materials import MaterialError, load_material_map  # noqa: E402
from propgeo_occ.properties.frames import inertia_about, moment_about_axis  # noqa: E402

DENSITY = {"b1": 1000.0, "b2": 2000.0, "b3": 3000.0, "c1": 7850.0}  # kg/m³
KG_PER_MM3 = 1e-9


def _rotation(axis, degrees):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    t = math.radians(degrees)
    k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(t) * k + (1 - math.cos(t)) * k @ k


# (name, shape's local inertia factor about its centre per unit mass, volume, placements outer to inner)
SUB = ((10.0, 0.0, 0.0), (0, 1, 0), 45.0)
PARTS = {
    "b1": ("box", (2.0, 3.0, 4.0), [SUB, ((1.0, 2.0, 3.0), (0, 0, 1), 30.0)]),
    "c1": ("cylinder", (1.0, 5.0), [SUB, ((-2.0, 0.0, 1.0), (1, 0, 0), 90.0)]),
    "b2": ("box", (1.0, 1.0, 5.0), [((0.0, 5.0, 0.0), (0, 0, 1), 0.0)]),
    "b3": ("box", (6.0, 1.0, 1.0), [((0.0, 0.0, -7.0), (1, 1, 1), 60.0)]),
}


@pytest.fixture(scope="module")
def assembly(tmp_path_factory):
    shapes = {"b1": cq.Workplane().box(2, 3, 4), "c1": cq.Workplane().cylinder(5, 1),
              "b2": cq.Workplane().box(1, 1, 5), "b3": cq.Workplane().box(6, 1, 1)}
    sub = cq.Assembly(name="sub")
    for name in ("b1", "c1"):
        loc = PARTS[name][2][1]
        sub.add(shapes[name], name=name, loc=cq.Location(loc[0], loc[1], loc[2]))
    top = cq.Assembly(name="top")
    top.add(sub, name="sub1", loc=cq.Location(*SUB))
    for name in ("b2", "b3"):
        loc = PARTS[name][2][0]
        top.add(shapes[name], name=name, loc=cq.Location(loc[0], loc[1], loc[2]))
    path = tmp_path_factory.mktemp("assy") / "assy.step"
    top.export(str(path))
    return path


def _closed_form():
    """Mass (kg), centre of mass (mm), inertia about it and about the origin (kg·mm²)."""
    parts = []
    for name, (kind, dims, locs) in PARTS.items():
        if kind == "box":
            a, b, c = dims
            vol = a * b * c
            local = np.diag([b * b + c * c, a * a + c * c, a * a + b * b]) / 12.0
        else:
            r, h = dims
            vol = math.pi * r * r * h
            local = np.diag([(3 * r * r + h * h) / 12.0, (3 * r * r + h * h) / 12.0, r * r / 2.0])
        R, t = np.eye(3), np.zeros(3)
        for offset, axis, angle in locs:  # outer first: x -> R_outer (R_inner x + t_inner) + t_outer
            Ri = _rotation(axis, angle)
            R, t = R @ Ri, R @ np.asarray(offset) + t
        m = DENSITY[name] * KG_PER_MM3 * vol
        parts.append((m, t, m * R @ local @ R.T))
    M = math.fsum(m for m, _, _ in parts)
    C = sum(m * c for m, c, _ in parts) / M

    def about(p):
        return sum(i + m * ((c - p) @ (c - p) * np.eye(3) - np.outer(c - p, c - p)) for m, c, i in parts)

    return M, C, about(C), about(np.zeros(3)), about


@pytest.fixture(scope="module")
def report(assembly, tmp_path_factory):
    toml = tmp_path_factory.mktemp("map") / "materials.toml"
    toml.write_text('density_unit = "kg/m^3"\n[products]\n' + "".join(f'"{k}*" = {v}\n' for k, v in DENSITY.items()))
    return analyse_step(assembly, engine="rim", materials=str(toml), about=((1.0, -2.0, 3.0), [[0, 1, 0], [-1, 0, 0]]))


def _close(got, want, err, what):
    got, want, err = np.asarray(got, float), np.asarray(want, float), np.asarray(err, float)
    scale = np.max(np.abs(want))
    assert np.all(np.abs(got - want) <= 1e-13 * scale), (what, np.max(np.abs(got - want)) / scale)
    assert np.all(np.abs(got - want) <= err + 4e-16 * scale), (what, "estimate", np.abs(got - want), err)


def test_the_assembly_total_is_the_closed_form(report):
    M, C, I_c, I_o, about = _closed_form()
    total = report.masses.nodes[0]
    assert total.label == "top" and total.bodies == 4 and total.complete
    p = total.props
    _close(p.mass, M, p.error.mass, "mass")
    _close(p.centroid, C, p.error.centroid, "centre of mass")
    _close(p.inertia, I_c, p.error.inertia, "inertia about the centre of mass")
    _close(p.inertia_origin, I_o, p.error.inertia, "inertia about the origin")
    # about a given point and axes (x along +y, y along -x): R I_p Rᵀ
    R = np.array([[0, 1, 0], [-1, 0, 0], [0, 0, 1]], float)
    frame = report.masses.about
    _close(frame.tensor, R @ about(np.array([1.0, -2.0, 3.0])) @ R.T, frame.error, "inertia about the user's frame")
    # the moment about a line through (5, 0, 0) along (1, 2, 2)
    n = np.array([1.0, 2.0, 2.0]) / 3.0
    value, err = moment_about_axis(p, (5.0, 0.0, 0.0), (1.0, 2.0, 2.0))
    _close(value, n @ about(np.array([5.0, 0.0, 0.0])) @ n, err, "moment about an axis")


def test_the_sub_assembly_and_each_part_weigh_what_they_should(report):
    nodes = {n.label: n for n in report.masses.nodes}
    sub = [n for n in nodes.values() if n.depth == 1 and n.bodies == 2]
    assert len(sub) == 1
    vols = {"b1": 24.0, "c1": math.pi * 5.0}
    want = sum(DENSITY[k] * KG_PER_MM3 * v for k, v in vols.items())
    assert sub[0].props.mass == pytest.approx(want, rel=1e-13)
    for body, bm in zip(report.bodies, report.masses.bodies):
        key = body.product.split("/")[0]
        assert bm.material.source == "map" and bm.material.density == DENSITY[key]
    d = report.to_dict()
    assert d["units"]["mass"] == "kg" and d["units"]["inertia"] == "kg·mm^2" and d["mass"]["complete"]
    assert d["mass"]["assembly"][0]["share_of_total_mass"] == 1.0


def test_grams_and_pounds(assembly, tmp_path):
    toml = tmp_path / "m.toml"
    toml.write_text('[products]\n"*" = "1 g/cm^3"\n')
    g = analyse_step(assembly, engine="rim", materials=str(toml), mass_unit="g").masses.nodes[0].props
    lb = analyse_step(assembly, engine="rim", materials=str(toml), mass_unit="lb").masses.nodes[0].props
    volume = 24.0 + 5.0 + 6.0 + math.pi * 5.0  # mm³; 1 g/cm³ = 1e-3 g/mm³
    assert g.mass == pytest.approx(volume * 1e-3, rel=1e-13)
    assert lb.mass == pytest.approx(volume * 1e-6 / 0.45359237, rel=1e-13)


def test_a_body_without_a_density_leaves_the_total_incomplete(assembly, tmp_path):
    toml = tmp_path / "m.toml"
    toml.write_text('[products]\n"b1*" = 1000\n')
    m = analyse_step(assembly, engine="rim", materials=str(toml)).masses
    top = m.nodes[0]
    assert not top.complete and len(top.missing) == 3 and top.props.mass == pytest.approx(24e-6, rel=1e-13)
    assert m.bodies[1].props is None and m.bodies[1].material is None


def test_material_maps_are_read_or_refused_by_name(tmp_path):
    csv = tmp_path / "m.csv"
    csv.write_text("match,density,unit,name\nproduct:b*,7.85,g/cm^3,steel\nmaterial:ABS Plastic,1060,,\n")
    mm = load_material_map(csv)
    assert mm.lookup("b2", "top/b2", None).density == pytest.approx(7850.0)
    assert mm.lookup("x", "top/x", "abs plastic").density == 1060.0 and mm.lookup("x", "top/x", None) is None
    for text, words in (('[products]\n"a" = -1\n', "positive"), ('[products]\n"a" = "2 kg/furlong^3"\n', "not a density unit"),
                        ('[parts]\n"a" = 1\n', "unknown keys"), ("[products\n", "not a TOML")):
        bad = tmp_path / "bad.toml"
        bad.write_text(text)
        with pytest.raises(MaterialError, match=words):
            load_material_map(bad)


def test_fill_keeps_the_files_density(corpus, tmp_path):
    toml = tmp_path / "m.toml"
    toml.write_text('[products]\n"*" = 1\n')
    horn = corpus / "soarm_passive_horn.step"
    kept = analyse_step(horn, engine="rim", materials=load_material_map(toml, fill=True)).masses.bodies[0]
    over = analyse_step(horn, engine="rim", materials=str(toml)).masses.bodies[0]
    assert kept.material.density == 7850.0 and kept.material.source == "file"
    assert over.material.density == 1.0 and over.material.source == "map"


# --- the densities the corpus's files carry -------------------------------------------------------

CORPUS_DENSITIES = {  # kg/m³, from the file's value and its unit
    "soarm_passive_horn.step": {"Steel": 7850.0},
    "soarm_handle_so101.step": {"ABS Plastic": 1060.0},
    "occt_bug33569.stp": {"STAHL_ALLGEMEIN": 7.85e-6 * 1e9},  # kg/mm³
}


@pytest.mark.parametrize("name", ["soarm_passive_horn.step", "soarm_handle_so101.step", "occt_bug33569.stp",
                                  "dm1-id-214.stp", "dm1-pe-214.stp"])
def test_every_body_gets_the_files_density(corpus, name):
    m = analyse_step(corpus / name, engine="rim").masses
    solids = [b for b in m.bodies]
    assert solids and all(b.material is not None and b.material.density and b.material.source == "file" for b in solids)
    assert m.nodes[0].complete and m.nodes[0].props.mass > 0
    if name in ("soarm_passive_horn.step", "soarm_handle_so101.step", "occt_bug33569.stp"):
        (want,) = CORPUS_DENSITIES[name].items()
        assert all(b.material.name == want[0] and b.material.density == pytest.approx(want[1], rel=1e-14) for b in solids)
    if name.startswith("dm1"):  # steel, titanium and inconel: the three densities of the bolt, bracket and nut
        assert sorted({round(b.material.density) for b in solids}) in ([4432, 7895, 8228], [4429, 7889, 8221])


def test_pound_per_cubic_inch_is_converted(corpus):
    """dm1-id writes the bolts' density as 0.285230375059732 lb/in³, its pound a conversion-based
    unit of 0.4536 kg (as the file says, not 0.45359237) and its inch of 25.4 mm."""
    m = analyse_step(corpus / "dm1-id-214.stp", engine="rim").masses
    bolts = [b for body, b in zip(m.bodies, m.bodies) if b.material.density == pytest.approx(7895.28, rel=1e-5)]
    assert len(bolts) == 3
    assert bolts[0].material.density == pytest.approx(0.285230375059732 * 0.4536 / 0.0254**3, rel=1e-14)


def _horn_with(corpus, tmp_path, mutate):
    text = (corpus / "soarm_passive_horn.step").read_text()
    path = tmp_path / "horn.step"
    path.write_text(mutate(text))
    return analyse_step(path, engine="rim").masses.bodies[0]


def test_grams_per_cubic_centimetre(corpus, tmp_path):
    def g_cm3(t):
        t = t.replace("SI_UNIT(.KILO.,.GRAM.)", "SI_UNIT($,.GRAM.)").replace("POSITIVE_RATIO_MEASURE(7850.)", "POSITIVE_RATIO_MEASURE(7.85)")
        t = t.replace("#92=DERIVED_UNIT_ELEMENT(#172,-3.);", "#92=DERIVED_UNIT_ELEMENT(#9001,-3.);\n"
                      "#9001=(LENGTH_UNIT()NAMED_UNIT(*)SI_UNIT(.CENTI.,.METRE.));")
        return t
    b = _horn_with(corpus, tmp_path, g_cm3)
    assert b.material.density == pytest.approx(7850.0, rel=1e-14) and b.props is not None


def test_pounds_per_cubic_inch_written_as_conversion_based_units(corpus, tmp_path):
    def lb_in3(t):
        t = t.replace("#93=(\nMASS_UNIT()\nNAMED_UNIT(*)\nSI_UNIT(.KILO.,.GRAM.)\n);",
                      "#93=(CONVERSION_BASED_UNIT('POUND',#9002)MASS_UNIT()NAMED_UNIT(#9006));\n"
                      "#9002=MASS_MEASURE_WITH_UNIT(MASS_MEASURE(453.59237),#9003);\n"
                      "#9003=(MASS_UNIT()NAMED_UNIT(*)SI_UNIT($,.GRAM.));\n"
                      "#9006=DIMENSIONAL_EXPONENTS(0.,1.,0.,0.,0.,0.,0.);")
        t = t.replace("#92=DERIVED_UNIT_ELEMENT(#172,-3.);", "#92=DERIVED_UNIT_ELEMENT(#9004,-3.);\n"
                      "#9004=(CONVERSION_BASED_UNIT('INCH',#9005)LENGTH_UNIT()NAMED_UNIT(#9007));\n"
                      "#9005=LENGTH_MEASURE_WITH_UNIT(LENGTH_MEASURE(25.4),#9008);\n"
                      "#9007=DIMENSIONAL_EXPONENTS(1.,0.,0.,0.,0.,0.,0.);\n"
                      "#9008=(LENGTH_UNIT()NAMED_UNIT(*)SI_UNIT(.MILLI.,.METRE.));")
        return t.replace("POSITIVE_RATIO_MEASURE(7850.)", f"POSITIVE_RATIO_MEASURE({7850.0 * 0.0254**3 / 0.45359237!r})")
    b = _horn_with(corpus, tmp_path, lb_in3)
    assert b.material.density == pytest.approx(7850.0, rel=1e-13) and b.props is not None


def test_a_density_unit_that_does_not_resolve_is_refused_by_name(corpus, tmp_path):
    b = _horn_with(corpus, tmp_path, lambda t: t.replace("SI_UNIT(.KILO.,.GRAM.)", "SI_UNIT($,.SECOND.)"))
    assert b.props is None and re.search(r"entity #93: \.SECOND\. is no unit of mass or length", b.material.problem)
    wrong = _horn_with(corpus, tmp_path, lambda t: t.replace("#92=DERIVED_UNIT_ELEMENT(#172,-3.);",
                                                            "#92=DERIVED_UNIT_ELEMENT(#172,-2.);"))
    assert wrong.props is None and "not mass / length³" in wrong.material.problem


def test_pythonoccs_mass_cubed_unit_is_named(corpus):
    m = analyse_step(corpus / "pyocc_eight_cyl.stp", engine="rim").masses
    first = m.bodies[0]
    assert first.props is None and "mass^3 · length^2, not mass / length³" in first.material.problem
    assert first.material.name == "Material Name 1" and not m.nodes[0].complete


# --- overlaps ---------------------------------------------------------------------------------------

def test_two_overlapping_boxes_in_a_compound(tmp_path):
    """Boxes 2×2×2 at the origin and at (1, 0.5, 0): they share 1 × 1.5 × 2 = 3."""
    a = cq.Solid.makeBox(2, 2, 2)
    b = cq.Solid.makeBox(2, 2, 2).translate(cq.Vector(1, 0.5, 0))
    path = tmp_path / "two.step"
    cq.Compound.makeCompound([a, b]).exportStep(str(path))
    toml = tmp_path / "m.toml"
    toml.write_text('[products]\n"*" = 1000\n')
    kept = analyse_step(path, engine="rim", materials=str(toml), overlaps="report")
    (o,) = kept.masses.overlaps
    assert abs(o.volume - 3.0) <= 1e-12 * 3.0 and o.error <= 1e-12 and o.how == "RIM on OCCT's common"
    assert o.mass == pytest.approx(3.0 * 1000 * KG_PER_MM3, rel=1e-12)
    total = kept.masses.nodes[0].props
    assert total.mass == pytest.approx(16.0 * 1000 * KG_PER_MM3, rel=1e-13) and not kept.masses.overlaps_subtracted
    union = analyse_step(path, engine="rim", materials=str(toml), overlaps="subtract").masses
    u = union.nodes[0].props
    assert union.overlaps_subtracted and abs(u.mass - 13.0 * 1000 * KG_PER_MM3) <= 1e-12 * u.mass
    # the union's centre of mass: (8·(1,1,1) + 8·(2,1.5,1) − 3·(1.5,1.25,1)) / 13
    want = (8 * np.array([1, 1, 1.0]) + 8 * np.array([2, 1.5, 1.0]) - 3 * np.array([1.5, 1.25, 1.0])) / 13
    assert np.allclose(u.centroid, want, rtol=0, atol=1e-12)
    off = analyse_step(path, engine="rim", materials=str(toml), overlaps="off").masses
    assert off.overlaps == ()


def test_touching_boxes_do_not_overlap(tmp_path):
    a = cq.Solid.makeBox(2, 2, 2)
    b = cq.Solid.makeBox(2, 2, 2).translate(cq.Vector(2, 0, 0))
    path = tmp_path / "touch.step"
    cq.Compound.makeCompound([a, b]).exportStep(str(path))
    assert analyse_step(path, engine="rim", overlaps="report").masses.overlaps == ()


def test_frames_refuse_what_is_no_frame(report):
    p = report.masses.nodes[0].props
    from propgeo_occ.errors import GeometryError

    with pytest.raises(GeometryError, match="orthonormal"):
        inertia_about(p, (0, 0, 0), [[1, 0, 0], [0, 1, 0], [0, 0, -1]])
    with pytest.raises(GeometryError, match="non-zero"):
        moment_about_axis(p, (0, 0, 0), (0, 0, 0))


def test_compare_names_a_material_that_changed(corpus, tmp_path):
    from propgeo_occ.settings import CompareSettings
    from propgeo_occ.translation.pairs import PairVerdict, compare

    horn = corpus / "soarm_passive_horn.step"
    alu = tmp_path / "horn_alu.step"
    alu.write_text(horn.read_text().replace("POSITIVE_RATIO_MEASURE(7850.)", "POSITIVE_RATIO_MEASURE(2700.)")
                   .replace("DESCRIPTIVE_REPRESENTATION_ITEM('Steel','Steel')", "DESCRIPTIVE_REPRESENTATION_ITEM('Aluminium','')"))
    (pair,) = compare(horn, alu, CompareSettings(budget=5)).pairs
    (why,) = [r for r in pair.all_reasons() if r.what == "material"]
    assert why.verdict is PairVerdict.DIFFERS and "A Steel (7850 kg/m³), B Aluminium (2700 kg/m³)" in why.text
    assert pair.verdict is PairVerdict.DIFFERS
    (same,) = compare(horn, horn, CompareSettings(budget=5)).pairs
    assert not [r for r in same.all_reasons() if r.what == "material"]
