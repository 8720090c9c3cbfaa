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
