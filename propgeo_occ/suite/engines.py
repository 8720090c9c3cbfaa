"""The engines the validator compares, run on one case: our RIM on the native NURBS solid, and
OCCT's BRepGProp (default and adaptive) on the build123d twin and on the native solid handed to
OCCT, plus the cadquery twin as a cross-check of the build123d one."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..properties import MassProperties, mass_properties
from .cases import Case
from ..properties.compare import relative_differences

ENGINES = {
    "rim": "RIM (ours) on the native NURBS solid",
    "occt_default": "OCCT BRepGProp default, build123d twin (analytic faces)",
    "occt_adaptive": "OCCT BRepGProp adaptive (eps), build123d twin",
    "occt_nurbs_default": "OCCT BRepGProp default, our NURBS solid in OCCT",
    "occt_nurbs_adaptive": "OCCT BRepGProp adaptive (eps), our NURBS solid in OCCT",
}


@dataclass(frozen=True)
class EngineRun:
    props: MassProperties
    seconds: float


@dataclass(frozen=True)
class CaseRun:
    """Everything computed for one case."""

    solid: object  # our native NURBS solid
    engines: dict
    twin_agreement: dict  # build123d vs cadquery twin, relative differences (OCCT default)
    native_shape: object  # OCCT solid of our NURBS solid
    twin_shape: object  # build123d solid


def _timed(fn, repeat: int = 1):
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return out, best


def run_engines(case: Case, eps: float) -> CaseRun:
    from ..occ.gprop import occ_mass_properties
    from ..occ.to_occ import solid_to_occ
    from ..occ.twin import build123d_solid, cadquery_solid

    solid = case.solid()
    rim, t_rim = _timed(lambda: mass_properties(solid), repeat=3)
    twin = build123d_solid(case.section, case.operation)
    cq_twin = cadquery_solid(case.section, case.operation)
    native = solid_to_occ(solid)
    engines = {"rim": EngineRun(rim, t_rim)}
    for key, shape in (("occt", twin.wrapped), ("occt_nurbs", native)):
        p, t = _timed(lambda: occ_mass_properties(shape), repeat=3)
        engines[f"{key}_default"] = EngineRun(p, t)
        p, t = _timed(lambda: occ_mass_properties(shape, eps=eps))
        engines[f"{key}_adaptive"] = EngineRun(p, t)
    size = solid.size
    twin_agreement = relative_differences(occ_mass_properties(cq_twin.wrapped), engines["occt_default"].props, size)
    return CaseRun(solid, engines, twin_agreement, native, twin)
