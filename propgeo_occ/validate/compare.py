"""Comparison of computed properties with a reference: relative differences per quantity."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..properties import MassProperties
from .closed_form import ClosedForm

QUANTITIES = ("volume", "area", "centroid", "inertia")


@dataclass(frozen=True, slots=True)
class Comparison:
    """Relative differences of ``volume``, ``area``, ``centroid`` (against the solid's size) and
    ``inertia`` (against the tensor's largest entry), and the matching relative error estimates."""

    diff: dict
    estimate: dict

    def worst(self) -> float:
        return max(self.diff.values())

    def estimate_holds(self, slack: float = 16 * np.finfo(float).eps) -> bool:
        """True when every estimate bounds its true difference (with rounding slack for the
        reference itself)."""
        return all(self.diff[q] <= self.estimate[q] + slack for q in QUANTITIES)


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


def compare(props: MassProperties, ref: ClosedForm, size: float) -> Comparison:
    """``size``: a length scale of the solid (its bounding-box diagonal)."""
    inorm = float(np.abs(ref.inertia).max())
    diff = relative_differences(props, ref, size)
    e = props.error
    estimate = {
        "volume": e.volume / abs(ref.volume),
        "area": e.area / abs(ref.area),
        "centroid": float(e.centroid.max()) / size,
        "inertia": float(e.inertia.max()) / inorm,
    }
    return Comparison(diff, estimate)
