"""Regression-test helpers for CAD written in Python: exact properties asserted within our
error estimates, a before/after comparison, and a pytest snapshot fixture (``propgeo_snapshot``,
registered by the ``pytest11`` entry point; see :mod:`propgeo_occ.testing.plugin`).

A failure prints one table, a row per number (centroid x, y, z; inertia xx ... zz) in full:
expected, got, the difference, it relative to the quantity, what was allowed (the tolerance
plus our error estimates), the rows that moved marked, and what OCCT's default rule
(``part.volume`` in build123d and cadquery) is off by on the same shape, so a reader sees whether
such a test could have caught the change at all. Tolerances are numbers or mappings per
quantity; pytest shows none of the helpers' own frames."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..api.cad import mass_properties
from ..properties import MassProperties
from ..properties.compare import QUANTITIES as _GEOMETRIC

QUANTITIES = _GEOMETRIC + ("mass",)  # mass: density × volume (chosen with quantities=..., or stored with a density)



class PropertiesMismatch(AssertionError):
    """Raised by the helpers; ``rows`` holds one :class:`Row` per number compared."""

    def __init__(self, message: str, rows):
        super().__init__(message)
        self.rows = rows


@dataclass(frozen=True, slots=True)
class Row:
    """One number compared: ``quantity`` (volume, area, centroid, inertia) and ``component``
    (x, y, z; xx ... zz; '' for scalars), the stored and the new value, their difference, it
    over the quantity's scale, what was allowed (atol + rtol × scale + both error estimates) and
    whether it is within (``estimate``: the error estimates' part of it)."""

    quantity: str
    component: str
    expected: float
    got: float
    difference: float
    relative: float
    estimate: float
    allowed: float
    ok: bool

    @property
    def name(self) -> str:
        return f"{self.quantity}.{self.component}" if self.component else self.quantity


COMPONENTS = {"volume": ("",), "area": ("",), "mass": ("",), "centroid": ("x", "y", "z"),
              "inertia": tuple(a + b for a in "xyz" for b in "xyz")}


def _values(p: MassProperties) -> dict[str, np.ndarray]:
    return {"volume": np.array([p.volume]), "area": np.array([p.area]), "mass": np.array([p.mass]), "centroid": np.asarray(p.centroid),
            "inertia": np.asarray(p.inertia).reshape(-1)}


def _errors(p: MassProperties) -> dict[str, np.ndarray]:
    """What the value leaves open, per component: our error estimate plus the file's precision
    band (:class:`~propgeo_occ.properties.mass.FileBand`; round-off for exact CAD-as-code
    shapes, what the tolerances allow for a read file), the same band the verdicts use."""
    e, b = p.error, p.file_precision
    return {"volume": np.array([e.volume + b.volume]), "area": np.array([e.area + b.area]), "mass": np.array([e.mass + b.mass]),
            "centroid": np.asarray(e.centroid) + np.asarray(b.centroid),
            "inertia": (np.asarray(e.inertia) + np.asarray(b.inertia)).reshape(-1)}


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
    return {q: float(np.max(np.abs(ov[q] - rv[q]))) for q in _GEOMETRIC} | {"mass": float(abs(o.volume - ref.volume) * ref.density)}


def _table(rows: list[Row], occt: dict | None) -> str:
    """One clean table, every component in full (17 significant digits: the stored values
    round-trip), the relative difference, what was allowed, and the rows that moved marked."""
    cols = ["quantity", "expected", "got", "difference", "relative", "estimate", "allowed"] + (
        ["OCCT default off by"] if occt else [])
    cells = []
    for r in rows:
        # a component that is zero to within its estimate has no size to be relative to
        about_zero = max(abs(r.expected), abs(r.got)) <= r.estimate
        c = [r.name, f"{r.expected:.17g}", f"{r.got:.17g}", f"{r.difference:.3g}",
             "— (≈ 0)" if about_zero else f"{r.relative:.3g}", f"{r.estimate:.3g}", f"{r.allowed:.3g}"]
        if occt is not None:
            c.append(f"{occt[r.quantity]:.3g}" + (" (would not have seen it)" if not r.ok and occt[r.quantity] >= r.difference
                                                  else ""))
        cells.append(c + (["<- moved"] if not r.ok else [""]))
    width = [max(len(x) for x in col) for col in zip(cols + [""], *cells)]
    line = lambda c: " | ".join(x.ljust(w) if i == 0 else x.rjust(w) for i, (x, w) in enumerate(zip(c, width))).rstrip()  # noqa: E731
    head = line(cols + [""]).rstrip(" |")
    return "\n".join([head, "-" * len(head)] + [line(c) for c in cells])


def _per_quantity(value, name: str, quantities) -> dict[str, float]:
    """A tolerance for each quantity: one number for all, or a mapping (missing ones: 0 for
    atol, the default 1e-9 for rtol)."""
    if isinstance(value, Mapping):
        unknown = set(value) - set(QUANTITIES)
        if unknown:
            raise ValueError(f"{name}: unknown quantities {sorted(unknown)} (known: {', '.join(QUANTITIES)})")
        default = DEFAULT_RTOL if name == "rtol" else 0.0
        return {q: float(value.get(q, default)) for q in quantities}
    return {q: float(value) for q in quantities}


DEFAULT_RTOL = 1e-9


def _selected(quantities) -> tuple[str, ...]:
    qs = tuple(_GEOMETRIC if quantities is None else quantities)
    unknown = [q for q in qs if q not in QUANTITIES]
    if unknown or not qs:
        raise ValueError(f"quantities: {unknown or 'none'} (choose from {', '.join(QUANTITIES)})")
    return qs


def _check(got: MassProperties, expected: dict, rtol, atol, err_b: dict | None = None, quantities=None):
    """Rows for every component of the expected quantities, and the quantities that moved."""
    qs = [q for q in (QUANTITIES if quantities is None else _selected(quantities)) if expected.get(q) is not None]
    rt, at = _per_quantity(rtol, "rtol", qs), _per_quantity(atol, "atol", qs)
    gv, ge = _values(got), _errors(got)
    rows: list[Row] = []
    bad: list[str] = []
    for q in qs:
        exp = np.asarray(expected[q], float).reshape(-1)
        if exp.shape != gv[q].shape:
            raise ValueError(f"{q}: expected {gv[q].size} numbers, got {exp.size}")
        est = ge[q] + (np.asarray(err_b[q], float).reshape(-1) if err_b is not None and q in err_b else 0.0)
        # a centroid is judged against the part's own length (its volume's cube root) as well as
        # where it lies: a centroid at the origin by symmetry has no scale of its own
        size = abs(got.volume) ** (1 / 3) if q == "centroid" and np.isfinite(got.volume) else 0.0
        scale = (np.full(exp.shape, max(np.max(np.abs(exp)), size)) if q in ("centroid", "inertia") else np.abs(exp))
        allowed = at[q] + rt[q] * scale + est
        diff = np.abs(gv[q] - exp)
        with np.errstate(divide="ignore", invalid="ignore"):
            rel = np.where(scale > 0, diff / scale, np.where(diff > 0, np.inf, 0.0))
        for k, comp in enumerate(COMPONENTS[q]):
            rows.append(Row(q, comp, float(exp[k]), float(gv[q][k]), float(diff[k]), float(rel[k]),
                            float(np.broadcast_to(est, exp.shape)[k]), float(allowed[k]), bool(diff[k] <= allowed[k])))
        if not np.all(diff <= allowed):
            bad.append(q)
    return rows, bad


def _tolerances(rtol, atol) -> str:
    f = lambda v: (", ".join(f"{k} {x:g}" for k, x in v.items()) if isinstance(v, Mapping) else f"{v:g}")  # noqa: E731
    return f"rtol {f(rtol)}, atol {f(atol)}"


def assert_mass_properties(shape, *, volume=None, area=None, centroid=None, inertia=None, mass=None, rtol=DEFAULT_RTOL,
                           atol=0.0, density: float = 1.0) -> MassProperties:
    """Assert the exact properties of ``shape`` (a build123d/cadquery/OCP shape or our Solid):
    each given quantity within ``atol + rtol × |expected| + our error estimate`` (centroid and
    inertia: relative to their largest entry). ``rtol`` and ``atol`` are numbers or mappings
    per quantity (``rtol={"volume": 1e-12, "inertia": 1e-8}``). Returns the properties.

    Raises
    ------
    PropertiesMismatch : with a table of expected, got, difference, relative difference, what
        was allowed and how far OCCT's default rule is off on this shape
    """
    __tracebackhide__ = True
    got = mass_properties(shape, density)
    rows, bad = _check(got, {"volume": volume, "area": area, "centroid": centroid, "inertia": inertia, "mass": mass},
                       rtol, atol)
    if bad:
        raise PropertiesMismatch(f"{', '.join(bad)} not as expected ({_tolerances(rtol, atol)}):\n"
                                 + _table(rows, occt_default_errors(shape, got)), rows)
    return got


def assert_same_properties(a, b, *, rtol=DEFAULT_RTOL, atol=0.0, density: float = 1.0, quantities=None) -> None:
    """Assert that two shapes (say before and after a refactor of a CAD script) have the same
    volume, area, centroid and inertia (or the ``quantities`` chosen), within
    ``atol + rtol × |value|`` plus both estimates; tolerances as in :func:`assert_mass_properties`."""
    __tracebackhide__ = True
    pa, pb = mass_properties(a, density), mass_properties(b, density)
    rows, bad = _check(pb, {q: v for q, v in _values(pa).items()}, rtol, atol, _errors(pa), quantities)
    if bad:
        raise PropertiesMismatch(f"{', '.join(bad)} differ between the two shapes ({_tolerances(rtol, atol)}); "
                                 "expected = the first:\n" + _table(rows, occt_default_errors(b, pb)), rows)


__all__ = ["PropertiesMismatch", "Row", "assert_mass_properties", "assert_same_properties", "occt_default_errors"]
