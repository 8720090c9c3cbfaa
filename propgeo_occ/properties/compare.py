"""The one definition of how two sets of mass properties differ, per quantity: used by props,
validate, compare, the suite and the snapshot plugin alike (so a tolerance of 1e-6 means the
same everywhere).

* volume and area: relative to the reference's own value;
* centroid: the largest component difference per ``size`` (a length of the solid: its box
  diagonal);
* inertia: the largest entry difference per the reference's largest entry.
"""

from __future__ import annotations

import math

import numpy as np

QUANTITIES = ("volume", "area", "centroid", "inertia")


def relative(a: float, b: float) -> float:
    """|a − b| / |b| for a scalar against its reference b (inf when b is 0 and a is not)."""
    a, b = float(a), float(b)
    if b == 0:
        return 0.0 if a == 0 else math.inf
    return abs(a - b) / abs(b)


def relative_differences(a, b, size: float) -> dict:
    """Relative differences of ``a`` from the reference ``b`` (anything with volume, area,
    centroid and inertia), as the module docstring defines them."""
    i_scale = float(np.abs(b.inertia).max())
    return {
        "volume": relative(a.volume, b.volume),
        "area": relative(a.area, b.area),
        "centroid": float(np.abs(np.asarray(a.centroid) - b.centroid).max()) / size,
        "inertia": float(np.abs(np.asarray(a.inertia) - b.inertia).max()) / i_scale if i_scale else math.inf,
    }
