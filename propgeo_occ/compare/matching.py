"""Which body of A is which body of B: by name where both files name their bodies the same
way, else by an optimal assignment (scipy's ``linear_sum_assignment``) on normalised
differences of invariants (volume, area, principal moments, centroid in the assembly frame).

A common scale between the files (every body of B is a body of A times s, as when a file
declares inches and writes millimetres) is found from the volumes and areas; the bodies are
then matched on the rescaled invariants, and the scale is reported, not hidden.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..properties import MassProperties


@dataclass(frozen=True, slots=True)
class Item:
    """A body to match: its name and its RIM properties (in the comparison's unit)."""

    name: str
    props: MassProperties


@dataclass(frozen=True, slots=True)
class Matching:
    pairs: tuple[tuple[int, int, float], ...]  # (index in A, index in B, invariant cost)
    unmatched_a: tuple[int, ...]
    unmatched_b: tuple[int, ...]
    by: str  # "name" or "invariants"
    scale: float  # B ≈ A × scale (1.0 when the files agree on size)
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))  # A-frame point = rotation @ (q / scale) + shift
    shift: np.ndarray = field(default_factory=lambda: np.zeros(3))

    @property
    def moved(self) -> bool:
        return not (np.array_equal(self.rotation, np.eye(3)) and not np.any(self.shift))


def _key(name: str) -> str:
    """Names compared across writers: case, separators and instance suffixes aside."""
    n = name.lower()
    n = re.sub(r"[\s_\-:]+", "", n)
    return n


def _invariants(p: MassProperties, s: float = 1.0) -> np.ndarray:
    """Invariants of a body scaled by ``s``, each a length: volume^(1/3), area^(1/2),
    principal moments^(1/5), then the centroid."""
    pm = np.sort(np.abs(np.asarray(p.principal_moments))) ** 0.2
    return np.r_[abs(p.volume) ** (1 / 3) * s, math.sqrt(abs(p.area)) * s, pm * s ** 1.0, np.asarray(p.centroid) * s]


def _costs(ia: np.ndarray, ib: np.ndarray, size: float) -> np.ndarray:
    """Shape term (largest relative difference of the size invariants) + placement term
    (centroid distance / assembly size)."""
    shape = np.abs(ia[:, None, :5] - ib[None, :, :5]) / np.maximum(np.abs(ia[:, None, :5]), 1e-300)
    place = np.linalg.norm(ia[:, None, 5:] - ib[None, :, 5:], axis=2) / max(size, 1e-300)
    return shape.max(axis=2) + place


def _rotations() -> list[np.ndarray]:
    """The 24 rotations that map the coordinate axes onto themselves."""
    out = []
    for perm in ((0, 1, 2), (0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0)):
        for signs in np.ndindex(2, 2, 2):
            m = np.zeros((3, 3))
            for r, (c, sg) in enumerate(zip(perm, signs)):
                m[r, c] = -1.0 if sg else 1.0
            if np.linalg.det(m) > 0:
                out.append(m)
    return out


def _kabsch(q: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """R, t minimising |R q + t − p| (rows are points)."""
    cq, cp = q.mean(axis=0), p.mean(axis=0)
    u, _, vt = np.linalg.svd((q - cq).T @ (p - cp))
    d = np.sign(np.linalg.det(vt.T @ u.T)) or 1.0
    r = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    return r, cp - r @ cq


def common_scale(a: list[Item], b: list[Item]) -> float:
    """s with B ≈ A × s from the totals (1.0 unless the sizes differ by more than 1 %)."""
    va = sum(abs(x.props.volume) for x in a)
    vb = sum(abs(x.props.volume) for x in b)
    if not (va > 0 and vb > 0):
        return 1.0
    s = (vb / va) ** (1 / 3)
    return 1.0 if abs(s - 1.0) < 0.01 else s


UNIT_RATIOS = (25.4, 10.0, 1000.0, 304.8, 2.54)  # between mm, cm, m, in, ft


def _scales(a: list[Item], b: list[Item]) -> list[float]:
    """Scales to try, 1 first: the ratio of the files' total sizes and the ratios between
    length units (a file that declares one unit and writes another)."""
    out = [1.0] + [r for u in UNIT_RATIOS for r in (u, 1.0 / u)] + [common_scale(a, b)]
    return list(dict.fromkeys(out))


def match_bodies(a: list[Item], b: list[Item], *, size: float, limit: float) -> Matching:
    """Match the bodies of A and B; ``size``: the assembly's box diagonal (for the centroids);
    ``limit``: the largest invariant cost of a match. B may differ from A by a common scale and
    a rigid placement of the whole model (another assembly origin): both are found (the unit
    ratios and the 24 axis rotations as starts, then a least-squares fit on the matched
    centroids) and reported in the result."""
    if not a or not b:
        return Matching((), tuple(range(len(a))), tuple(range(len(b))), "invariants", 1.0)
    ia0 = np.array([_invariants(x.props) for x in a])
    wa = ia0[:, 0] ** 3
    keys_a, keys_b = [_key(x.name) for x in a], [_key(x.name) for x in b]
    by_name = len(set(keys_a)) == len(a) and len(set(keys_b)) == len(b) and set(keys_a) == set(keys_b)
    best = None
    for scale in _scales(a, b):
        ib0 = np.array([_invariants(x.props, 1.0 / scale) for x in b])
        starts = [(np.eye(3), np.zeros(3))]
        wb = ib0[:, 0] ** 3
        ca, cb = wa @ ia0[:, 5:] / wa.sum(), wb @ ib0[:, 5:] / wb.sum()
        starts += [(r, ca - r @ cb) for r in _rotations()]
        for k, (r, t) in enumerate(starts):
            if k and best is not None and best[0][0] == min(len(a), len(b)):
                break  # everything matched in place: no placement is looked for
            for _ in range(1 if k == 0 else 4):  # assignment, then refit the placement on what matched
                ib = ib0.copy()
                ib[:, 5:] = ib0[:, 5:] @ r.T + t
                cost = _costs(ia0, ib, size)
                if by_name:
                    where = {k: j for j, k in enumerate(keys_b)}
                    rows = np.arange(len(a))
                    cols = np.array([where[k] for k in keys_a])
                else:
                    rows, cols = linear_sum_assignment(cost)
                found = tuple((int(i), int(j), float(cost[i, j])) for i, j in zip(rows, cols)
                              if by_name or cost[i, j] <= limit)
                if len(found) < 3 or k == 0:
                    break
                shape_cost = _costs(ia0[:, :5], ib0[:, :5], size)  # no placement columns: shape only
                alike = [(i, j) for i, j, _ in found if shape_cost[i, j] < 1e-4]  # fit on bodies that kept their shape
                use = alike if len(alike) >= 3 else [(i, j) for i, j, _ in found]
                r2, t2 = _kabsch(ib0[[j for _, j in use], 5:], ia0[[i for i, _ in use], 5:])
                if np.allclose(r2, r) and np.allclose(t2, t, atol=1e-12 * size):
                    break
                r, t = r2, t2
            score = (len(found), -sum(c for _, _, c in found))
            # more matches win; at equal count an earlier scale (1, then the exact unit ratios)
            # wins, and within one scale the lower total cost
            if best is None or score[0] > best[0][0] or (scale == best[1] and score > best[0]):
                best = (score, scale, r, t, found)
    _, scale, r, t, pairs = best
    used_a, used_b = {p[0] for p in pairs}, {p[1] for p in pairs}
    return Matching(pairs, tuple(i for i in range(len(a)) if i not in used_a),
                    tuple(j for j in range(len(b)) if j not in used_b), "name" if by_name else "invariants", scale,
                    r, t)
