"""Results as plain data (``to_dict``): every field, arrays as lists, what JSON output and the
batch store are made from."""

import json
from dataclasses import fields

import numpy as np

from propgeo_occ import extrude, mass_properties, surface_properties
from propgeo_occ.properties import MassErrors, MassProperties
from propgeo_occ.sections.shapes import circle


def test_mass_properties_to_dict_has_every_field_as_plain_data():
    p = mass_properties(extrude(circle(1.5, (0.5, -1.0)), 2.0), density=7.8)
    d = p.to_dict()
    assert set(d) == {f.name for f in fields(MassProperties)}
    json.dumps(d, allow_nan=False)  # plain data: lists and floats, no numpy
    for f in fields(MassProperties):
        v = getattr(p, f.name)
        if f.name in ("error", "file_precision"):
            assert d[f.name] == v.to_dict()
        elif isinstance(v, np.ndarray):
            assert d[f.name] == v.tolist()
        elif f.name == "notes":
            assert d["notes"] == list(v)
        else:
            assert d[f.name] == v and type(d[f.name]) is type(v), f.name
    e = p.error.to_dict()
    assert set(e) == {f.name for f in fields(MassErrors)}
    assert e["centroid"] == p.error.centroid.tolist() and e["inertia"] == p.error.inertia.tolist()
    assert e["volume"] == p.error.volume and isinstance(e["volume"], float)


def test_surface_properties_to_dict():
    s = surface_properties(extrude(circle(1.5, (0.5, -1.0)), 2.0))
    d = s.to_dict()
    json.dumps(d, allow_nan=False)
    assert d["area"] == s.area and d["centroid"] == s.centroid.tolist()
    assert d["error"] == {"area": s.area_error, "centroid": s.centroid_error.tolist()}
