"""One closure policy for every caller (the API, ``propgeo props``, batch runs): how a solid's
faces close, and what the estimate must carry for it.

A B-rep from a CAD file is closed only to the tolerance of its edges: along an edge the two
faces' boundary images are up to δ apart. The quadrature closes those gaps
(:mod:`propgeo_occ.quadrature.closure`: ribbons along the edges, patches at the vertices), so the
volume, centroid and inertia are integrals over a closed surface and do not depend on the point
they are taken about. The estimate then carries, besides the quadrature and round-off:

* the closure's shape: what another admissible closing surface (ribbons ruled at closest points
  instead of equal parameter, another spanning surface of a bent hole) can change, placed
  where it is (:mod:`propgeo_occ.quadrature.closure`);
* the file's part, for the area: where a face's p-curves stray from their 3D edges by d, its
  area is undefined by d × length (the area really depends on it; the closed volume does not,
  it is defined by the p-curves and the closing pieces).

A solid whose faces cannot be closed this way (a free edge, an edge shared by three faces, faces
without coedges that still leave a gap) falls back to the first-order rule: a boundary piece of
area a at distance r is worth up to a·r/3 in the volume. Only a gap that makes the volume
meaningless (uncertain by more than ``TOL.meaningful_volume``) is refused with
:class:`NotClosedError`, which says why.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from ..brep import Solid
from ..brep.model import trimmed_box
from ..errors import NotClosedError
from ..quadrature.moments import second_moment_pairs
from ..quadrature.solid import SolidSums
from ..settings import TOL
from ..text import count


class ClosureKind(enum.Enum):
    CLOSED = "closed"  # to round-off
    GAPS_CLOSED = "gaps closed"  # the faces leave gaps, closed by ribbons and vertex patches
    WITHIN_PRECISION = "closed to its precision"  # open, the gap what its edge tolerances allow
    BEYOND_PRECISION = "open beyond its precision"  # larger, but the volume is still meaningful
    DEFECTS = "gaps beyond its precision bridged"  # ribbons wider than the file allows: defects, their worth in the estimate


@dataclass(frozen=True, slots=True)
class Closure:
    """How a solid closes. ``gap``: |∮ n dS| over the faces and the closing pieces;
    ``allowed``: the gap its precision allows (uncertain area plus round-off); ``precision``:
    its largest edge tolerance; ``volume_effect``: bound on the relative volume error the
    closure leaves; ``widest``: the widest gap between two faces' boundary images (0 without
    closing pieces); ``closing_area``: the closing pieces' area; ``edges``: ribbons built."""

    kind: ClosureKind
    gap: float
    area: float
    allowed: float
    precision: float
    volume_effect: float
    widest: float = 0.0
    closing_area: float = 0.0
    edges: int = 0
    defects: tuple[str, ...] = ()  # each defect in words: the faces, how wide, what the file allows

    @property
    def note(self) -> str:
        """The diagnostic for a solid not closed to round-off (empty when it is)."""
        rel = self.gap / self.area
        if self.kind is ClosureKind.CLOSED:
            return ""
        if self.kind is ClosureKind.DEFECTS:
            shown = "; ".join(self.defects[:3]) + (f"; and {len(self.defects) - 3} more" if len(self.defects) > 3 else "")
            return (f"{len(self.defects)} gap(s) wider than the file's tolerances allow (defects, not tolerance gaps): "
                    f"{shown}; bridged by ribbons, and what any filling of them can be worth is in the file's precision "
                    "band (file_precision), not in the error estimate")
        if self.kind is ClosureKind.GAPS_CLOSED:
            return (f"faces meet only within {self.widest:.2g} (file precision {self.precision:.2g}); the gaps are "
                    f"closed by ribbons along {count(self.edges, 'edge')} and vertex patches ({self.closing_area:.2g} in area, "
                    f"{self.closing_area / self.area:.1e} of it); the closed volume's shape is uncertain by "
                    f"{self.volume_effect:.1e} relative (in the error estimate)")
        if self.kind is ClosureKind.WITHIN_PRECISION:
            return (f"closed to {rel:.1e} of its area (file precision {self.precision:.2g}, which allows "
                    f"{self.allowed / self.area:.1e}); the volume depends on it by up to {self.volume_effect:.1e} "
                    "relative (in the error estimate)")
        return (f"not closed to its precision: a vector-area gap of {rel:.1e} of its area, beyond the "
                f"{self.allowed / self.area:.1e} its edge tolerances (up to {self.precision:.2g}) allow; the volume "
                f"is uncertain by up to {self.volume_effect:.1e} relative (in the error estimate)")


@dataclass(frozen=True, slots=True)
class MomentErrors:
    """The moment-sum errors (14,) and the parts they are made of (each (14,)): quadrature
    (the rules' differences, faces and closing pieces), rounding, closure (the closing
    pieces' shape, or the first-order gap rule of a solid that cannot be closed), file
    (what the source's edge deviations leave undefined) and conversion (faces without an exact
    NURBS form, by their measured approximation)."""

    total: np.ndarray
    quadrature: np.ndarray
    rounding: np.ndarray
    closure: np.ndarray
    file: np.ndarray
    conversion: np.ndarray


def conversion_errors(solid: Solid, per_face_area: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """(14,) what the approximated faces can be worth: a face within δ of its true surface with
    the same boundary curves, of area A, sweeps at most δ A(1 + a) of volume (a: the bound on its
    area element's relative error), each moment weighted by its density's largest value over the
    face's box (as far as δ beyond it); its area is a A off."""
    out = np.zeros(14)
    for f, area in zip(solid.faces, per_face_area):  # over faces (a handful are approximated), not points
        if not (f.approximated > 0 or f.approximated_area > 0):
            continue
        box = trimmed_box(f)
        far = np.maximum(np.abs(box[0] - origin), np.abs(box[1] - origin)) + f.approximated
        a = abs(float(area))
        swept = f.approximated * a * (1 + f.approximated_area)
        out[1:11] += swept * _densities(far[:, None])[1:11, 0]
        out[0] += f.approximated_area * a
    return out


def _reach(solid: Solid, origin: np.ndarray) -> tuple[np.ndarray, float]:
    """How far (per axis (3,), and in norm) a point of the solid can be from ``origin``: the
    farthest corner of its (trimmed) box."""
    box = solid.box()
    far = np.maximum(np.abs(box[0] - origin), np.abs(box[1] - origin))
    return far, float(np.linalg.norm(far))


def _densities(x: np.ndarray) -> np.ndarray:
    """|moment densities| (14, q) at points x (3, q) relative to the origin: 1 for the volume,
    |x_i| for first moments, |x_i x_j| for second moments (the area and vector-area rows 0)."""
    out = np.zeros((14, x.shape[1]))
    out[1] = 1.0
    out[2:5] = np.abs(x)
    for r, (i, j) in enumerate(second_moment_pairs(), start=5):
        out[r] = np.abs(x[i] * x[j])
    return out


def file_band(solid: Solid, sums: SolidSums, origin: np.ndarray) -> np.ndarray:
    """(14,) how far each moment can move over the solids the file's tolerances admit (the
    "file precision", apart from the error estimate): the faces are exact, their boundaries are
    not, and the gaps between them are the file's to leave open:

    * area (row 0): each face's boundary image may stray within the face by its measured
      deviation along each edge: Σ 2 d × length (first order);
    * the tolerance tubes (second order): two surfaces spanning a gap of width w ≤ d_A + d_B
      (the two images' deviations) inside the half-disc over it differ by at most π w² / 8 per
      length, which Σ_uses 2 d² × length (the faces' uncertain volume) bounds once multiplied
      by π / 8 (each moment weighted by its density's largest value over the solid's box);
    * the defects (gaps wider than twice the file's tolerance): their area at the solid's reach;
    * the gaps (first order): any surface spanning them is admissible, the ribbons one of them;
      the faces integrated open about any point p of the box (what an engine that does not close
      them reports, OCCT about its vertex barycentre included) differ from the closed value by
      the ribbons' contribution about p: at most |the ribbons' moment about the origin| plus
      what moving p across the box does to it, through the faces' vector area g
      (Σ half-extent_i |g_i| / 3 for the volume; the first-order rule for the other moments).
    Exact geometry (faces that meet, boundaries on their edges) gives round-off."""
    band = np.zeros(14)
    half, reach = _reach(solid, origin)
    own = 0.5 * float(np.linalg.norm(np.ptp(solid.box(), axis=0)))  # the solid's own reach, about its centre
    band[0] = solid.uncertain_area
    band[1:11] += np.pi / 8 * solid.uncertain_volume * _densities(half[:, None])[1:11, 0]
    closing = sums.closing if sums.closing is not None else np.zeros(14)
    g = sums.faces_value[11:14]
    # the defects (gaps wider than the file allows, bridged by their ribbons): any surface
    # spanning them is as good as the ribbon, so each is worth its area at the solid's reach
    defects = sums.surface.defect_area if sums.surface is not None else 0.0
    # the open faces about each corner p of the box, against the closed volume: V_open(p) − V =
    # −(ribbons about the origin) − (p − origin)·g / 3, linear in p, so its largest size is at a corner
    corners = np.array(np.meshgrid(*solid.box().T, indexing="ij")).reshape(3, -1).T
    band[1] += float(np.max(np.abs(closing[1] + (corners - origin) @ g / 3))) + defects * own / 3
    worth = float(half @ np.abs(g)) + defects * own
    band[2:5] += np.abs(closing[2:5]) + worth * reach / 4
    band[5:11] += np.abs(closing[5:11]) + worth * reach**2 / 5
    return band


def moment_errors(solid: Solid, sums: SolidSums, origin: np.ndarray) -> MomentErrors:
    """The moment-sum errors about ``origin`` and their parts (see the module docstring)."""
    rounding = sums.rounding if sums.rounding is not None else np.zeros_like(sums.error)
    counted_gap = np.zeros_like(sums.error) if sums.closed else sums.gap
    quadrature = np.maximum(sums.error - rounding - counted_gap, 0.0)
    half, reach = _reach(solid, origin)
    closure = np.zeros_like(sums.error)
    file = np.zeros_like(sums.error)
    u = solid.uncertain_area
    file[0] = u
    surf = sums.surface
    g = sums.value[11:14]
    gap = float(np.linalg.norm(g))
    along = float(half @ np.abs(g)) / gap if gap > 0 else 0.0
    if surf is not None and surf.closed:
        if surf.shape_weights.size:
            closure += _densities(surf.shape_points - origin[:, None]) @ surf.shape_weights
        # what is left of the vector area (round-off of faces and pieces that meet): the
        # integrals about this point differ from those about another by that much
        worth = gap * along
        closure[1] += worth / 3
        closure[2:5] += worth * reach / 4
        closure[5:11] += worth * reach**2 / 5
    else:
        worth = max(gap * along, u * reach)
        closure[0] = counted_gap[0]
        closure[1:] = counted_gap[1:]
        closure[1] += worth / 3
        closure[2:5] += worth * reach / 4
        closure[5:11] += worth * reach**2 / 5
    conversion = conversion_errors(solid, sums.per_face[:, 0], origin)
    total = quadrature + rounding + closure + conversion  # the file's part is its band (file_band), apart
    return MomentErrors(total, quadrature, rounding, closure, file, conversion)


def assess(solid: Solid, sums: SolidSums, origin: np.ndarray, closure_tol: float | None = None) -> Closure:
    """The solid's :class:`Closure`, or :class:`NotClosedError` for a surface whose gap makes
    its volume meaningless (or, with ``closure_tol``, whose gap exceeds that fraction of the
    area: a caller's own, stricter rule)."""
    area = float(sums.faces_value[0])
    gap = float(np.linalg.norm(sums.value[11:14]))
    name = solid.name or "solid"
    if not area > 0:
        raise NotClosedError(f"{name} has no area", gap=gap, area=area)
    round_off = TOL.closure * area + float(sums.error[11:14].sum())
    allowed = round_off + solid.uncertain_area
    volume = abs(float(sums.value[1]))
    errs = moment_errors(solid, sums, origin)
    effect = float(errs.closure[1] + errs.file[1]) / volume if volume > 0 else float("inf")
    surf = sums.surface
    widest = surf.widest if surf is not None else 0.0
    closing_area = surf.ribbon_area if surf is not None else 0.0
    edges = surf.n_ribbons if surf is not None else 0
    defects = tuple(f"{solid.faces[fa].name or f'face {fa}'} and {solid.faces[fb].name or f'face {fb}'} meet only "
                    f"within {w:.3g} where the file allows {allowed:.2g}" for fa, fb, w, allowed, _ in
                    (surf.defects if surf is not None else ()))
    if closure_tol is not None:
        if gap > closure_tol * area + round_off:
            raise NotClosedError(f"{name} is not closed: its faces leave a vector-area gap of {gap:.3g} "
                                 f"({gap / area:.1e} of its area {area:.6g}), beyond the {closure_tol:g} asked for",
                                 gap=gap, area=area)
    elif gap > allowed and not effect <= TOL.meaningful_volume:
        bound = "what its edge tolerances allow" if solid.precision > 0 else "round-off"
        why = ""
        if surf is not None and not surf.closed:
            why = (f" ({surf.open_edges} edge(s) used by one face only, {surf.bad_edges} by more than two or with "
                   "one orientation: the gaps cannot all be closed)")
        raise NotClosedError(
            f"{name} is not closed: its faces leave a vector-area gap of {gap:.3g} ({gap / area:.1e} of its area "
            f"{area:.6g}), beyond {bound} ({allowed / area:.1e}){why}; the volume would be uncertain by {effect:.0%}, "
            "so it has area only", gap=gap, area=area)
    own = 0.5 * float(np.linalg.norm(np.ptp(solid.box(), axis=0)))
    defect_effect = surf.defect_area * own / 3 / volume if surf is not None and volume > 0 else 0.0
    if defects and not defect_effect <= TOL.meaningful_volume:
        raise NotClosedError(
            f"{name} has {len(defects)} gap(s) wider than its tolerances allow ({defects[0]}"
            f"{f', and {len(defects) - 1} more' if len(defects) > 1 else ''}): a defect of the file, and what filling "
            f"it can be worth makes the volume uncertain by {defect_effect:.1e} relative, so it has area only", gap=gap,
            area=area)
    if sums.closed and defects:
        kind = ClosureKind.DEFECTS
    elif sums.closed:
        tiny = closing_area <= TOL.closure * area and solid.uncertain_area <= round_off
        kind = ClosureKind.CLOSED if tiny else ClosureKind.GAPS_CLOSED
    elif gap <= round_off and solid.uncertain_area <= round_off:
        kind = ClosureKind.CLOSED
    elif gap <= allowed:
        kind = ClosureKind.WITHIN_PRECISION
    else:
        kind = ClosureKind.BEYOND_PRECISION
    return Closure(kind, gap, area, allowed, solid.precision, effect, widest, closing_area, edges, defects)
