"""Part 21 as CAD systems write it: complex instances whose parameters sit on whichever partial
entity carries them (CATIA's and NX's PMI datum features put them on the last), and reals of any
length the grammar allows (zoo.dev writes 48-character ones). Each pattern of the NIST PMI test
files is built into a small file: the validation properties attached through it are read and
judged, and the file is never refused."""

import math
import re
from pathlib import Path

import pytest
from hypothesis import given, settings, strategies as st

from propgeo_occ.stepfile import read_part21, validation_properties
from propgeo_occ.stepfile.part21 import Part21Error, attributes, label, parse_record

BOX = Path(__file__).parents[2] / "reference" / "box.step"  # a 3 x 2 x 5 box carrying volume 30, area 62
ASPECT = "#333 = SHAPE_ASPECT('','',#4,.F.);"

# the complex shape aspects of the NIST PMI files (CTC-04 by CATIA, FTC-08 by NX) and of the
# recommended practices: the SHAPE_ASPECT partial, with the parameters, first, inside and last
ASPECTS = {
    "datum feature, parameters last": "( COMPOSITE_SHAPE_ASPECT() DATUM_FEATURE() SHAPE_ASPECT('Simple Datum.9',"
                                      "'unified geometric item',#4,.T.) )",
    "all around": "(ALL_AROUND_SHAPE_ASPECT() CONTINUOUS_SHAPE_ASPECT() SHAPE_ASPECT('all around','',#4,.T.))",
    "centre of symmetry": "(CENTRE_OF_SYMMETRY() DERIVED_SHAPE_ASPECT() SHAPE_ASPECT('centre','',#4,.F.))",
    "parameters first": "(SHAPE_ASPECT('first','',#4,.F.) ZZ_USER_ASPECT())",
    "parameters inside": "(COMPOSITE_GROUP_SHAPE_ASPECT() SHAPE_ASPECT('inside','',#4,.F.) TOLERANCE_ZONE_ASPECT())",
    "lower case, no spaces": "(composite_shape_aspect()datum_feature()shape_aspect('lower','',#4,.T.))",
}


def _box_with(tmp_path: Path, replace: dict[str, str], extra: str = "", name: str = "box.step") -> Path:
    text = BOX.read_text()
    for old, new in replace.items():
        assert old in text, old
        text = text.replace(old, new)
    if extra:
        text = text.replace("ENDSEC;\nEND-ISO-10303-21;", extra + "\nENDSEC;\nEND-ISO-10303-21;")
    path = tmp_path / name
    path.write_text(text)
    return path


def _values(path: Path) -> dict:
    return {p.kind: p for p in validation_properties(read_part21(path))}


@pytest.mark.parametrize("aspect", list(ASPECTS.values()), ids=list(ASPECTS))
def test_properties_on_a_complex_aspect_are_read_and_attached_to_its_product(tmp_path, aspect):
    simple = _values(BOX)
    got = _values(_box_with(tmp_path, {ASPECT: f"#333 = {aspect};"}))
    assert got["volume"].value == 30.0 and got["area"].value == 62.0
    for kind in ("volume", "area", "centroid"):  # attached as the simple aspect's are: to the solid it names
        assert (got[kind].attached_to, got[kind].pd) == (simple[kind].attached_to, simple[kind].pd) == ("solid item", 5)


def test_a_complex_aspect_names_its_face_group(tmp_path):
    """A datum feature naming one face through GEOMETRIC_ITEM_SPECIFIC_USAGE, with an area on it:
    the group is found, named by the SHAPE_ASPECT partial's name, and judged against that face."""
    text = BOX.read_text()
    face = int(re.search(r"^#(\d+) = ADVANCED_FACE\('',\(#\d+\),#\d+,\.[TF]\.\);", text, re.M).group(1))
    shape_rep = int(re.search(r"^#(\d+) = ADVANCED_BREP_SHAPE_REPRESENTATION", text, re.M).group(1))
    extra = (f"#900 = ( COMPOSITE_SHAPE_ASPECT() DATUM_FEATURE() SHAPE_ASPECT('Simple Datum.9','',#4,.T.) );\n"
             f"#901 = GEOMETRIC_ITEM_SPECIFIC_USAGE('','',#900,#{shape_rep},#{face});\n"
             "#902 = PROPERTY_DEFINITION('geometric validation property','surface area',#900);\n"
             "#903 = REPRESENTATION('surface area',(#904),#325);\n"
             "#904 = ( AREA_MEASURE_WITH_UNIT() MEASURE_REPRESENTATION_ITEM() MEASURE_WITH_UNIT(AREA_MEASURE(6.),#339)"
             " REPRESENTATION_ITEM('surface area measure') );\n"
             "#905 = PROPERTY_DEFINITION_REPRESENTATION(#902,#903);")
    path = _box_with(tmp_path, {}, extra)
    (group,) = [p for p in validation_properties(read_part21(path)) if p.attached_to == "face group"]
    assert "'Simple Datum.9'" in group.target and group.kind == "area" and group.value == 6.0


def test_the_pmi_of_a_nist_file_does_not_stop_the_read(tmp_path):
    """Geometric tolerances, draughting models and dimensional locations as complex instances, and
    the validation properties beside them: the file reads and every property is found."""
    extra = ("#910 = ( COMPOSITE_SHAPE_ASPECT() DATUM_FEATURE() SHAPE_ASPECT('A','',#4,.T.) );\n"
             "#911 = DATUM('A','',#4,.F.,'A');\n"
             "#912 = SHAPE_ASPECT_RELATIONSHIP('','',#910,#911);\n"
             "#913 = LENGTH_MEASURE_WITH_UNIT(LENGTH_MEASURE(0.1),#326);\n"
             "#914 = ( GEOMETRIC_TOLERANCE('Position.1','',#913,#910) GEOMETRIC_TOLERANCE_WITH_DATUM_REFERENCE((#911)) "
             "POSITION_TOLERANCE() );\n"
             "#915 = ( CHARACTERIZED_OBJECT('','') CHARACTERIZED_REPRESENTATION() DRAUGHTING_MODEL() "
             "REPRESENTATION('PMI',(#15),#325) );\n"
             "#916 = ( DIMENSIONAL_LOCATION('','') DIMENSIONAL_LOCATION_WITH_PATH(#910) DIRECTED_DIMENSIONAL_LOCATION() "
             "SHAPE_ASPECT_RELATIONSHIP('','',#910,#910) );\n"
             "#917 = PROPERTY_DEFINITION('semantic text','',#910);")
    path = _box_with(tmp_path, {ASPECT: "#333 = " + ASPECTS["datum feature, parameters last"] + ";"}, extra)
    got = _values(path)
    assert got["volume"].value == 30.0 and got["centroid"].value == pytest.approx((4.5, -1.0, 2.5))


def test_attributes_and_labels_of_complex_instances():
    rec = parse_record("( COMPOSITE_SHAPE_ASPECT() DATUM_FEATURE() SHAPE_ASPECT('Simple Datum.9','x',#12,.T.) )")
    assert attributes(rec) == ("Simple Datum.9", "x", attributes(rec)[2], attributes(rec)[3])
    assert label(rec) == "Simple Datum.9"
    item = parse_record("( LENGTH_MEASURE_WITH_UNIT() MEASURE_REPRESENTATION_ITEM() MEASURE_WITH_UNIT("
                        "LENGTH_MEASURE(2.),#5) REPRESENTATION_ITEM('volume measure') )")
    assert label(item) == "volume measure"  # the name's partial, not the first that has parameters
    assert attributes(item, "MEASURE_WITH_UNIT")[0].args == (2.0,)
    assert label(parse_record("CARTESIAN_POINT('centre point',(1.,2.,3.))")) == "centre point"
    assert label(parse_record("( NAMED_UNIT(*) SI_UNIT($,.STERADIAN.) SOLID_ANGLE_UNIT() )")) == ""


TINY = "-0.000000000000000000000000000000000104589167905263"  # as zoo.dev writes 1.05e-34


def test_a_long_real_is_read_with_its_value(tmp_path):
    path = _box_with(tmp_path, {"#352 = CARTESIAN_POINT('centre point',(4.5,-1.,2.5));":
                                f"#352 = CARTESIAN_POINT('centre point',(4.5,{TINY},2.5));"})
    assert _values(path)["centroid"].value == (4.5, float(TINY), 2.5)


@pytest.mark.parametrize("bad", ["1" * 400 + ".", "1.E400", "-9." + "9" * 60 + "E308"])
def test_a_real_beyond_float64_is_refused_by_entity(tmp_path, bad):
    path = _box_with(tmp_path, {"(4.5,-1.,2.5)": f"(4.5,{bad},2.5)"})
    with pytest.raises(Part21Error, match=r"entity #352 holds the number .* not a finite float64 value"):
        read_part21(path)


# the Part 21 real: [sign] digit {digit} "." {digit} ["E" [sign] digit {digit}] (ISO 10303-21, 6.4.3)
_REALS = st.builds(
    lambda sign, lead, frac, exp: f"{sign}{lead}.{frac}{exp}",
    st.sampled_from(["", "-", "+"]),
    st.text("0123456789", min_size=1, max_size=70),
    st.text("0123456789", min_size=0, max_size=70),
    st.one_of(st.just(""), st.builds(lambda e, s, d: f"{e}{s}{d}", st.sampled_from("Ee"), st.sampled_from(["", "-", "+"]),
                                     st.text("0123456789", min_size=1, max_size=4))),
)


@settings(max_examples=150, deadline=None)
@given(real=_REALS)
def test_every_real_of_the_grammar_is_read_or_refused_by_its_value(tmp_path_factory, real):
    value = float(real)
    path = _box_with(tmp_path_factory.mktemp("real"), {"(4.5,-1.,2.5)": f"(4.5,{real},2.5)"})
    if math.isfinite(value):
        assert _values(path)["centroid"].value[1] == value
    else:
        with pytest.raises(Part21Error, match="entity #352 holds the number"):
            read_part21(path)
