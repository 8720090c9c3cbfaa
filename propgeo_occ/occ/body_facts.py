"""What OCCT says about one body of a file, gathered in one visit: BRepCheck's validity and the
tolerances (with the box diagonal), the point its volume integrals are taken about, and its own
properties by the default rule and the adaptive mode (or the surface's, for an open body). The
analysis then weighs our numbers against these without coming back to OCCT."""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from ..properties import MassProperties, scaled
from ..properties.mass import moved, placement_between
from ..settings import TOL
from .checks import analytic, occ_surface_properties, shape_checks
from .gprop import occ_mass_properties, occt_apex


@dataclass(frozen=True)
class BodyFacts:
    """OCCT's findings on a body, lengths in the report's unit.

    checks : BRepCheck and tolerance diagnostics
    size : the box diagonal
    apex : OCCT's vertex barycentre (what it integrates a volume about; None when not needed)
    default, adaptive : its mass properties by the default rule and the adaptive mode (volumes
        positive: a reversed solid's are negated), or None when OCCT was not asked
    seconds : (default, adaptive) wall times
    surface : (area, area centroid) of an open body by the adaptive mode, or None
    """

    checks: tuple[str, ...]
    size: float
    apex: np.ndarray | None = None
    default: MassProperties | None = None
    adaptive: MassProperties | None = None
    seconds: tuple[float, float] = (0.0, 0.0)
    surface: tuple[float, tuple[float, ...]] | None = None
    error: str = ""  # what stopped OCCT on this body (then the rest is empty)
    analytic: bool = False  # every face analytic with line and circle p-curves: OCCT's default rule is exact on it


def _negated(p: MassProperties) -> MassProperties:
    return dataclasses.replace(p, volume=-p.volume, mass=-p.mass, inertia=-p.inertia, inertia_origin=-p.inertia_origin,
                               principal_moments=-p.principal_moments[::-1])


def body_facts(shape, *, f: float, eps: float, occt: bool, has_volume: bool, apex: bool,
               adaptive: bool = True) -> BodyFacts:
    """OCCT's findings on ``shape`` in the unit ``f`` (units per mm) converts to. ``occt``: run
    its properties (the default rule, and with ``adaptive`` the adaptive one at ``eps``);
    ``apex``: find its vertex barycentre."""
    checks, size = shape_checks(shape, TOL.tolerance_dominated)
    facts = BodyFacts(tuple(checks), size * f, apex=f * occt_apex(shape) if apex else None)
    if not occt:
        return facts
    facts = dataclasses.replace(facts, analytic=analytic(shape))
    if not has_volume:
        area, c = occ_surface_properties(shape, eps)
        return dataclasses.replace(facts, surface=(area * f * f, tuple(x * f for x in c)))
    t0 = time.perf_counter()
    default = occ_mass_properties(shape)
    t1 = time.perf_counter()
    if default.volume < 0:  # OCCT sums reversed solids as negative
        default = _negated(default)
    if not adaptive:
        return dataclasses.replace(facts, default=scaled(default, f), seconds=(t1 - t0, 0.0))
    ad = occ_mass_properties(shape, eps=eps)
    t2 = time.perf_counter()
    if ad.volume < 0:
        ad = _negated(ad)
    return dataclasses.replace(facts, default=scaled(default, f), adaptive=scaled(ad, f), seconds=(t1 - t0, t2 - t1))


def bodies_facts(bodies, *, f: float, eps: float, engines: tuple[str, ...], adaptive: bool = True) -> list[BodyFacts | None]:
    """OCCT's findings on every body of a file (None: a body with no face read), one visit for
    them all. A body read in part gets its checks only; the vertex barycentre is found when both
    engines run (RIM's open faces are weighed at it)."""
    from ..errors import PropgeoError

    out: list[BodyFacts | None] = []
    seen: dict[str, tuple[BodyFacts, np.ndarray | None]] = {}  # by shape definition: one OCCT visit per part
    for body in bodies:
        if not body.faces:
            out.append(None)
            continue
        complete = not body.diagnostics
        first = seen.get(body.definition) if body.definition else None
        if first is not None:
            out.append(_moved(first[0], placement_between(first[1], body.placement), f))
            continue
        try:
            facts = body_facts(body.shape, f=f, eps=eps, occt="occt" in engines and complete,
                               has_volume=body.has_volume, apex=complete and body.has_volume and set(engines) == {"rim", "occt"},
                               adaptive=adaptive or "rim" not in engines)
        except PropgeoError as exc:
            facts = BodyFacts((), 0.0, error=str(exc))
        out.append(facts)
        if body.definition and not facts.error:
            seen[body.definition] = (facts, body.placement)
    return out


def _moved(facts: BodyFacts, m: np.ndarray, f: float) -> BodyFacts:
    """A repeated instance's findings: its part's, moved by the rigid motion ``m`` (mm; ``f``
    converts to the report's unit). BRepCheck's verdict and the sizes do not move; OCCT's own
    properties move as the body does (it did not run again: seconds 0)."""
    R, t = m[:3, :3], f * m[:3, 3]
    return dataclasses.replace(
        facts, apex=None if facts.apex is None else R @ facts.apex + t,
        default=None if facts.default is None else moved(facts.default, R, t),
        adaptive=None if facts.adaptive is None else moved(facts.adaptive, R, t), seconds=(0.0, 0.0),
        surface=None if facts.surface is None else (facts.surface[0], tuple(R @ np.asarray(facts.surface[1]) + t)))
