"""A solid's quadrature plan: every face as tensor and line blocks (:mod:`.blocks`), with the
rules chosen from the integrand's degree, stacked by (kind, degrees, rule) across faces.

Rules. For a moment of degree k the integrand ``x^k (x · (S_u × S_v))`` has degree
``(k+3) p − 1`` in a polynomial direction of degree p, so ``ceil((k+3) p / 2)`` Gauss points
integrate it exactly; a plane patch (an affine map) makes it a polynomial of total degree
``k + 1`` with a constant area element. The area element ``|S_u × S_v|`` is polynomial only
along straight translational directions and on planes, so only there is a direction *exact*;
every other direction (rational, curved, or mapped from an analytic angle) gets at least
``RATIONAL_ORDER`` points and is checked by a second, higher rule. Along a trimming piece of
degree p_c on a plane the nested integrand has degree ``p_c (k+3) − 1`` (exact for polynomial
pieces); on a curved surface it is smooth but of high degree, and is checked.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from math import ceil

import numpy as np

from ..nurbs.bezier import bezier_patches_stacked
from ..nurbs.parammap import map_params
from ..nurbs.surface import affine_map
from .blocks import LineBlocks, TensorBlocks, concat_blocks, restrict_patches, to_local
from .cells import face_cells

# Gauss points per span for a rational (or curved, non-polynomial) direction. Measured: the
# second moments of 90° rational arcs reach round-off at 14-16 points per span.
RATIONAL_ORDER = 16
MAX_DEFAULT_ORDER = 24  # high-degree CAD surfaces: beyond this the a-posteriori check decides
MOMENT_DEGREE = 2  # highest monomial degree among the moments (second moments)
START_ORDER = 8  # trimming pieces first try this many points along the piece (most are short)


class BlockKind(Enum):
    TENSOR = "tensor"
    LINE = "line"


@dataclass(frozen=True, slots=True)
class Rule:
    """Gauss points in the two directions of a block (u, v for rectangles; along the piece and
    along the horizontal segments for line pieces) and whether each is exact."""

    a: int
    b: int
    exact: tuple[bool, bool] = (False, False)

    @property
    def is_exact(self) -> bool:
        return all(self.exact)

    def raised(self) -> "Rule":
        """The higher rule of the a-posteriori estimate (4 or a quarter more points, enough for
        the difference to bound the higher rule's error once convergence is geometric); an
        exact direction keeps its points."""
        a = self.a if self.exact[0] else self.a + max(4, self.a // 4)
        b = self.b if self.exact[1] else self.b + max(4, self.b // 4)
        return Rule(a, b, self.exact)


@dataclass(frozen=True, slots=True)
class BlockGroup:
    """Blocks of one kind, degree pair and rule, from any faces of the solid. ``escalate``: the
    rule a block moves to when its two rules disagree, before it is bisected (None: bisect)."""

    kind: BlockKind
    rule: Rule
    blocks: TensorBlocks | LineBlocks
    escalate: Rule | None = None


@dataclass(frozen=True, slots=True)
class SolidPlan:
    groups: tuple[BlockGroup, ...]
    n_faces: int
    n_cells: int = 0  # cells of trimmed faces that carry work (rectangles or pieces)
    notes: tuple[str, ...] = field(default=())


def _poly_order(total_degree: int) -> int:
    """Gauss points that integrate a polynomial of this degree exactly."""
    return max(1, ceil((total_degree + 1) / 2))


def tensor_rules(degrees: tuple[int, int], ctrl: np.ndarray, weights: np.ndarray,
                 rational_order: int = RATIONAL_ORDER, moment_degree: int = MOMENT_DEGREE) -> list[Rule]:
    """Rules for k surfaces of equal degrees and net shape: ctrl (k, nu, nv, 3), weights
    (k, nu, nv). Straight translational directions are exact (the moments are polynomial and
    the area element is constant along them)."""
    k3 = moment_degree + 3
    cap = max(MAX_DEFAULT_ORDER, rational_order)
    tol = 1e-14 * weights.max(axis=(1, 2))
    size = np.abs(ctrl).max(axis=(1, 2, 3))
    size = np.where(size > 0, size, 1.0)
    orders, exact = [], []
    for d, p in enumerate(degrees):
        rational = np.ptp(weights, axis=1 + d).max(axis=1) > tol
        n = _poly_order(k3 * p - 1)
        n_d = np.where(rational | (p >= 2), max(n, rational_order), n)
        orders.append(np.minimum(n_d, cap))
        if p == 1:
            c = ctrl if d == 1 else ctrl.transpose(0, 2, 1, 3)
            diff = c[:, :, 1:] - c[:, :, :-1]
            trans = np.abs(diff - diff[:, :1]).max(axis=(1, 2, 3)) <= 1e-14 * size
            exact.append(~rational & trans)
        else:
            exact.append(np.zeros(len(ctrl), bool))
    return [Rule(int(a), int(b), (bool(ea), bool(eb))) for a, b, ea, eb in zip(orders[0], orders[1], exact[0], exact[1])]


def plane_rule(moment_degree: int = MOMENT_DEGREE) -> Rule:
    """A plane patch: the moments are polynomials of total degree k + 1, the area constant."""
    n = _poly_order(moment_degree + 1)
    return Rule(n, n, (True, True))


def line_rule(tensor: Rule, plane: bool, curved: bool, piece_degree: int, rational_piece: bool,
              rational_order: int = RATIONAL_ORDER, moment_degree: int = MOMENT_DEGREE) -> Rule:
    """The rule of trimming pieces of one degree on a face whose rectangles take ``tensor``:
    ``plane`` an unmapped plane patch; ``curved`` its total degree (pu + pv) otherwise."""
    k3 = moment_degree + 3
    cap = max(MAX_DEFAULT_ORDER, rational_order)
    if plane:
        n = _poly_order(piece_degree * k3 - 1)
        if rational_piece:
            return Rule(max(n, rational_order), tensor.a, (False, tensor.exact[0]))
        return Rule(min(n, cap), tensor.a, (n <= cap, tensor.exact[0]))
    n = max(_poly_order(piece_degree * k3 * curved - 1), rational_order)
    return Rule(min(n, cap), tensor.a, (False, tensor.exact[0]))


def _signature(surface) -> tuple:
    return (surface.degree_u, surface.degree_v, surface.ctrl.shape, surface.knots_u.tobytes(), surface.knots_v.tobytes())


def _face_patches(faces):
    """Bezier patches of every face's surface, extracted by signature group: per face
    (pw (m, pu+1, pv+1, 4), breaks_u, breaks_v) and its tensor rule."""
    groups: dict[tuple, list[int]] = {}
    for f, face in enumerate(faces):  # bookkeeping over faces
        groups.setdefault(_signature(face.surface), []).append(f)
    out: list = [None] * len(faces)
    for ids in groups.values():
        s0 = faces[ids[0]].surface
        ctrl = np.stack([faces[f].surface.ctrl for f in ids])
        w = np.stack([faces[f].surface.weights for f in ids])
        net = np.concatenate([ctrl * w[..., None], w[..., None]], axis=3)
        pw, bu, bv = bezier_patches_stacked(s0.degree_u, s0.degree_v, s0.knots_u, s0.knots_v, net)
        rules = tensor_rules((s0.degree_u, s0.degree_v), ctrl, w)
        for i, f in enumerate(ids):
            out[f] = (pw[i], bu, bv, rules[i])
    return out


def _cell_maps(face, cells, k: np.ndarray, j: np.ndarray, bu: np.ndarray, bv: np.ndarray):
    """Patch index of cells (k, j) and their maps from trimming space to the patch's local
    parameters: (idx, umap (n, 5), vmap (n, 5)), see :class:`LineBlocks`."""
    out = []
    for d, (grid, br, cell) in enumerate(((cells.grid_u, bu, k), (cells.grid_v, bv, j))):
        m = face.param_map[d]
        mid = 0.5 * (grid[cell] + grid[cell + 1])
        nurbs = mid if m is None else m.forward(mid)[0]
        i = np.clip(np.searchsorted(br, nurbs, side="right") - 1, 0, br.size - 2)
        maps = np.empty((cell.size, 5))
        maps[:, :3] = map_params(m)
        maps[:, 3], maps[:, 4] = br[i], br[i + 1]
        out.append((i, maps))
    (iu, umap), (iv, vmap) = out
    return iu * (bv.size - 1) + iv, umap, vmap


def build_plan(solid, *, polynomial: bool, gauss_points: int | None = None) -> SolidPlan:
    """Blocks of every face of ``solid`` with their rules.

    ``polynomial``: the integrand belongs to the moments' family (monomials of degree ≤ 2 times
    the normal or the area element), so the exactness claims hold; otherwise every direction is
    checked. ``gauss_points`` forces that rule everywhere (the paper's fixed rule)."""
    faces = solid.faces
    patches = _face_patches(faces)
    parts: dict[tuple, list] = {}
    n_cells = 0

    def rule_for(r: Rule) -> Rule:
        if gauss_points:
            return Rule(gauss_points, gauss_points)
        return r if polynomial else Rule(r.a, r.b)

    for f, face in enumerate(faces):  # bookkeeping over faces: each gives a few block arrays
        pw, bu, bv, trule = patches[f]
        plane = face.param_map == (None, None) and affine_map(face.surface) is not None
        if plane:
            trule = plane_rule()
        mapped = tuple(m is not None for m in face.param_map)
        trule = Rule(trule.a, trule.b, (trule.exact[0] and not mapped[0], trule.exact[1] and not mapped[1]))
        sign = face.sign
        pu, pv = pw.shape[1] - 1, pw.shape[2] - 1
        if not face.is_trimmed:
            m = pw.shape[0]
            tb = TensorBlocks(pw, np.full(m, f), np.full(m, sign), np.ones(m), np.zeros(m, int), np.zeros(m, bool))
            parts.setdefault((BlockKind.TENSOR, pu, pv, rule_for(trule)), []).append(tb)
            continue
        cells = face_cells(face)
        used = np.concatenate([cells.rect_cell] + [lp.cell for lp in cells.lines])
        n_cells += np.unique(used[:, 0] * cells.grid_v.size + used[:, 1]).size
        if cells.rects.shape[0]:
            k, j = cells.rect_cell.T
            idx, umap, vmap = _cell_maps(face, cells, k, j, bu, bv)
            m = idx.size
            box = np.column_stack([to_local(cells.rects[:, 0], umap)[0], to_local(cells.rects[:, 1], umap)[0],
                                   to_local(cells.rects[:, 2], vmap)[0], to_local(cells.rects[:, 3], vmap)[0]])
            tb = TensorBlocks(restrict_patches(pw[idx], box), np.full(m, f), np.full(m, sign), cells.rect_weight,
                              np.zeros(m, int), cells.rect_gap)
            parts.setdefault((BlockKind.TENSOR, pu, pv, rule_for(trule)), []).append(tb)
        for lp in cells.lines:
            k, j = lp.cell.T
            idx, umap, vmap = _cell_maps(face, cells, k, j, bu, bv)
            left = to_local(cells.grid_u[k], umap)[0]
            w = lp.pw[..., 2]
            rational = np.ptp(w, axis=1) > 1e-14 * w.max(axis=1)
            p_c = lp.pw.shape[1] - 1
            for rat in (False, True):
                sel = rational == rat
                if not np.any(sel):
                    continue
                rule = line_rule(trule, plane, pu + pv, p_c, rat)
                mm = int(sel.sum())
                lb = LineBlocks(pw[idx[sel]], np.full(mm, f), np.full(mm, sign), lp.pw[sel], lp.t[sel], left[sel],
                                umap[sel], vmap[sel], np.zeros(mm, int), np.ones(mm, int), lp.gap[sel])
                parts.setdefault((BlockKind.LINE, pu, pv, p_c, rule_for(rule)), []).append(lb)
    groups = []
    for key, items in parts.items():
        rule, blocks = key[-1], concat_blocks(items)
        if key[0] is BlockKind.LINE and not rule.exact[0] and rule.a > START_ORDER and not gauss_points:
            groups.append(BlockGroup(key[0], Rule(START_ORDER, rule.b, rule.exact), blocks, escalate=rule))
        else:
            groups.append(BlockGroup(key[0], rule, blocks))
    groups = tuple(groups)
    return SolidPlan(groups, len(faces), n_cells)
