"""Relative differences between two sets of mass properties, per quantity."""

from __future__ import annotations

import numpy as np

QUANTITIES = ("volume", "area", "centroid", "inertia")


def relative_differences(a, b, size: float) -> dict:
    """Relative differences of ``a`` from the reference ``b`` (anything with volume, area,
    centroid and inertia): volume and area to themselves, centroid per ``size`` (a length of the
    solid, its box diagonal), inertia per the reference's largest entry."""
    return {
        "volume": abs(a.volume - b.volume) / abs(b.volume),
        "area": abs(a.area - b.area) / abs(b.area),
        "centroid": float(np.abs(np.asarray(a.centroid) - b.centroid).max()) / size,
        "inertia": float(np.abs(np.asarray(a.inertia) - b.inertia).max()) / float(np.abs(b.inertia).max()),
    }
