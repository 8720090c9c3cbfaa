"""The units a report names: every number a report prints is in a length unit and its powers
(areas, volumes, inertia), or a relative difference, or seconds; mass is the volume times a
density, and without one there is no mass unit to name."""

from __future__ import annotations

# names a person reads (the short form is what the results are keyed on)
UNIT_NAMES = {"mm": "mm", "cm": "cm", "m": "m", "in": "inch", "inch": "inch", "ft": "foot", "um": "µm"}

NO_MASS = "none: no density known (the mass columns are volume × 1)"


def unit_name(unit: str) -> str:
    return UNIT_NAMES.get(unit, unit)


def units_block(unit: str, file_unit: str | None = None, mass: str | None = None) -> dict[str, str]:
    """The ``units`` block of strict JSON output: the unit of every dimension a value can have."""
    out = {"length": unit, "area": f"{unit}^2", "volume": f"{unit}^3",
           "inertia": f"{mass}·{unit}^2" if mass else f"{unit}^5 (volume × length², unit density)",
           "mass": mass or NO_MASS, "relative": "1 (a difference over its scale)", "time": "s"}
    if file_unit is not None:
        out["file_length"] = file_unit
    return out


def units_phrase(unit: str, file_unit: str | None = None) -> str:
    """'lengths in inch (file unit), areas in in², volumes in in³' (the console's one line)."""
    own = " (file unit)" if file_unit == unit else (f" (the file's: {unit_name(file_unit)})" if file_unit else "")
    return f"lengths in {unit_name(unit)}{own}, areas in {unit}², volumes in {unit}³"


def dimension(key: str) -> str | None:
    """The dimension of a report column by its key: 'length', 'area', 'volume', 'relative',
    'time' or None (a count, a name, a verdict)."""
    if "_vs_" in key or key.endswith(("_diff", "relative", "_rel_diff")) or "difference" in key:
        return "relative"
    if key.endswith("seconds"):
        return "time"
    if key.endswith("volume"):
        return "volume"
    if key.endswith("area"):
        return "area"
    if key.endswith(("centroid", "deviation", "hausdorff", "size", "position")):
        return "length"
    return None


GEOMETRIC = ("length", "area", "volume")


def unit_of(key: str, unit: str, pretty: bool = False) -> str | None:
    """The unit of a report column by its key (``mm^3``, or ``mm³`` with ``pretty``; ``s``,
    ``relative``); None for a count, a name or a verdict."""
    d = dimension(key)
    if d in GEOMETRIC:
        return unit + {"length": "", "area": "²" if pretty else "^2", "volume": "³" if pretty else "^3"}[d]
    return {"time": "s", "relative": "relative"}.get(d or "")


def with_unit(key: str, unit: str) -> str:
    """A column header that names its unit: ``rim_volume [mm^3]``; ``unit``: the rows' unit, or
    'unit' when rows differ (the row's own ``unit`` column then says it)."""
    u = unit_of(key, unit)
    return f"{key} [{u}]" if u else key
