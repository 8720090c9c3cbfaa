"""Exact constructors: straight lines and circular arcs as NURBS curves (The NURBS Book §7.5,
rational quadratic arcs split into equal spans of at most 90°)."""

from __future__ import annotations

import math

import numpy as np

from ..errors import NurbsError
from .curve import NurbsCurve

MAX_SPAN_DEG = 90.0
MAX_TURNS = 64  # a multi-turn arc beyond this many turns is a corrupt parameter range


def arc_span_count(sweep: float) -> int:
    """Number of equal spans (each at most 90°) an arc of ``sweep`` radians is split into."""
    return max(1, math.ceil(abs(math.degrees(sweep)) / MAX_SPAN_DEG - 1e-9))


def make_line(start: np.ndarray, end: np.ndarray) -> NurbsCurve:
    """The segment ``start -> end`` as a degree-1 NURBS on [0, 1] (2D or 3D)."""
    ctrl = np.array([start, end], dtype=np.float64)
    return NurbsCurve.trusted(1, np.array([0.0, 0.0, 1.0, 1.0]), ctrl, np.ones(2))  # valid by construction


def make_arc(
    center: np.ndarray,
    radius: float,
    start_angle: float,
    sweep: float,
    *,
    x_axis: np.ndarray | None = None,
    y_axis: np.ndarray | None = None,
    endpoints: tuple[np.ndarray, np.ndarray] | None = None,
    multi_turn: bool = False,
) -> NurbsCurve:
    """A circular arc as an exact rational quadratic NURBS on [0, 1].

    The arc runs from angle ``start_angle`` through the signed ``sweep`` (radians, |sweep| <= 2π;
    positive is counter-clockwise from ``x_axis`` towards ``y_axis``). It is split into
    ``ceil(|sweep| / 90°)`` equal spans, each with middle weight ``cos(Δ/2)``.

    Parameters
    ----------
    center : (2,) or (3,) float
    x_axis, y_axis : orthonormal in-plane axes; default the coordinate axes.
    endpoints : optional exact start and end points. Set them when the arc joins given points
        (a section's vertices), so the loop closes bit for bit instead of through ``cos``/``sin``.
    multi_turn : allow |sweep| > 2π, a curve winding more than once (up to ``MAX_TURNS``): the
        angle parametrisation of an analytic CAD face whose parameter range exceeds one period
        (a cylinder face from -45° to 405°); its trimmed region, not the curve, is what counts.
    """
    center = np.asarray(center, dtype=np.float64)
    dim = center.size
    if not (radius > 0 and math.isfinite(radius)):
        raise NurbsError(f"arc radius must be positive and finite, got {radius}")
    limit = 2 * math.pi * (MAX_TURNS if multi_turn else 1)
    if not (0 < abs(sweep) <= limit * (1 + 1e-9)):
        raise NurbsError(f"arc sweep must be in (0, {math.degrees(limit):g}] degrees, got {math.degrees(sweep)}")
    ex = np.eye(dim)[0] if x_axis is None else np.asarray(x_axis, dtype=np.float64)
    ey = np.eye(dim)[1] if y_axis is None else np.asarray(y_axis, dtype=np.float64)
    n_spans = arc_span_count(sweep)
    delta = sweep / n_spans
    half = 0.5 * delta
    angles = start_angle + half * np.arange(2 * n_spans + 1)  # ends and mid (tangent) points
    scale = np.ones(2 * n_spans + 1)
    scale[1::2] = 1.0 / math.cos(half)
    ctrl = center + (radius * scale)[:, None] * (
        np.cos(angles)[:, None] * ex + np.sin(angles)[:, None] * ey
    )
    if endpoints is not None:
        ctrl[0] = endpoints[0]
        ctrl[-1] = endpoints[1]
    weights = np.ones(2 * n_spans + 1)
    weights[1::2] = math.cos(half)
    inner = np.repeat(np.arange(1, n_spans) / n_spans, 2)
    knots = np.concatenate([[0.0, 0.0, 0.0], inner, [1.0, 1.0, 1.0]])
    return NurbsCurve.trusted(2, knots, ctrl, weights)  # valid by construction: spans of at most 90°, weights cos(Δ/2) > 0


def make_circle(center: np.ndarray, radius: float, **axes) -> NurbsCurve:
    """A full counter-clockwise circle (four 90° spans)."""
    return make_arc(center, radius, 0.0, 2 * math.pi, **axes)
