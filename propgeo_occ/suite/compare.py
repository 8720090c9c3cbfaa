"""Comparison of computed properties with a closed form: relative differences and whether the
estimates hold."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..properties import MassProperties
from ..properties.compare import QUANTITIES, relative_differences
from .closed_form import ClosedForm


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
