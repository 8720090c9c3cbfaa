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
from .faces import FaceRule, Terms, default_rule, face_sums, fixed_rule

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
) -> SolidSums:
    lo_list, hi_list, abs_list, rules = [], [], [], []
    for face in solid.faces:  # a loop over faces; every face is integrated in one batch
        rule = fixed_rule(gauss_points) if gauss_points else default_rule(face)
        lo, _ = face_sums(face, origin, terms, rule)
        hi, ab = face_sums(face, origin, terms, rule.raised())
        lo_list.append(lo)
        hi_list.append(hi)
        abs_list.append(ab)
        rules.append(rule)
    lo, hi, ab = np.array(lo_list), np.array(hi_list), np.array(abs_list)
    if not gauss_points:
        scale = _row_scales(solid, hi.sum(axis=0), ab.sum(axis=0))
        for _ in range(max_refine):
            bad = np.flatnonzero(np.any(np.abs(hi - lo) > np.maximum(rtol * scale, 4 * ROUNDOFF_FACTOR * EPS * ab), axis=1))
            # a face already at the point budget is not refined further (its estimate says so)
            bad = [f for f in bad if rules[f].pieces < 16]
            if not bad:
                break
            for f in bad:
                rules[f] = rules[f].refined()
                lo[f], _ = face_sums(solid.faces[f], origin, terms, rules[f])
                hi[f], ab[f] = face_sums(solid.faces[f], origin, terms, rules[f].raised())
    value = lo.sum(axis=0) if gauss_points else hi.sum(axis=0)
    abs_sum = ab.sum(axis=0)
    factor = 2.0 if gauss_points else 1.0
    error = factor * np.abs(hi - lo).sum(axis=0) + ROUNDOFF_FACTOR * EPS * abs_sum
    return SolidSums(value, error, abs_sum, tuple(rules))
