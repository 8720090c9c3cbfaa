"""pytest plugin (``pytest11`` entry point ``propgeo``): the ``propgeo_snapshot`` fixture.

``propgeo_snapshot.check(part)`` stores the part's exact properties (volume, area, centroid,
inertia, and our error estimate of each; or the ``quantities`` chosen) as JSON beside the test,
in ``__propgeo_snapshots__/<module>/<test>[.<name>].json``, the first time (or with
``--propgeo-update``), and afterwards compares the part with them, within the two error
estimates plus the tolerance given (``rtol``/``atol``: numbers, or mappings per quantity;
default 1e-9 relative). The file is written for review: one named number per line
(``"centroid": {"x": ..., "y": ..., "z": ...}``), with the propgeo and OCCT versions. A failure
is one table (see :mod:`propgeo_occ.testing`) naming what moved, by how much against what was
allowed, and how far OCCT's default rule is off on the same shape (would ``part.volume`` have
seen it?); pytest shows no plugin frames."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from ..io import write_atomic
from ..version import __version__
from . import (COMPONENTS, DEFAULT_RTOL, PropertiesMismatch, _check, _errors, _selected, _table, _tolerances, _values,
               mass_properties, occt_default_errors)

SNAPSHOT_DIR = "__propgeo_snapshots__"
WRITTEN = "propgeo snapshot"  # a test's user property: (WRITTEN, "created PATH" | "updated PATH")
_written: list[str] = []  # in this process (the controller's, under xdist: from the test reports)


def pytest_addoption(parser):
    group = parser.getgroup("propgeo")
    group.addoption("--propgeo-update", action="store_true", default=False,
                    help="propgeo_snapshot: (re)write the stored properties instead of comparing with them")


def _occt_version() -> str:
    from ..occ import occt_version

    return occt_version()


class Snapshot:
    """The fixture's object: :meth:`check` a part against its stored properties."""

    def __init__(self, request):
        self.request = request
        self.update = request.config.getoption("--propgeo-update")
        node = request.node
        self.folder = Path(str(node.path)).parent / SNAPSHOT_DIR / Path(str(node.path)).stem
        self.base = re.sub(r"[^\w.\-]+", "_", node.name)
        self.checked = 0

    def path(self, name: str | None) -> Path:
        return self.folder / (f"{self.base}.{name}.json" if name else
                              f"{self.base}.json" if self.checked == 0 else f"{self.base}.{self.checked}.json")

    def check(self, part, name: str | None = None, *, quantities=None, rtol=DEFAULT_RTOL, atol=0.0,
              density: float = 1.0):
        """Store or compare ``part``'s exact properties (``quantities``: a subset of volume,
        area, centroid, inertia; ``rtol``/``atol``: numbers or mappings per quantity); returns
        them."""
        __tracebackhide__ = True
        qs = _selected(quantities) if quantities is not None or density == 1.0 else _selected(None) + ("mass",)
        path = self.path(name)
        self.checked += 1
        got = mass_properties(part, density)
        values, estimates = _values(got), _errors(got)
        record = {"propgeo": __version__, "occt": _occt_version(), "density": density,
                  "values": {q: _named(q, values[q]) for q in qs}, "estimates": {q: _named(q, estimates[q]) for q in qs}}
        if self.update or not path.exists():
            what = "updated" if path.exists() else "created"
            path.parent.mkdir(parents=True, exist_ok=True)
            write_atomic(path, json.dumps(record, indent=2, allow_nan=False) + "\n")
            self.request.node.user_properties.append((WRITTEN, f"{what}: {path}"))
            return got
        stored = json.loads(path.read_text())
        expected = {q: _unnamed(q, v) for q, v in stored["values"].items() if q in qs}
        missing = [q for q in qs if q not in expected]
        if missing:
            raise PropertiesMismatch(f"the snapshot {path} holds no {', '.join(missing)}; rerun with --propgeo-update "
                                     "to store them", [])
        errs = {q: _unnamed(q, v) for q, v in stored.get("estimates", {}).items()} or None
        rows, bad = _check(got, expected, rtol, atol, errs, qs)
        if bad:
            raise PropertiesMismatch(
                f"{', '.join(bad)} moved against the snapshot {path} (stored by propgeo {stored.get('propgeo')}, "
                f"OCCT {stored.get('occt')}; {_tolerances(rtol, atol)} plus both error estimates; rerun with "
                f"--propgeo-update to accept):\n" + _table(rows, occt_default_errors(part, got)), rows)
        return got


def _named(q: str, v: np.ndarray):
    """A quantity as the snapshot file holds it: a number, or its components by name."""
    names = COMPONENTS[q]
    return float(v[0]) if names == ("",) else {n: float(x) for n, x in zip(names, v)}


def _unnamed(q: str, v) -> np.ndarray:
    """Back from the file (named components, or the plain lists earlier versions wrote)."""
    if isinstance(v, dict):
        return np.array([v[n] for n in COMPONENTS[q]], float)
    return np.asarray(v, float).reshape(-1)


def pytest_runtest_logreport(report):
    """Snapshots written by a test (its report carries them, from an xdist worker too)."""
    if report.when == "call":
        _written.extend(v for k, v in report.user_properties if k == WRITTEN)


def pytest_terminal_summary(terminalreporter):
    """Every snapshot this run wrote, one line each: a new snapshot is never made in silence."""
    for item in _written:
        terminalreporter.write_line(f"propgeo: snapshot {item}")
    _written.clear()


@pytest.fixture
def propgeo_snapshot(request) -> Snapshot:
    """Exact-property snapshots of CAD parts (see the module docstring)."""
    return Snapshot(request)
