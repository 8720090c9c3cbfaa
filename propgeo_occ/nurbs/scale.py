"""Exact rescaling for geometry of extreme size: multiplying by a power of two changes only
exponents, so a figure or solid far below 1e-30 or above 1e30 is integrated at unit size and
its results scaled back without a rounding error (volumes of a 1e-160 solid would underflow,
second moments of a 1e70 one overflow)."""

from __future__ import annotations

import math

import numpy as np

SAFE_EXPONENT = 100  # sizes in [2^-100, 2^100] (about 1e±30) are integrated as they are
# a result is kept only if it, and an error of a few ulps of it, are normal float64 numbers
NORMAL_MIN = float(np.finfo(float).tiny / np.finfo(float).eps)


def unit_scale_exponent(points: np.ndarray) -> int:
    """k with 2^k · (the points' extent) about 1, or 0 when the extent is moderate.

    points : (n, d) control points; their extent is the largest of the box size and the
    largest coordinate (a small part far from the origin keeps its digits only at unit size)
    """
    p = np.asarray(points, dtype=float)
    size = float(max(np.ptp(p, axis=0).max(), np.abs(p).max())) if p.size else 0.0
    if not (size > 0 and math.isfinite(size)):
        return 0
    e = math.frexp(size)[1]
    return 0 if -SAFE_EXPONENT <= e <= SAFE_EXPONENT else -e
