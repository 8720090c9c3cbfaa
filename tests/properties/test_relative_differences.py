"""The one definition of a relative difference (properties/compare.py), case by case."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from propgeo_occ.properties.compare import QUANTITIES, relative, relative_differences


@pytest.mark.parametrize("a, b, want", [(1.5, 1.0, 0.5), (0.5, 1.0, 0.5), (-3.0, -2.0, 0.5), (2.0, -2.0, 2.0),
                                        (0.0, 0.0, 0.0), (1e-300, 0.0, math.inf), (-1.0, 0.0, math.inf),
                                        (1.0, 1.0, 0.0), (0.0, 4.0, 1.0)])
def test_relative_is_measured_against_the_reference(a, b, want):
    assert relative(a, b) == want


def _props(volume, area, centroid, inertia):
    return SimpleNamespace(volume=volume, area=area, centroid=np.asarray(centroid, float), inertia=np.asarray(inertia, float))


def test_relative_differences_per_quantity():
    ref = _props(2.0, 10.0, [1.0, 2.0, 3.0], np.diag([4.0, -8.0, 2.0]))
    other = _props(2.5, 9.0, [1.0, 2.5, 2.0], np.diag([4.0, -6.0, 2.0]) + np.eye(3)[::-1] * 0.5)
    d = relative_differences(other, ref, size=4.0)
    assert tuple(d) == QUANTITIES
    assert d["volume"] == 0.25 and d["area"] == 0.1
    assert d["centroid"] == 1.0 / 4.0  # the largest component difference over the size
    assert d["inertia"] == 2.5 / 8.0  # the largest entry difference over the reference's largest |entry|
    assert relative_differences(other, _props(2.0, 10.0, [0, 0, 0], np.zeros((3, 3))), 1.0)["inertia"] == math.inf
