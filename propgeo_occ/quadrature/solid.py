"""Quadrature over all faces of a solid with an a-posteriori error estimate per row.

Every face is integrated with its default rule and with a higher one; the higher result is
kept and the difference is its error estimate (an over-estimate, since the higher rule
converges faster). A face whose estimate is not below ``rtol`` of the solid's scale gets its
spans bisected, up to ``max_refine`` times. With a forced ``gauss_points`` (the paper's fixed
rule) the forced-rule value is returned and the higher rule only measures its error: then
|lo − exact| ≤ |lo − hi| + |hi − exact| ≤ 2 |lo − hi| as long as the higher rule is at least as
accurate as the lower one, so twice the difference is reported.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..solids import Solid
from .faces import (
    FaceRule, Terms, default_rule, face_sums, fixed_rule, is_plain_plane, plane_sums, trim_plan, untrimmed_rules,
)
from .patches import patch_sums, refine, untrimmed_stacks

EPS = np.finfo(float).eps
ROUNDOFF_FACTOR = 16.0  # round-off bound: ulps of the sum of |contributions| (evaluation + summation)


def _row_scales(solid: Solid, total: np.ndarray, abs_total: np.ndarray) -> np.ndarray:
    """The natural magnitude of each row, against which a face's error is judged.

    For the moment rows (area, volume, first and second moments, vector area) these are
    area, volume, volume·L and volume·L² with L the solid's size, so a moment that vanishes
    by symmetry is judged against the size of the solid, not against its own round-off; for
    the area rows (area and its first moments) area and area·L. Rows of any other integrand
    use their absolute sums.
    """
    box = solid.control_box()
    size = float(np.linalg.norm(box[1] - box[0]))
    if total.size == 4:  # area and its first moments
        return np.array([abs(total[0])] + [abs(total[0]) * size] * 3)
    if total.size != 14:
        return np.maximum(abs_total, np.finfo(float).tiny)
    area, vol = abs(total[0]), abs(total[1])
    return np.array([area, vol] + [vol * size] * 3 + [vol * size**2] * 6 + [area] * 3)


@dataclass(frozen=True, slots=True)
class SolidSums:
    """Face-summed integrals of one integrand over a solid.

    value, error, abs_sum : (rows,) — the integral, its estimated error (quadrature difference
    plus a round-off bound), and the sum of absolute contributions.
    rules : the rule each face was finally integrated with.
    """

    value: np.ndarray
    error: np.ndarray
    abs_sum: np.ndarray
    rules: tuple[FaceRule, ...]


def integrate_faces(
    solid: Solid,
    origin: np.ndarray,
    terms: Terms,
    *,
    gauss_points: int | None = None,
    rtol: float = 1e-15,
    max_refine: int = 4,
    polynomial: bool = False,
) -> SolidSums:
    """``polynomial``: ``terms`` is polynomial in the point times the normal (the moments, the
    area), so the default rules' exactness claims hold and exact directions are not re-checked."""
    faces = solid.faces
    untrimmed = [f for f, face in enumerate(faces) if not face.is_trimmed]
    trimmed = [f for f, face in enumerate(faces) if face.is_trimmed]

    def rule_of(degrees, ctrl, weights):
        if gauss_points:
            return [fixed_rule(gauss_points)] * len(ctrl)
        rules = untrimmed_rules(degrees, ctrl, weights)
        return rules if polynomial else [r.inexact() for r in rules]

    rules: list = [None] * len(faces)
    for f in trimmed:
        r = fixed_rule(gauss_points) if gauss_points else default_rule(faces[f])
        rules[f] = r if polynomial else r.inexact()
    # Untrimmed faces: Bezier patches stacked by rule, each stack in one batch.
    per_face: dict[int, tuple] = {}
    stack_data = []
    for (_, _, rule), st in untrimmed_stacks(faces, untrimmed, rule_of).items():
        for f in np.unique(st.owner):
            rules[f] = rule
        hi, ab = patch_sums(st, *_raised(rule), origin, terms)
        lo = hi if rule.is_exact else patch_sums(st, rule.a, rule.b, origin, terms)[0]
        stack_data.append([st, rule, lo, hi, ab])
    plans = {f: trim_plan(faces[f], polynomial and not gauss_points) for f in trimmed}
    planes: dict = {}
    for f in trimmed:  # plain planes sharing a rule: one pass for all of them
        if is_plain_plane(faces[f], plans[f]):
            planes.setdefault(rules[f], []).append(f)
        else:
            per_face[f] = _trimmed_pair(faces[f], origin, terms, rules[f], plans[f])
    for rule, ids in planes.items():
        lo, hi, ab = plane_sums([faces[f] for f in ids], [plans[f] for f in ids], rule, origin, terms)
        for k, f in enumerate(ids):
            per_face[f] = (lo[k], hi[k], ab[k])

    def totals():
        rows = next(iter(per_face.values()))[0].size if per_face else stack_data[0][2].shape[0]
        lo, hi, ab = np.zeros((len(faces), rows)), np.zeros((len(faces), rows)), np.zeros((len(faces), rows))
        for st, _, l, h, a in stack_data:
            for acc, vals in ((lo, l), (hi, h), (ab, a)):
                np.add.at(acc, st.owner, vals.T)
        for f, (l, h, a) in per_face.items():
            lo[f], hi[f], ab[f] = l, h, a
        return lo, hi, ab

    lo, hi, ab = totals()
    if not gauss_points:
        scale = _row_scales(solid, hi.sum(axis=0), ab.sum(axis=0))
        for _ in range(max_refine):
            bad = np.any(np.abs(hi - lo) > np.maximum(rtol * scale, 4 * ROUNDOFF_FACTOR * EPS * ab), axis=1)
            changed = False
            for item in stack_data:  # refine the patches of bad faces (at most 4 levels)
                st, rule = item[0], item[1]
                which = bad[st.owner] & (st.level < 4)
                if np.any(which):
                    st = refine(st, which)
                    item[0] = st
                    item[3], item[4] = patch_sums(st, *_raised(rule), origin, terms)
                    item[2] = item[3] if rule.is_exact else patch_sums(st, rule.a, rule.b, origin, terms)[0]
                    changed = True
            for f in trimmed:  # a face already at the point budget is not refined further
                if bad[f] and rules[f].pieces < 16:
                    rules[f] = rules[f].refined()
                    per_face[f] = _trimmed_pair(faces[f], origin, terms, rules[f], plans[f])
                    changed = True
            if not changed:
                break
            lo, hi, ab = totals()
        for st, rule, *_ in stack_data:
            for f in np.unique(st.owner):
                rules[f] = FaceRule(rule.a, rule.b, 2 ** int(st.level[st.owner == f].max()), rule.exact)
    value = lo.sum(axis=0) if gauss_points else hi.sum(axis=0)
    abs_sum = ab.sum(axis=0)
    factor = 2.0 if gauss_points else 1.0
    error = factor * np.abs(hi - lo).sum(axis=0) + ROUNDOFF_FACTOR * EPS * abs_sum
    return SolidSums(value, error, abs_sum, tuple(rules))


def _trimmed_pair(face, origin, terms, rule: FaceRule, plan):
    """(lo, hi, |hi| sums) of a trimmed face; an exact rule is evaluated once."""
    hi, ab = face_sums(face, origin, terms, rule.raised(), plan)
    lo = hi if rule.is_exact else face_sums(face, origin, terms, rule, plan)[0]
    return lo, hi, ab


def _raised(rule: FaceRule) -> tuple[int, int]:
    r = rule.raised()
    return r.a, r.b
