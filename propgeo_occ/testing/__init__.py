"""Regression-test helpers for CAD written in Python: exact properties asserted within our
error estimates, a before/after comparison, and a pytest snapshot fixture (``propgeo_snapshot``,
registered by the ``pytest11`` entry point; see :mod:`propgeo_occ.testing.plugin`).

A failure prints a table: the quantity, expected, got, difference, our error estimate, and
what OCCT's default rule (``part.volume`` in build123d and cadquery) is off by on the same
shape, so a reader sees whether such a test could have caught the change at all."""

from __future__ import annotations

import numpy as np

from ..analysis.inputs import mass_properties
from ..properties import MassProperties
from ..properties.compare import QUANTITIES



class PropertiesMismatch(AssertionError):
    """Raised by the helpers; ``rows`` holds (quantity, expected, got, difference, estimate)."""

    def __init__(self, message: str, rows):
        super().__init__(message)
        self.rows = rows


def _values(p: MassProperties) -> dict[str, np.ndarray]:
    return {"volume": np.array([p.volume]), "area": np.array([p.area]), "centroid": np.asarray(p.centroid),
            "inertia": np.asarray(p.inertia).reshape(-1)}


def _errors(p: MassProperties) -> dict[str, np.ndarray]:
    e = p.error
    return {"volume": np.array([e.volume]), "area": np.array([e.area]), "centroid": np.asarray(e.centroid),
            "inertia": np.asarray(e.inertia).reshape(-1)}


def occt_default_errors(x, ref: MassProperties) -> dict[str, float] | None:
    """How far OCCT's default rule (BRepGProp without eps: what ``part.volume`` gives) is from
    our values on the same shape, per quantity (None when ``x`` is not an OCCT-backed shape)."""
    try:
        from ..occ.gprop import occ_mass_properties
        from ..occ.shapes import occ_shape_of

        shape, _ = occ_shape_of(x)
        o = occ_mass_properties(shape)
    except Exception:  # noqa: BLE001 - our own Solid, or OCCT could not: no comparison to offer
        return None
    ov, rv = _values(o), _values(ref)
    return {q: float(np.max(np.abs(ov[q] - rv[q]))) for q in QUANTITIES}


def _fmt(v: np.ndarray) -> str:
    return ", ".join(f"{x:.12g}" for x in np.ravel(v)) if np.size(v) > 1 else f"{float(np.ravel(v)[0]):.15g}"


def _table(rows, occt: dict | None) -> str:
    head = f"{'quantity':9s} | {'expected':>26s} | {'got':>26s} | {'difference':>10s} | {'estimate':>9s}"
    if occt is not None:
        head += " | OCCT default off by"
    lines = [head, "-" * len(head)]
    for q, exp, got, diff, est, ok in rows:
        line = f"{q:9s} | {_fmt(exp)[:26]:>26s} | {_fmt(got)[:26]:>26s} | {diff:10.3g} | {est:9.2g}"
        if occt is not None:
            line += f" | {occt[q]:.3g}" + (" (would not have seen it)" if not ok and occt[q] >= diff else "")
        lines.append(line + ("" if ok else "   <- moved"))
    return "\n".join(lines)


def _check(got: MassProperties, expected: dict, rtol: float, atol: float, err_b: dict | None = None):
    gv, ge = _values(got), _errors(got)
    rows, bad = [], []
    for q in QUANTITIES:
        if expected.get(q) is None:
            continue
        exp = np.asarray(expected[q], float).reshape(-1)
        if exp.shape != gv[q].shape:
            raise ValueError(f"{q}: expected {gv[q].size} numbers, got {exp.size}")
        est = ge[q] + (err_b[q] if err_b is not None else 0.0)
        scale = np.max(np.abs(exp)) if q in ("centroid", "inertia") else np.abs(exp)
        allowed = atol + rtol * scale + est
        diff = np.abs(gv[q] - exp)
        ok = bool(np.all(diff <= allowed))
        rows.append((q, exp, gv[q], float(diff.max()), float(est.max()), ok))
        if not ok:
            bad.append(q)
    return rows, bad


def assert_mass_properties(shape, *, volume=None, area=None, centroid=None, inertia=None, rtol: float = 1e-9,
                           atol: float = 0.0, density: float = 1.0) -> MassProperties:
    """Assert the exact properties of ``shape`` (a build123d/cadquery/OCP shape or our Solid):
    each given quantity within ``atol + rtol × |expected| + our error estimate`` (centroid and
    inertia: relative to their largest entry). Returns the properties.

    Raises
    ------
    PropertiesMismatch : with a table of expected, got, difference, our estimate and how far
        OCCT's default rule is off on this shape
    """
    got = mass_properties(shape, density)
    rows, bad = _check(got, {"volume": volume, "area": area, "centroid": centroid, "inertia": inertia}, rtol, atol)
    if bad:
        raise PropertiesMismatch(f"{', '.join(bad)} not as expected (rtol {rtol:g}, atol {atol:g}):\n"
                                 + _table(rows, occt_default_errors(shape, got)), rows)
    return got


def assert_same_properties(a, b, *, rtol: float = 1e-9, atol: float = 0.0, density: float = 1.0) -> None:
    """Assert that two shapes (say before and after a refactor of a CAD script) have the same
    volume, area, centroid and inertia, within ``atol + rtol × |value|`` plus both estimates."""
    pa, pb = mass_properties(a, density), mass_properties(b, density)
    rows, bad = _check(pb, {q: v for q, v in _values(pa).items()}, rtol, atol, _errors(pa))
    if bad:
        raise PropertiesMismatch(f"{', '.join(bad)} differ between the two shapes (rtol {rtol:g}, atol {atol:g}); "
                                 "expected = the first:\n" + _table(rows, occt_default_errors(b, pb)), rows)


__all__ = ["PropertiesMismatch", "assert_mass_properties", "assert_same_properties", "occt_default_errors"]
