"""One closure policy for every caller (the API, ``propgeo props``, batch runs): how far a
solid's faces are from closing, what its source's precision allows, and what the gap can do
to the volume.

A B-rep from a CAD file is closed only to the tolerance of its edges: adjacent faces may leave
slivers up to an edge's tolerance wide along it, so the vector area |∮ n dS| need not vanish,
and the area is undefined by up to Σ tolerance × length (:attr:`Solid.uncertain_area`). Such a
solid still gets every property; the estimate carries what the slivers can be worth:

* area: the uncertain area itself;
* volume and moments: the slivers' contribution to the divergence-theorem sums, at most their
  area times the distance (and its powers) to the RIM origin, which covers both the net vector
  gap (the origin dependence of an open surface's "volume") and slivers whose normals cancel.

Only a surface whose gap makes the volume meaningless (uncertain by more than
``TOL.meaningful_volume``) is refused with :class:`NotClosedError`, which says why.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from ..brep import Solid
from ..errors import NotClosedError
from ..quadrature.solid import SolidSums
from ..settings import TOL


class ClosureKind(enum.Enum):
    CLOSED = "closed"  # to round-off
    WITHIN_PRECISION = "closed to its precision"  # the gap is what its edge tolerances allow
    BEYOND_PRECISION = "open beyond its precision"  # larger, but the volume is still meaningful


@dataclass(frozen=True, slots=True)
class Closure:
    """How a solid closes. ``gap``: |∮ n dS|; ``allowed``: the gap its precision allows (its
    uncertain area, plus round-off); ``precision``: its largest edge tolerance; ``volume_effect``:
    bound on the relative volume error that gap and the uncertain area can cause."""

    kind: ClosureKind
    gap: float
    area: float
    allowed: float
    precision: float
    volume_effect: float

    @property
    def note(self) -> str:
        """The diagnostic for a solid not closed to round-off (empty when it is)."""
        rel = self.gap / self.area
        if self.kind is ClosureKind.CLOSED:
            return ""
        if self.kind is ClosureKind.WITHIN_PRECISION:
            return (f"closed to {rel:.1e} of its area (file precision {self.precision:.2g}, which allows "
                    f"{self.allowed / self.area:.1e}); the volume depends on it by up to {self.volume_effect:.1e} "
                    "relative (in the error estimate)")
        return (f"not closed to its precision: a vector-area gap of {rel:.1e} of its area, beyond the "
                f"{self.allowed / self.area:.1e} its edge tolerances (up to {self.precision:.2g}) allow; the volume "
                f"is uncertain by up to {self.volume_effect:.1e} relative (in the error estimate)")


def _reach(solid: Solid) -> tuple[np.ndarray, float]:
    """Half the control box's extent (3,) and its norm: how far a surface point can be from the
    RIM origin (the box centre)."""
    box = solid.control_box()
    half = 0.5 * np.abs(box[1] - box[0])
    return half, float(np.linalg.norm(half))


def moment_errors(solid: Solid, sums: SolidSums) -> np.ndarray:
    """The moment-sum errors (14,) with what the closure gap and the source's uncertain area
    can cost: a boundary piece of area a at distance r from the origin is worth up to a·r/3 in
    the volume, a·r²/4 in first moments and a·r³/5 in second moments. The net gap g enters
    through its direction (the origin can sit anywhere in the box along it); the uncertain area
    through the box's half-diagonal."""
    half, reach = _reach(solid)
    g = sums.value[11:14]
    gap = float(np.linalg.norm(g))
    along = float(half @ np.abs(g)) / gap if gap > 0 else 0.0
    u = solid.uncertain_area
    worth = max(gap * along, u * reach)
    dm = sums.error.copy()
    dm[0] += u
    dm[1] += worth / 3
    dm[2:5] += worth * reach / 4
    dm[5:11] += worth * reach**2 / 5
    return dm


def tolerance_errors(solid: Solid, sums: SolidSums) -> tuple[float, float]:
    """(area, volume) error bounds from the source's imperfections alone (0 for exact
    geometry): its edge tolerances and the pieces closing gaps between its p-curves. This is
    the part of the estimate that the file, not the quadrature, accounts for."""
    u = solid.uncertain_area
    return u + float(sums.gap[0]), u * _reach(solid)[1] / 3 + float(sums.gap[1])


def assess(solid: Solid, sums: SolidSums, closure_tol: float | None = None) -> Closure:
    """The solid's :class:`Closure`, or :class:`NotClosedError` for a surface whose gap makes
    its volume meaningless (or, with ``closure_tol``, whose gap exceeds that fraction of the
    area: a caller's own, stricter rule)."""
    area = float(sums.value[0])
    gap = float(np.linalg.norm(sums.value[11:14]))
    name = solid.name or "solid"
    if not area > 0:
        raise NotClosedError(f"{name} has no area", gap=gap, area=area)
    round_off = TOL.closure * area + float(sums.error[11:14].sum())
    allowed = round_off + solid.uncertain_area
    volume = abs(float(sums.value[1]))
    effect = float(moment_errors(solid, sums)[1] - sums.error[1]) / volume if volume > 0 else float("inf")
    if closure_tol is not None:
        if gap > closure_tol * area + round_off:
            raise NotClosedError(f"{name} is not closed: its faces leave a vector-area gap of {gap:.3g} "
                                 f"({gap / area:.1e} of its area {area:.6g}), beyond the {closure_tol:g} asked for",
                                 gap=gap, area=area)
    elif gap > allowed and not effect <= TOL.meaningful_volume:
        bound = "what its edge tolerances allow" if solid.precision > 0 else "round-off"
        raise NotClosedError(
            f"{name} is not closed: its faces leave a vector-area gap of {gap:.3g} ({gap / area:.1e} of its area "
            f"{area:.6g}), beyond {bound} ({allowed / area:.1e}); the volume would be uncertain by {effect:.0%}, "
            "so it has area only", gap=gap, area=area)
    if gap <= round_off and solid.uncertain_area <= round_off:
        kind = ClosureKind.CLOSED
    elif gap <= allowed:
        kind = ClosureKind.WITHIN_PRECISION
    else:
        kind = ClosureKind.BEYOND_PRECISION
    return Closure(kind, gap, area, allowed, solid.precision, effect)
