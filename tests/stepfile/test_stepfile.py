"""Our own Part 21 reader: units and CAx-IF validation properties (no OCCT involved)."""

import pytest

from propgeo_occ.stepfile import Part21Error, length_unit, read_part21, validation_properties

HEADER = "ISO-10303-21;\nHEADER;\nFILE_DESCRIPTION((''),'2;1');\nENDSEC;\nDATA;\n"
FOOTER = "ENDSEC;\nEND-ISO-10303-21;\n"

PRODUCT = """
#1=PRODUCT('P1','plate','',(#2));
#2=PRODUCT_CONTEXT('',#3,'mechanical');
#3=APPLICATION_CONTEXT('x');
#4=PRODUCT_DEFINITION_FORMATION('','',#1);
#5=PRODUCT_DEFINITION('design','',#4,#6);
#6=PRODUCT_DEFINITION_CONTEXT('part definition',#3,'design');
#7=PRODUCT_DEFINITION_SHAPE('','',#5);
"""


def _file(tmp_path, body, name="t.stp"):
    p = tmp_path / name
    p.write_text(HEADER + PRODUCT + body + FOOTER)
    return read_part21(p)


def _context(unit_ref):
    return f"""#20=( GEOMETRIC_REPRESENTATION_CONTEXT(3) GLOBAL_UNCERTAINTY_ASSIGNED_CONTEXT((#24))
GLOBAL_UNIT_ASSIGNED_CONTEXT(({unit_ref},#22,#23)) REPRESENTATION_CONTEXT('c','3D') );
#22=( NAMED_UNIT(*) PLANE_ANGLE_UNIT() SI_UNIT($,.RADIAN.) );
#23=( NAMED_UNIT(*) SI_UNIT($,.STERADIAN.) SOLID_ANGLE_UNIT() );
#24=UNCERTAINTY_MEASURE_WITH_UNIT(LENGTH_MEASURE(1.E-07),{unit_ref},'d','e');
"""


INCH = """#21=( CONVERSION_BASED_UNIT('INCH',#25) LENGTH_UNIT() NAMED_UNIT(#26) );
#25=LENGTH_MEASURE_WITH_UNIT(LENGTH_MEASURE(25.4),#27);
#26=DIMENSIONAL_EXPONENTS(1.,0.,0.,0.,0.,0.,0.);
#27=( LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT(.MILLI.,.METRE.) );
"""


def _props(volume_unit, area_unit, extra_units=""):
    return f"""#30=PROPERTY_DEFINITION('geometric validation property','volume',#7);
#31=PROPERTY_DEFINITION_REPRESENTATION(#30,#32);
#32=REPRESENTATION('volume',(#33),#20);
#33=MEASURE_REPRESENTATION_ITEM('volume measure',VOLUME_MEASURE(2.5),{volume_unit});
#40=PROPERTY_DEFINITION('geometric_validation_property','surface area',#7);
#41=PROPERTY_DEFINITION_REPRESENTATION(#40,#42);
#42=REPRESENTATION('surface area',(#43),#20);
#43=MEASURE_REPRESENTATION_ITEM('surface area measure',AREA_MEASURE(12.),{area_unit});
#50=PROPERTY_DEFINITION('geometric validation property','centroid',#7);
#51=PROPERTY_DEFINITION_REPRESENTATION(#50,#52);
#52=REPRESENTATION('centroid',(#54,#53,#55),#20);
#53=CARTESIAN_POINT('centre point',(1.,2.,3.));
#54=CARTESIAN_POINT('bounding box corner',(9.,9.,9.));
#55=CARTESIAN_POINT('',(7.,7.,7.));
{extra_units}"""


def _by_kind(p21):
    return {p.kind: p for p in validation_properties(p21)}


def test_inch_file_with_derived_units(tmp_path):
    units = """#60=DERIVED_UNIT((#61));
#61=DERIVED_UNIT_ELEMENT(#21,3.);
#62=DERIVED_UNIT((#63));
#63=DERIVED_UNIT_ELEMENT(#21,2.);
"""
    p21 = _file(tmp_path, _context("#21") + INCH + _props("#60", "#62", units))
    assert length_unit(p21) == ("in", 25.4)
    props = _by_kind(p21)
    assert props["volume"].value == pytest.approx(2.5 * 25.4**3, rel=1e-15)
    assert props["area"].value == pytest.approx(12 * 25.4**2, rel=1e-15)
    # the point named 'centre point', not the last one, in the context's unit
    assert props["centroid"].value == pytest.approx((25.4, 50.8, 76.2), rel=1e-15)
    assert props["volume"].attached_to == "product" and props["volume"].target == "plate"


def test_ap242_area_and_volume_units_in_inch(tmp_path):
    units = """#60=VOLUME_UNIT((#61));
#61=DERIVED_UNIT_ELEMENT(#21,3.E0);
#62=AREA_UNIT((#63));
#63=DERIVED_UNIT_ELEMENT(#21,2.E0);
"""
    p21 = _file(tmp_path, _context("#21") + INCH + _props("#60", "#62", units))
    props = _by_kind(p21)
    assert props["volume"].value == pytest.approx(2.5 * 25.4**3, rel=1e-15)
    assert props["area"].value == pytest.approx(12 * 25.4**2, rel=1e-15)


def test_si_prefixes_and_square_metre(tmp_path):
    cm = "#21=( LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT(.CENTI.,.METRE.) );\n"
    units = """#60=DERIVED_UNIT((#61));
#61=DERIVED_UNIT_ELEMENT(#21,3.);
#62=( AREA_UNIT() NAMED_UNIT(*) SI_UNIT($,.SQUARE_METRE.) );
"""
    p21 = _file(tmp_path, _context("#21") + cm + _props("#60", "#62", units))
    assert length_unit(p21) == ("cm", 10.0)
    props = _by_kind(p21)
    assert props["volume"].value == pytest.approx(2500.0, rel=1e-15)
    assert props["area"].value == pytest.approx(12e6, rel=1e-15)
    assert props["centroid"].value == pytest.approx((10, 20, 30), rel=1e-15)


def test_missing_item_unit_falls_back_to_the_context(tmp_path):
    mm = "#21=( LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT(.MILLI.,.METRE.) );\n"
    p21 = _file(tmp_path, _context("#21") + mm + _props("$", "$"))
    props = _by_kind(p21)
    assert props["volume"].value == pytest.approx(2.5)
    assert "context" in props["volume"].note


def test_property_linked_through_geometric_item_specific_usage(tmp_path):
    mm = "#21=( LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT(.MILLI.,.METRE.) );\n"
    body = _context("#21") + mm + _props("#60", "#62", """#60=DERIVED_UNIT((#61));
#61=DERIVED_UNIT_ELEMENT(#21,3.);
#62=DERIVED_UNIT((#63));
#63=DERIVED_UNIT_ELEMENT(#21,2.);
#70=SHAPE_ASPECT('','solid',#7,.F.);
#71=GEOMETRIC_ITEM_SPECIFIC_USAGE('','',#70,#72,#73);
#72=SHAPE_REPRESENTATION('',(#73),#20);
#73=MANIFOLD_SOLID_BREP('Body1',#74);
#74=CLOSED_SHELL('',(#75));
#75=ADVANCED_FACE('',(),#76,.T.);
#76=PLANE('',$);
""").replace("'volume',#7);", "'volume',#70);")
    p21 = _file(tmp_path, body)
    vol = _by_kind(p21)["volume"]
    assert vol.attached_to == "solid item" and "Body1" in vol.target and vol.target.startswith("plate")


@pytest.mark.parametrize("text,pattern", [
    ("", "empty"),
    ("hello, not STEP at all\n", "not a STEP file"),
    (HEADER + PRODUCT, "truncated"),
    ("ISO-10303-21;\nHEADER;\nENDSEC;\nEND-ISO-10303-21;\n", "no DATA section"),
])
def test_bad_files(tmp_path, text, pattern):
    p = tmp_path / "bad.stp"
    p.write_text(text)
    with pytest.raises(Part21Error, match=pattern):
        read_part21(p)


def test_strings_with_semicolons_and_comments(tmp_path):
    body = "/* a comment; with a semicolon ( */\n#80=PRODUCT('a;b(','it''s)',' ',(#2));\n"
    p21 = _file(tmp_path, body)
    assert p21.get(80)["PRODUCT"][:2] == ("a;b(", "it's)")  # parentheses in strings and comments do not count


@pytest.mark.parametrize("body,pattern", [
    ("#80=PRODUCT('never closed,'',(#2));\n", r"entity #80 opens a string that is never closed"),
    ("#80=PRODUCT('a','b','',(#2)) = 3;\n", r"entity #80 has an '=' outside a string"),
    ("#80=PRODUCT('a','b','',(#));\n", r"entity #80 holds a '#' without an id"),
    ("#80=PRODUCT('a','b','',(#12345678901));\n", r"entity #80 holds a reference to an id beyond 2\^31-1"),
    ("#80=PRODUCT('a','b','',(#2));;\n", r"empty statement"),
    ("#80=PRODUCT('a','b','',(#2))\n", r"entity #80 runs into ENDSEC"),
    ("#80=PRODUCT('a','b','',(#2));\nPRODUCT(#1);\n", r"not an entity instance after entity #80"),
    ("#99999999999=PRODUCT('a','b','',(#2));\n", r"entity #99999999999 has an id beyond 2\^31-1"),
    ("#5=PRODUCT('a','b','',(#2));\n", r"entity #5 is defined twice"),
    ("#80=PRODUCT('a','b','',(#2);\n", r"entity #80 ends with a parameter list still open"),
    ("#80=PRODUCT('a','b','',(#2)));\n", r"entity #80 closes a parameter list it never opened"),
])
def test_malformed_statements_are_refused_naming_the_instance(tmp_path, body, pattern):
    with pytest.raises(Part21Error, match=pattern):
        _file(tmp_path, body)


def test_vectorised_reading_agrees_with_the_tokenizer(tmp_path):
    """Instances, type index and references, read from the blanked text with numpy, against
    the same found statement by statement: strings with ';', '#', '=' and quotes, comments
    between and inside statements, complex instances, odd white space."""
    import re

    import numpy as np

    from propgeo_occ.stepfile.part21 import parse_record

    body = ("#80 =\tPRODUCT('a;#81=b','it''s #2 = x',' ',(#2,#3));\n"
            "/* between; #82=NOT(#1) */ #81= ( NAMED_UNIT(*) SI_UNIT($,.METRE.) /* inside (#3) */ LENGTH_UNIT() );\n"
            "  #82 = PRODUCT_CONTEXT('',#3,'=');\n")
    p21 = _file(tmp_path, body)
    assert p21.get(80)["PRODUCT"][:2] == ("a;#81=b", "it's #2 = x")
    assert set(p21.get(81)) == {"NAMED_UNIT", "SI_UNIT", "LENGTH_UNIT"}
    assert p21.of_type("PRODUCT") == [1, 80] and p21.of_type("LENGTH_UNIT") == [81]
    src, dst = p21.references()
    found = sorted(zip(src.tolist(), dst.tolist()))
    expected = []
    for ident, text in p21.raw.items():  # references of each instance's parsed parameters
        def walk(v):
            if isinstance(v, tuple):
                for x in v:
                    yield from walk(x)
            elif hasattr(v, "args"):
                yield from walk(v.args)
            elif hasattr(v, "id"):
                yield v.id
        for args in parse_record(re.sub(r"/\*.*?\*/", "", text, flags=re.S)).values():
            expected += [(ident, r) for r in walk(args)]
    assert found == sorted(expected) and (80, 2) in found and (82, 3) in found and (81, 3) not in found
    assert np.all(np.isin(dst, list(p21.raw)))


def test_the_writer_encodes_strings_and_reals_so_the_reader_gets_them_back():
    from hypothesis import given, settings
    from hypothesis import strategies as st

    from propgeo_occ.stepfile.part21 import parse_record
    from propgeo_occ.stepfile.writer import real, string

    @settings(max_examples=200, deadline=None)
    @given(st.text(), st.floats(allow_nan=False, allow_infinity=False))
    def round_trip(s, x):
        rec = parse_record(f"PRODUCT({string(s)},{real(x)})")["PRODUCT"]
        assert rec == (s, x) and string(s).isascii()

    round_trip()


def test_a_data_edit_drops_and_appends_outside_strings_and_comments(tmp_path):
    from propgeo_occ.stepfile.writer import DataEdit

    body = "#80=PRODUCT('x;#81=Y();ENDSEC;','b','',(#2));\n/* #82=Z(); ENDSEC; */\n#81=PRODUCT_CONTEXT('',#3,'m');\n"
    path = tmp_path / "e.stp"
    path.write_text(HEADER + PRODUCT + body + FOOTER)
    p21 = read_part21(path)
    edit = DataEdit(p21, 2)
    edit.drop.add(81)
    new = edit.add("PRODUCT_CONTEXT('',#3,'n')")
    assert new == 82  # above the largest id
    text, removed = edit.applied(path.read_text(), "added", path)
    assert removed == 1 and "#81=" not in text.split("/*")[0].split("'x;#81")[1]
    assert text.index("#82=PRODUCT_CONTEXT") > text.index("/* #82=Z(); ENDSEC; */") and "'x;#81=Y();ENDSEC;'" in text
    out = tmp_path / "out.stp"
    out.write_text(text)
    back = read_part21(out)
    assert 81 not in back.raw and back.get(82)["PRODUCT_CONTEXT"][2] == "n" and back.get(80)["PRODUCT"][0] == "x;#81=Y();ENDSEC;"


def test_the_cycle_check_peels_without_scipy_and_hands_deep_graphs_on():
    import numpy as np

    from propgeo_occ.stepfile.part21 import PEEL_ROUNDS, _acyclic

    assert _acyclic(3, np.array([0, 1]), np.array([1, 2]))
    assert not _acyclic(3, np.array([0, 1, 2]), np.array([1, 2, 0]))  # a cycle
    deep = PEEL_ROUNDS + 10
    assert not _acyclic(deep, np.arange(deep - 1), np.arange(1, deep))  # undecided: the components decide


def test_a_reference_chain_deeper_than_the_peeling_is_still_read(tmp_path):
    from propgeo_occ.stepfile.part21 import check_references

    chain = "".join(f"#{100 + k}=PRODUCT_RELATED_PRODUCT_CATEGORY('c','',(#{101 + k}));\n" for k in range(200))
    p21 = _file(tmp_path, chain + "#300=PRODUCT_CATEGORY('end','');\n")
    check_references(p21)  # acyclic, 200 deep: no refusal
    looped = _file(tmp_path, chain + "#300=PRODUCT_RELATED_PRODUCT_CATEGORY('c','',(#100));\n", name="loop.stp")
    with pytest.raises(Part21Error, match="cycle"):
        check_references(looped)
