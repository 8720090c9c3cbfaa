"""Quadrature over all faces of a solid with an a-posteriori error estimate per row.

Every block of the plan (:mod:`.plan`) is integrated with its rule and, in directions where the
rule is not provably exact, with a higher one; the higher result is kept and the difference is
its error estimate (an over-estimate, since the higher rule converges faster). Only blocks whose
estimate is not below ``rtol`` of the solid's scale are bisected, and only they are evaluated
again, up to ``max_refine`` times; a block still above it then is named in the result's notes.
With a forced ``gauss_points`` (the paper's fixed rule) the forced-rule value is returned and
the higher rule only measures its error: then |lo − exact| ≤ |lo − hi| + |hi − exact| ≤
2 |lo − hi| as long as the higher rule is at least as accurate as the lower one, so twice the
difference is reported.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .blocks import PROBE, concat_blocks
from .closure import ClosureSurface, closure_surface
from .plan import BlockGroup, Rule, SolidPlan, build_plan
from ..brep.model import ClosureKey, PlanKey
from ..settings import TOL

EPS = np.finfo(float).eps


def _row_scales(solid, terms, total: np.ndarray, abs_total: np.ndarray) -> np.ndarray:
    """The natural magnitude of each row, against which a block's error is judged.

    An integrand of the moments' family declares it (``terms.row_scales``: per row, the row
    whose magnitude it takes and the power of the solid's size L that multiplies it): for the
    moments area, volume, volume·L and volume·L², so a moment that vanishes by symmetry is
    judged against the size of the solid, not against its own round-off; for the area rows area
    and area·L. Rows of any other integrand use their absolute sums.
    """
    rows = getattr(terms, "row_scales", None)
    if rows is None or len(rows) != total.size:
        return np.maximum(abs_total, np.finfo(float).tiny)
    base, power = np.array(rows).T
    return np.abs(total[base]) * solid.size ** power


@dataclass(frozen=True, slots=True)
class SolidSums:
    """Face-summed integrals of one integrand over a solid.

    value, error, abs_sum : (rows,) — the integral, its estimated error (quadrature difference,
    a round-off bound and the contribution of the pieces that close gaps between the trimming
    curves of a loop), and the sum of absolute contributions.
    gap : (rows,) that last part alone: how much the result depends on the loops' gaps (in
        ``error`` only when no closing surface closes the solid: once it is closed, those
        pieces are part of a closed surface and only its shape is uncertain)
    per_face : (faces, rows) the integral over each face (the kept rule)
    closing : (rows,) the integral over the closing pieces (ribbons and vertex patches, see
        :mod:`.closure`), included in ``value``; zeros for solids without coedges
    surface : the closing surface (None: the faces carry no coedges)
    n_points : surface evaluations of the final rules (both rules where two are used)
    notes : limits really met (blocks that did not reach ``rtol`` within ``max_refine``)
    """

    value: np.ndarray
    error: np.ndarray
    abs_sum: np.ndarray
    per_face: np.ndarray
    gap: np.ndarray
    n_points: int
    notes: tuple[str, ...] = ()
    closing: np.ndarray | None = None
    surface: ClosureSurface | None = None
    rounding: np.ndarray | None = None  # (rows,) the round-off bound alone (in ``error``)

    @property
    def faces_value(self) -> np.ndarray:
        """The integral over the faces alone (``value`` without the closing pieces)."""
        return self.value if self.closing is None else self.value - self.closing

    @property
    def closed(self) -> bool:
        """The faces with the closing pieces bound a closed surface."""
        return self.surface is not None and self.surface.closed


@dataclass(slots=True)
class _Evaluated:
    group: BlockGroup
    lo: np.ndarray  # (rows, k)
    hi: np.ndarray
    ab: np.ndarray


def _evaluate(group: BlockGroup, origin, terms, need_lo: bool) -> _Evaluated:
    hi_rule = group.rule.raised()
    hi, ab = group.blocks.sums(hi_rule.a, hi_rule.b, origin, terms)
    lo = group.blocks.sums(group.rule.a, group.rule.b, origin, terms, False)[0] if need_lo and not group.rule.is_exact else hi
    return _Evaluated(group, lo, hi, ab)


def _excess(d: _Evaluated, tol: np.ndarray) -> np.ndarray:
    """Per block, how far the two rules' difference exceeds the tolerance and round-off (> 1:
    too coarse)."""
    return (np.abs(d.hi - d.lo) / np.maximum(tol, 4 * TOL.roundoff * EPS * d.ab + np.finfo(float).tiny)).max(axis=0)


def _too_coarse(d: _Evaluated, tol: np.ndarray) -> np.ndarray:
    """Blocks whose two rules differ by more than the tolerance and more than round-off."""
    return _excess(d, tol) > 1.0


def _points(group: BlockGroup, need_lo: bool) -> int:
    r, h = group.rule, group.rule.raised()
    return group.blocks.points(h.a, h.b) + (group.blocks.points(r.a, r.b) if need_lo and not r.is_exact else 0)


def closing_surface(solid, plan: SolidPlan, *, refine: int = 0, closest: bool = False,
                    tol: np.ndarray | None = None) -> ClosureSurface | None:
    """The solid's closing surface (:func:`.closure.closure_surface`), built once and kept on
    the (immutable) solid (the first call's ``tol`` decides its refinement)."""
    key = ClosureKey(refine, closest)
    if key not in solid.cache.closures:
        solid.cache.closures[key] = closure_surface(solid, plan, refine=refine, closest=closest, tol=tol)
    return solid.cache.closures[key]


def solid_plan(solid, *, polynomial: bool, gauss_points: int | None, refine: int = 0) -> SolidPlan:
    """The solid's plan, built once and kept on the (immutable) solid; ``refine``: every block
    bisected that many times more (a rule 2^refine times finer, to check the estimate)."""
    key = PlanKey(polynomial, gauss_points, refine)
    plan = solid.cache.plans.get(key)
    if plan is None:
        plan = build_plan(solid, polynomial=polynomial, gauss_points=gauss_points)
        for _ in range(refine):
            plan = replace(plan, groups=tuple(replace(g, blocks=g.blocks.split((True, True))) for g in plan.groups))
        solid.cache.plans[key] = plan
    return plan


def integrate_faces(
    solid,
    origin: np.ndarray,
    terms,
    *,
    gauss_points: int | None = None,
    rtol: float = TOL.rtol,
    max_refine: int = TOL.max_refine,
    polynomial: bool = False,
    refine: int = 0,
    closure: bool = True,
    closest: bool = False,
) -> SolidSums:
    """∫ terms over every face of ``solid`` (see the module docstring), and over the pieces
    that close the gaps between its faces (``closure``; faces read from CAD data carry the
    coedges this needs, see :mod:`.closure`; ``closest`` rules them at closest points, the
    other admissible closure).

    ``polynomial``: ``terms`` is of the moments' family (the moments, the area), so the default
    rules' exactness claims hold and exact directions are not re-checked. The refined plan is
    kept on the solid, so the next integrand starts from it. ``refine``: start from every block
    bisected that many times (a finer rule everywhere, to check the estimate against).
    """
    plan = solid_plan(solid, polynomial=polynomial, gauss_points=gauss_points, refine=refine)
    fixed = bool(gauss_points)
    done = [_evaluate(g, origin, terms, True) for g in plan.groups]
    notes: list[str] = []
    scale = None
    if not fixed and done:
        hi_tot: np.ndarray = np.sum([d.hi.sum(axis=1) for d in done], axis=0)
        ab_tot: np.ndarray = np.sum([d.ab.sum(axis=1) for d in done], axis=0)
        # never judged against less than the row's sum of |contributions| (a row whose value
        # nearly cancels, like the volume of an open face, would otherwise refine without end)
        scale = np.maximum(_row_scales(solid, terms, hi_tot, ab_tot), ab_tot)[:, None]
        for _ in range(max_refine + 2):  # rounds: only the blocks still too coarse change
            changed = False
            nxt = []
            for d in done:
                if d.group.rule.is_exact:
                    nxt.append(d)
                    continue
                excess = _excess(d, rtol * scale)
                bad = excess > 1.0
                blocks = d.group.blocks
                can = bad if d.group.escalate else bad & (blocks.level < max_refine)
                if not np.any(can):
                    nxt.append(d)
                    continue
                changed = True
                keep = ~can
                moved = blocks.take(np.flatnonzero(can))
                if d.group.escalate:  # a higher rule first
                    nxt.append(_evaluate(BlockGroup(d.group.kind, d.group.escalate, moved), origin, terms, True))
                    merged, ev = d.group.blocks.take(np.flatnonzero(keep)), None
                else:  # then bisection
                    exact = d.group.rule.exact
                    children = moved.split((not exact[0], not exact[1]))
                    ev = _evaluate(BlockGroup(d.group.kind, d.group.rule, children), origin, terms, True)
                    # a bisection that does not halve the rules' difference has stalled (round-off
                    # or a singular integrand): those children are not split again, and say so.
                    # A field that is no polynomial may be pre-asymptotic for many bisections (a
                    # peak far narrower than the block): it is bisected to max_refine instead
                    per_parent = _excess(ev, rtol * scale).reshape(-1, int(can.sum())).sum(axis=0)
                    stalled = np.tile(per_parent > 0.5 * excess[can], len(children) // int(can.sum())) & polynomial
                    if np.any(stalled):
                        level = children.level.copy()
                        level[stalled] = max_refine
                        children = replace(children, level=level)
                        ev = replace(ev, group=replace(ev.group, blocks=children))
                    merged = concat_blocks([blocks.take(np.flatnonzero(keep)), children])
                lo, hi, ab = d.lo[:, keep], d.hi[:, keep], d.ab[:, keep]
                if ev is not None:
                    lo, hi, ab = (np.concatenate([a, b], axis=1) for a, b in ((lo, ev.lo), (hi, ev.hi), (ab, ev.ab)))
                if len(merged):
                    nxt.append(_Evaluated(replace(d.group, blocks=merged), lo, hi, ab))
            done = nxt
            if not changed:
                break
        for d in done:
            if d.group.rule.is_exact:
                continue
            bad = _too_coarse(d, rtol * scale)
            if np.any(bad):
                faces_bad = np.unique(d.group.blocks.face[bad])
                worst = float((np.abs(d.hi - d.lo)[:, bad] / scale).max())
                notes.append(f"{int(bad.sum())} {d.group.kind.value} blocks on face(s) "
                             f"{', '.join(str(int(f) + 1) for f in faces_bad[:8])}{' ...' if faces_bad.size > 8 else ''} "
                             f"did not reach rtol {rtol:g} after {max_refine} bisections (worst {worst:.1e} of the scale)")
        solid.cache.plans[PlanKey(polynomial, gauss_points, refine)] = replace(plan, groups=tuple(d.group for d in done))
    rows = done[0].hi.shape[0] if done else 1
    per_face = np.zeros((plan.n_faces, rows))
    value = np.zeros(rows)
    diff = np.zeros(rows)
    abs_sum = np.zeros(rows)
    gap = np.zeros(rows)
    for d in done:
        kept = d.lo if fixed else d.hi
        flag = d.group.blocks.gap
        gap += np.abs(kept[:, flag > 0]).sum(axis=1)
        if np.any(flag == PROBE):  # blocks that only measure a gap take no part in the value
            counted = flag != PROBE
            kept, d = kept[:, counted], _Evaluated(replace(d.group, blocks=d.group.blocks.take(np.flatnonzero(counted))),
                                                   d.lo[:, counted], d.hi[:, counted], d.ab[:, counted])
        np.add.at(per_face, d.group.blocks.face, kept.T)
        value += kept.sum(axis=1)
        diff += np.abs(d.hi - d.lo).sum(axis=1)
        abs_sum += d.ab.sum(axis=1)
    factor = 2.0 if fixed else 1.0
    moment_tol = rtol * scale[:, 0] if (scale is not None and polynomial and rows == 14) else None
    surface = closing_surface(solid, plan, refine=refine, closest=closest, tol=moment_tol) if closure else None
    closing = np.zeros(rows)
    if surface is not None and not surface.empty:
        closing, diff_c, abs_c = surface.sums(origin, terms)
        if polynomial and rows == 14:  # the moments: the area (row 0) is the faces' alone, the
            # pieces' area is reported beside it (and not refined to the tolerance): its rule
            # difference and round-off are not the area's
            diff_c, abs_c = diff_c.copy(), abs_c.copy()
            diff_c[0] = abs_c[0] = 0.0
        diff = factor * diff + diff_c
        value = value + closing
        abs_sum = abs_sum + abs_c
    else:
        diff = factor * diff
    # round-off: ulps of the sum of |contributions|, and of the coordinates themselves for a
    # solid far from the global origin or cut from a huge net (its points carry ulps of the
    # control points' |x|, not of its size)
    far = 1.0 + solid.reach / max(solid.size, np.finfo(float).tiny)
    rounding = TOL.roundoff * EPS * abs_sum * far
    error = diff + rounding
    if surface is None or not surface.closed:
        error = error + gap
    n_points = sum(_points(d.group, True) for d in done) + (surface.w.size if surface is not None else 0)
    return SolidSums(value, error, abs_sum, per_face, gap, n_points, tuple(notes), closing, surface, rounding)


__all__ = ["Rule", "SolidSums", "integrate_faces", "solid_plan"]
