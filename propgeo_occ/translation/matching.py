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
    return np.r_[abs(p.volume) ** (1 / 3) * s, math.sqrt(abs(p.area)) * s, pm * s, np.asarray(p.centroid) * s]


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
    ``limit``: the largest shape cost (relative difference of the size invariants) of a match:
    a body that moved is still matched, and its move is a difference to report.

    B may differ from A by a common scale (a unit declared wrongly: the unit ratios are tried)
    and by a rigid placement of the whole model (another assembly origin). A placement is
    fitted (the 24 axis rotations as starts, then least squares on the centroids) only from at
    least three matched bodies that kept their shape, and kept only when it brings the bodies
    closer; a single moved part is reported as moved, never aligned away."""
    if not a or not b:
        return Matching((), tuple(range(len(a))), tuple(range(len(b))), "invariants", 1.0)
    ia0 = np.array([_invariants(x.props) for x in a])
    wa = ia0[:, 0] ** 3
    keys_a, keys_b = [_key(x.name) for x in a], [_key(x.name) for x in b]
    by_name = len(set(keys_a)) == len(a) and len(set(keys_b)) == len(b) and set(keys_a) == set(keys_b)
    where = {k: j for j, k in enumerate(keys_b)}

    def assign(ib0, r, t):
        ib = ib0.copy()
        ib[:, 5:] = ib0[:, 5:] @ r.T + t
        cost = _costs(ia0, ib, size)
        shape = _costs(ia0[:, :5], ib0[:, :5], size)
        if by_name:
            rows, cols = np.arange(len(a)), np.array([where[k] for k in keys_a])
        else:
            rows, cols = linear_sum_assignment(cost)
        found = tuple((int(i), int(j), float(cost[i, j])) for i, j in zip(rows, cols) if by_name or shape[i, j] <= limit)
        return found, shape

    best = None
    for scale in _scales(a, b):
        ib0 = np.array([_invariants(x.props, 1.0 / scale) for x in b])
        found, shape = assign(ib0, np.eye(3), np.zeros(3))
        cand = [((len(found), -sum(c for _, _, c in found)), np.eye(3), np.zeros(3), found)]
        placed = all(c - shape[i, j] <= limit for i, j, c in found)
        if found and not placed:  # bodies matched but away from their places: the whole model may be placed elsewhere
            wb = ib0[:, 0] ** 3
            ca, cb = wa @ ia0[:, 5:] / wa.sum(), wb @ ib0[:, 5:] / wb.sum()
            for r in _rotations():
                t = ca - r @ cb
                for _ in range(4):  # assignment, then refit the placement on the bodies that kept their shape
                    got, _ = assign(ib0, r, t)
                    # fit on bodies that kept their shape and are already near their place
                    alike = [(i, j) for i, j, c in got if shape[i, j] < 1e-4 and c <= limit]
                    if len(alike) < 3:
                        break
                    r2, t2 = _kabsch(ib0[[j for _, j in alike], 5:], ia0[[i for i, _ in alike], 5:])
                    if np.allclose(r2, r) and np.allclose(t2, t, atol=1e-12 * size):
                        break
                    r, t = r2, t2
                if len(alike) >= 3:
                    got, _ = assign(ib0, r, t)
                    cand.append(((len(got), -sum(c for _, _, c in got)), r, t, got))
        score, r, t, found = max(cand, key=lambda x: x[0])
        # more matches win; at equal count an earlier scale (1, then the exact unit ratios) wins
        if best is None or score[0] > best[0][0]:
            best = (score, scale, r, t, found)
    _, scale, r, t, pairs = best
    if np.allclose(r, np.eye(3), atol=1e-12) and np.linalg.norm(t) <= 1e-12 * size:
        r, t = np.eye(3), np.zeros(3)
    used_a, used_b = {p[0] for p in pairs}, {p[1] for p in pairs}
    return Matching(pairs, tuple(i for i in range(len(a)) if i not in used_a),
                    tuple(j for j in range(len(b)) if j not in used_b), "name" if by_name else "invariants", scale,
                    r, t)
