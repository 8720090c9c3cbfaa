"""Exact maps between an angle and the parameter of a rational quadratic arc.

An analytic surface (cylinder, cone, sphere, torus, revolution) is parametrised by angle; its
exact NURBS form is not (no rational polynomial is). A face's trimming curves live in the
angle space, so the face keeps them there and carries this map, which is exact: for a span of
sweep Δ with weights (1, cos Δ/2, 1), the point at angle α from the span's start sits at

    τ = ½ + ½ tan(α/2 − Δ/4) / tan(Δ/4)

(checked against :func:`~propgeo_occ.nurbs.construct.make_arc` in the tests).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from .construct import arc_span_count


@dataclass(frozen=True, slots=True)
class ArcParamMap:
    """Angle θ ∈ [theta0, theta0 + sweep] ↦ parameter s ∈ [0, 1] of the arc NURBS that
    ``make_arc(..., theta0, sweep)`` builds (``n_spans`` equal spans, knots j / n_spans)."""

    theta0: float
    sweep: float

    @property
    def n_spans(self) -> int:
        return arc_span_count(self.sweep)

    def forward(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(n,) angles → parameters s (n,) and ds/dθ (n,)."""
        theta0, delta, n = map_params(self)
        return forward_many(np.asarray(theta, dtype=float), theta0, delta, n)

    def inverse(self, s: np.ndarray) -> np.ndarray:
        """Parameters s → angles θ."""
        n = self.n_spans
        delta = self.sweep / n
        x = np.asarray(s, dtype=float) * n
        j = np.clip(np.floor(x), 0, n - 1)
        tau = x - j
        alpha = 2 * np.arctan((2 * tau - 1) * math.tan(delta / 4)) + delta / 2
        return self.theta0 + j * delta + alpha


def map_params(m: ArcParamMap | None) -> tuple[float, float, int]:
    """``(theta0, span sweep, n_spans)`` of a map, for :func:`forward_many`; (0, 1, 0) for the
    identity."""
    if m is None:
        return 0.0, 1.0, 0
    n = m.n_spans
    return m.theta0, m.sweep / n, n


def forward_many(theta: npt.ArrayLike, theta0: npt.ArrayLike, delta: npt.ArrayLike,
                 n: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """:meth:`ArcParamMap.forward` for many maps at once: ``theta0``, ``delta`` (sweep per span)
    and ``n`` (spans; 0 = identity) broadcast against ``theta``. Returns the NURBS parameters and
    their derivatives."""
    theta, theta0, delta, n = (np.asarray(a) for a in (theta, theta0, delta, n))
    ident = n == 0
    nn = np.where(ident, 1, n)
    delta = np.where(ident, 1.0, delta)  # identity entries: any finite span (their result is θ)
    x = (theta - theta0) / delta
    j = np.clip(np.floor(x), 0, nn - 1)
    alpha = (x - j) * delta
    q = np.tan(delta / 4)
    arg = alpha / 2 - delta / 4
    tau = 0.5 + 0.5 * np.tan(arg) / q
    dtau = 0.25 / (q * np.cos(arg) ** 2)
    return np.where(ident, theta, (j + tau) / nn), np.where(ident, 1.0, dtau / nn)
