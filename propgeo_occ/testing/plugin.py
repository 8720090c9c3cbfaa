"""pytest plugin (``pytest11`` entry point ``propgeo``): the ``propgeo_snapshot`` fixture.

``propgeo_snapshot.check(part)`` stores the part's exact properties (volume, area, centroid,
inertia, and our error estimate of each) as JSON beside the test, in
``__propgeo_snapshots__/<module>/<test>[.<name>].json``, the first time (or with
``--propgeo-update``), and afterwards compares the part with them, within the two error
estimates plus the tolerance given (``rtol``/``atol``, default 1e-9 relative). The file records
the propgeo and OCCT versions. A failure names the quantity that moved, by how much, and how
far OCCT's default rule is off on the same shape (would ``part.volume`` have seen it?)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from ..io import dumps, write_atomic
from ..version import __version__
from . import PropertiesMismatch, _check, _errors, _table, _values, mass_properties, occt_default_errors

SNAPSHOT_DIR = "__propgeo_snapshots__"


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

    def check(self, part, name: str | None = None, *, rtol: float = 1e-9, atol: float = 0.0, density: float = 1.0):
        """Store or compare ``part``'s exact properties; returns them."""
        path = self.path(name)
        self.checked += 1
        got = mass_properties(part, density)
        record = {"propgeo": __version__, "occt": _occt_version(), "density": density,
                  "values": {q: v.tolist() for q, v in _values(got).items()},
                  "estimates": {q: v.tolist() for q, v in _errors(got).items()}}
        if self.update or not path.exists():
            path.parent.mkdir(parents=True, exist_ok=True)
            write_atomic(path, dumps(record))
            return got
        stored = json.loads(path.read_text())
        expected = {q: np.asarray(v) for q, v in stored["values"].items()}
        errs = {q: np.asarray(v) for q, v in stored.get("estimates", {}).items()} or None
        rows, bad = _check(got, expected, rtol, atol, errs)
        if bad:
            raise PropertiesMismatch(
                f"{', '.join(bad)} moved against the snapshot {path} (stored by propgeo {stored.get('propgeo')}, "
                f"OCCT {stored.get('occt')}; rtol {rtol:g}, atol {atol:g}; rerun with --propgeo-update to accept):\n"
                + _table(rows, occt_default_errors(part, got)), rows)
        return got


@pytest.fixture
def propgeo_snapshot(request) -> Snapshot:
    """Exact-property snapshots of CAD parts (see the module docstring)."""
    return Snapshot(request)
