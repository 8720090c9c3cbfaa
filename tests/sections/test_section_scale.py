"""Plane figures far from unit size: their properties are the unit figure's scaled exactly by
each quantity's dimension (lengths 1, area 2, moduli 3, second moments 4, angles 0), estimates
and extreme fibres included; beyond float64 they are refused by name."""

import re

import numpy as np
import pytest

from propgeo_occ import SectionError, section_properties
from propgeo_occ.nurbs import NurbsCurve
from propgeo_occ.sections.figure import FigureLoop, PlaneFigure
from propgeo_occ.sections.properties import _DIMENSION, SectionProperties
from propgeo_occ.sections.shapes import channel_section


def _scaled(figure: PlaneFigure, k: int) -> PlaneFigure:
    return PlaneFigure(tuple(FigureLoop(tuple(NurbsCurve(c.degree, c.knots, np.ldexp(c.ctrl, k), c.weights) for c in loop.curves),
                                        loop.labels, loop.depth) for loop in figure.loops), figure.units, figure.source, figure.frame)


@pytest.fixture(scope="module")
def channel():
    return PlaneFigure.from_section(channel_section(d=10.0, b=4.0, t_f=1.0, t_w=0.6, r=0.5))


@pytest.mark.parametrize("k", [-100, -40, 40, 100])
def test_far_from_unit_size_every_quantity_scales_by_its_dimension(channel, k):
    one = section_properties(channel, warping=False)
    big = section_properties(_scaled(channel, k), warping=False)
    for name in SectionProperties.VALUE_NAMES:
        d = _DIMENSION.get(name, 1)
        assert getattr(big, name) == np.ldexp(getattr(one, name), d * k), name
        assert big.errors[name] == np.ldexp(one.errors[name], d * k), name
    for name, ((x0, y0), (xs, ys)) in one.extreme_fibres.items():
        (bx0, by0), (bxs, bys) = big.extreme_fibres[name]
        assert (bx0, by0) == (np.ldexp(x0, k), np.ldexp(y0, k))
        assert bxs == tuple(np.ldexp(x, k) for x in xs) and bys == tuple(np.ldexp(y, k) for y in ys)


@pytest.mark.parametrize("k, pattern", [(300, r"^the figure is too large for float64: its (\w+) overflows \(area .*\); scale the input$"),
                                        (-300, r"^the figure is too small for float64: its (\w+) \(.*\) underflows; scale the input$")])
def test_beyond_float64_a_figure_is_refused_naming_the_quantity(channel, k, pattern):
    with pytest.raises(SectionError) as info:
        section_properties(_scaled(channel, k), warping=False)
    m = re.match(pattern, str(info.value))
    assert m, str(info.value)
    assert m.group(1) in SectionProperties.VALUE_NAMES


def test_as_dict_carries_every_value_its_estimates_and_the_extreme_fibres(channel):
    p = section_properties(channel, warping=False)
    d = p.as_dict()
    assert all(d[k] == getattr(p, k) for k in SectionProperties.VALUE_NAMES)
    assert d["errors"] == dict(p.errors) and d["units"] == p.units and d["note"] == p.note
    assert d["principal_axes_defined"] is p.principal_axes_defined
    assert d["max_relative_error"] == p.max_relative_error
    for k, ((lo, hi), (at_lo, at_hi)) in p.extreme_fibres.items():
        assert d["extreme_fibres"][k] == {"min": lo, "max": hi, "at_min": list(at_lo), "at_max": list(at_hi)}
    assert "j" not in d and "nu" not in d
    t = section_properties(channel, warping=True, nu=0.25)
    dt = t.as_dict()
    assert dt["j"] == t.j and dt["gamma"] == t.gamma and dt["x_se"] == t.x_se and dt["nu"] == 0.25
    assert dt["warping_unknowns"] == t.torsion.unknowns and dt["errors"]["j"] == t.torsion.errors["j"]
    assert dt["errors"]["area"] == t.errors["area"]


def test_relative_errors_are_over_each_quantitys_natural_scale(channel):
    p = section_properties(channel, warping=False)
    r = p.relative_errors()
    size = p.area ** 0.5
    assert "phi" not in r and set(r) == set(SectionProperties.VALUE_NAMES) - {"phi"}
    assert r["area"] == p.errors["area"] / p.area
    assert r["ixx_c"] == p.errors["ixx_c"] / abs(p.ixx_c)
    # quantities that may vanish by symmetry: over the section's size (positions), A·√A (first
    # moments) or the polar moment (products)
    assert r["cy"] == p.errors["cy"] / max(abs(p.cy), size)
    assert r["qx"] == p.errors["qx"] / max(abs(p.qx), p.area * size)
    assert r["ixy_c"] == p.errors["ixy_c"] / max(abs(p.ixy_c), p.ip_c)
    assert p.max_relative_error == max(r.values()) and p.max_relative_error < 1e-12
