"""Knot vectors: validation, span finding and breakpoints (The NURBS Book, A2.1)."""

from __future__ import annotations

import numpy as np

from ..errors import NurbsError


def validate_knots(knots: np.ndarray, degree: int, n_ctrl: int) -> np.ndarray:
    """Check a clamped or unclamped knot vector and return it as a contiguous float64 array.

    Parameters
    ----------
    knots : (n_ctrl + degree + 1,) float
        Non-decreasing knots; interior multiplicity at most ``degree``, end multiplicity at
        most ``degree + 1``.
    degree : int
        Polynomial degree ``p >= 1``.
    n_ctrl : int
        Number of control points.
    """
    knots = np.ascontiguousarray(knots, dtype=np.float64)
    if degree < 1:
        raise NurbsError(f"degree must be >= 1, got {degree}")
    if knots.ndim != 1:
        raise NurbsError(f"knot vector must be 1-D, got shape {knots.shape}")
    if knots.size != n_ctrl + degree + 1:
        raise NurbsError(
            f"knot vector has {knots.size} knots; degree {degree} with {n_ctrl} control points "
            f"needs {n_ctrl + degree + 1}"
        )
    if n_ctrl < degree + 1:
        raise NurbsError(f"degree {degree} needs at least {degree + 1} control points, got {n_ctrl}")
    if not np.all(np.isfinite(knots)):
        raise NurbsError("knot vector contains NaN or inf")
    if np.any(np.diff(knots) < 0):
        i = int(np.argmax(np.diff(knots) < 0))
        raise NurbsError(f"knot vector decreases at index {i}: {knots[i]} > {knots[i + 1]}")
    if not knots[degree] < knots[n_ctrl]:
        raise NurbsError("knot vector has an empty parameter range")
    inner = knots[degree + 1 : n_ctrl]
    if inner.size:
        _, counts = np.unique(inner, return_counts=True)
        if counts.max() > degree:
            raise NurbsError(
                f"interior knot multiplicity {counts.max()} exceeds degree {degree} "
                "(the curve would be discontinuous)"
            )
    return knots


def find_spans(knots: np.ndarray, degree: int, u: np.ndarray) -> np.ndarray:
    """Knot-span index of every parameter value (A2.1, batched).

    Returns ``i`` with ``knots[i] <= u < knots[i+1]``, clipped to ``[degree, n_ctrl - 1]`` so that
    the right end of the range falls in the last non-empty span.

    Parameters
    ----------
    u : (...) float
    Returns
    -------
    (...) int
    """
    n_ctrl = knots.size - degree - 1
    spans = np.searchsorted(knots, u, side="right") - 1
    # Right end u == knots[n_ctrl]: the last non-empty span.
    last = n_ctrl - 1
    while knots[last] == knots[last + 1]:  # at most p iterations, over knots
        last -= 1
    return np.clip(spans, degree, last)


def breakpoints(knots: np.ndarray, degree: int) -> np.ndarray:
    """Distinct knot values inside the parameter range, ends included: (n_spans + 1,) float."""
    n_ctrl = knots.size - degree - 1
    return np.unique(knots[degree : n_ctrl + 1])


def span_starts(knots: np.ndarray, degree: int) -> np.ndarray:
    """Span index (as returned by :func:`find_spans`) of each non-empty span: (n_spans,) int."""
    bp = breakpoints(knots, degree)
    return find_spans(knots, degree, bp[:-1])
