"""The built-in suite's plane sections: torsion and shear by boundary elements against closed
forms, validated like the solids (value within the tolerance, estimate covering the error)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..analysis.reports import Verdict
from ..errors import PropgeoError
from ..sections import Section
from ..sections.properties import section_properties
from ..sections.figure import PlaneFigure
from ..sections.shapes import annulus, channel_section, circle, ellipse, i_section

TORSION_TOLERANCE = 1e-10  # relative (positions: to the section's size)


def saint_venant_rectangle(b: float, t: float) -> float:
    """J of a b × t rectangle (b ≥ t) by Saint-Venant's series; the tail of Σ 1/n⁵ in closed
    form (ζ(5)), so the series is exact to round-off."""
    from scipy.special import zeta

    n = np.arange(1, 4001, 2.0)
    s = math.fsum((np.tanh(n * math.pi * b / (2 * t)) - 1) / n ** 5) + (31 / 32) * float(zeta(5))
    return b * t ** 3 * (1 / 3 - 64 / math.pi ** 5 * (t / b) * s)


def _rectangle(b: float, t: float) -> Section:
    return Section.from_table([[0, 0], [b, 0], [b, t], [0, t]], [[1, 2, 0], [2, 3, 0], [3, 4, 0], [4, 1, 0]])


@dataclass(frozen=True, slots=True)
class SectionCase:
    name: str
    description: str
    section: Callable[[], Section | PlaneFigure]
    exact: Callable[[], dict[str, float]]  # quantity -> closed form
    size: float


def section_cases() -> list[SectionCase]:
    cases = [
        SectionCase("circle", "circle R = 2 at (1, -3): J = πR⁴/2, no warping, shear centre at the centroid",
                    lambda: circle(2.0, (1.0, -3.0)),
                    lambda: {"j": math.pi * 8, "gamma": 0.0, "x_se": 1.0, "y_se": -3.0, "a_sx": 6 / 7 * math.pi * 4}, 4.0),
        SectionCase("annulus", "annulus 3 / 2.5: J = π(R⁴ − r⁴)/2, shear centre at the centroid",
                    lambda: annulus(3.0, 2.5),
                    lambda: {"j": math.pi * (81 - 2.5 ** 4) / 2, "gamma": 0.0, "x_se": 0.0, "y_se": 0.0}, 6.0),
    ]
    k = (9.0 - 1.0) / (9.0 + 1.0)
    cases.append(SectionCase(
        "ellipse", "ellipse 3 × 1 at (2, 1): J = πa³b³/(a² + b²), ω = −kxy so Γ = k²πa³b³/24, k = (a² − b²)/(a² + b²)",
        lambda: ellipse(3.0, 1.0, (2.0, 1.0)),
        lambda: {"j": math.pi * 27 / 10, "gamma": k * k * math.pi * 27 / 24, "x_se": 2.0, "y_se": 1.0}, 6.0))
    for ratio in (1, 2, 5, 10):
        cases.append(SectionCase(
            f"rectangle_{ratio}", f"{ratio} × 1 rectangle: Saint-Venant's series, 5/6 shear area (ν = 0)",
            lambda r=ratio: _rectangle(float(r), 1.0),
            lambda r=ratio: {"j": saint_venant_rectangle(float(r), 1.0), "x_se": r / 2, "y_se": 0.5,
                             "a_sx": 5 / 6 * r, "a_sy": 5 / 6 * r}, float(ratio)))
    cases += [
        SectionCase("ipe200_shear_centre", "IPE 200 with root fillets: two axes of symmetry, shear centre at the centroid",
                    lambda: i_section(200, 100, 8.5, 5.6, 12), lambda: {"x_se": 50.0, "y_se": 100.0, "x_st": 50.0, "y_st": 100.0},
                    200.0),
        SectionCase("channel_shear_centre", "channel 250 × 90 with root fillets: on its axis of symmetry",
                    lambda: channel_section(250, 90, 15, 8, 12), lambda: {"y_se": 125.0, "y_st": 125.0}, 250.0),
    ]
    return cases


def run_section_case(case: SectionCase, tolerance: float = TORSION_TOLERANCE) -> dict:
    entry: dict = {"name": case.name, "description": case.description, "kind": "section"}
    try:
        sp = section_properties(case.section())
    except PropgeoError as exc:
        entry.update(error=str(exc), verdict=str(Verdict.DIFFERS))
        return entry
    rows = {}
    ok = sp.torsion is not None
    for q, exact in case.exact().items():
        value, est = float(getattr(sp, q)), float(sp.torsion.errors[q]) if sp.torsion else math.inf
        scale = case.size if q[0] in "xy" else max(abs(exact), sp.ip_c * case.size ** 2 if q == "gamma" else 0.0)
        err = abs(value - exact) / scale
        holds = abs(value - exact) <= est + 4 * np.finfo(float).eps * scale
        rows[q] = {"exact": exact, "value": value, "estimate": est, "relative_error": err, "estimate_holds": bool(holds)}
        ok = ok and err <= tolerance and holds
    entry.update(quantities=rows, unknowns=sp.torsion.unknowns if sp.torsion else 0, tolerance=tolerance,
                 verdict=str(Verdict.PASS if ok else Verdict.DIFFERS))
    return entry


def run_section_suite(tolerance: float = TORSION_TOLERANCE) -> list[dict]:
    return [run_section_case(c, tolerance) for c in section_cases()]
