"""face_convert._is_natural_rectangle: a trim that is its surface's whole parameter rectangle
(integrated span by span, untrimmed) against trims that only look like one."""

import numpy as np
import pytest

pytest.importorskip("OCP")

from propgeo_occ.nurbs import NurbsCurve  # noqa: E402
from propgeo_occ.occ.face_convert import _is_natural_rectangle  # noqa: E402


def _piece(*pieces, degree=1):
    return tuple(NurbsCurve(degree, [0] * (degree + 1) + [1] * (degree + 1), np.array(p, float), np.ones(len(p)))
                 for p in pieces)


# a seam's piece slightly off the vertical (1.9e-12 in u over 3.21 in v): straight, on the side
SEAM = (_piece([[0.0, -3.05e-15], [1.5707963267948648, -1.67e-15]],
             [[1.5707963267948628, -1.67e-15], [1.5707963267929461, 3.209999999999998]],
             [[1.5707963267949006, 3.2100000000000013], [0.0, 3.210000000000005]],
             [[0.0, 3.209999999999997], [0.0, -3.05e-15]]),)
SEAM_BOUNDS = (0.0, 1.5707963267949006, -3.05e-15, 3.210000000000005)


def test_the_rectangle_itself_and_a_seam_within_round_off():
    assert _is_natural_rectangle((_piece([[0, 0], [2, 0]], [[2, 0], [2, 1]], [[2, 1], [0, 1]], [[0, 1], [0, 0]]),), (0, 2, 0, 1))
    assert _is_natural_rectangle(SEAM, SEAM_BOUNDS)


def test_what_only_looks_like_the_rectangle():
    box = (0, 2, 0, 1)
    sides = _piece([[2, 0], [2, 1]], [[2, 1], [0, 1]], [[0, 1], [0, 0]])
    assert _is_natural_rectangle((_piece([[0, 0], [1, 0], [2, 0]], degree=2) + sides,), box)  # straight, degree 2
    assert not _is_natural_rectangle((_piece([[0, 0], [1, 1e-9], [2, 0]], degree=2) + sides,), box)  # bows in
    inner = _piece([[0, 0], [2, 0]], [[2, 0], [2, 0.5]], [[2, 0.5], [0, 0.5]], [[0, 0.5], [0, 0]])
    assert not _is_natural_rectangle((inner,), box)  # half of it: a side off the rectangle
    assert not _is_natural_rectangle((_piece([[0, 0], [2, 0]], [[2, 0], [0, 0]]),), box)  # on the sides, no area
    two = _piece([[0, 0], [2, 0]], [[2, 0], [2, 1]], [[2, 1], [0, 1]], [[0, 1], [0, 0]])
    assert not _is_natural_rectangle((two, two), box)  # two loops
