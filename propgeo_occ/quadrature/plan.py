"""A solid's quadrature plan: every face as tensor and line blocks (:mod:`.blocks`), with the
rules chosen from the integrand's degree, stacked by (kind, degrees, rule) across faces.

Rules. For a moment of degree k the integrand ``x^k (x · (S_u × S_v))`` has degree
``(k+3) p − 1`` in a polynomial direction of degree p, so ``ceil((k+3) p / 2)`` Gauss points
integrate it exactly; a plane patch (an affine map) makes it a polynomial of total degree
``k + 1`` with a constant area element. The area element ``|S_u × S_v|`` is polynomial only
along straight translational directions and on planes, so only there is a direction *exact*;
every other direction (rational, curved, or mapped from an analytic angle) gets at least
``TOL.rational_order`` points and is checked by a second, higher rule. Along a trimming piece of
degree p_c on a plane the nested integrand has degree ``p_c (k+3) − 1`` (exact for polynomial
pieces); on a curved surface it is smooth but of high degree, and is checked.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple
from enum import Enum
from math import ceil

import numpy as np

from ..nurbs.bezier import bezier_patches_stacked
from ..nurbs.parammap import forward_many, map_params
from .blocks import LineBlocks, TensorBlocks, concat_blocks, restrict, restrict_patches, to_local
from .cells import solid_cells
from ..settings import TOL

# Gauss points per span for a rational (or curved, non-polynomial) direction. Measured: the
# second moments of 90° rational arcs reach round-off at 14-16 points per span.
MOMENT_DEGREE = 2  # highest monomial degree among the moments (second moments)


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
    """Every face's blocks, and the faces' surfaces as stacked Bezier patches (for evaluating
    points of any face at scattered parameters: :func:`face_points`)."""

    groups: tuple[BlockGroup, ...]
    n_faces: int
    surfaces: tuple["_SurfaceGroup", ...] = ()
    where: np.ndarray | None = None  # (n_faces, 2) surface group and index in it
    maps: np.ndarray | None = None  # (n_faces, 2, 3) the faces' angle maps (map_params rows)


def _poly_order(total_degree: int) -> int:
    """Gauss points that integrate a polynomial of this degree exactly."""
    return max(1, ceil((total_degree + 1) / 2))


def tensor_rules(degrees: tuple[int, int], ctrl: np.ndarray, weights: np.ndarray,
                 rational_order: int = TOL.rational_order, moment_degree: int = MOMENT_DEGREE) -> np.ndarray:
    """Rules for k surfaces of equal degrees and net shape: ctrl (k, nu, nv, 3), weights
    (k, nu, nv) → (k, 4) int rows ``(a, b, exact_u, exact_v)`` (:func:`as_rule`). Straight
    translational directions are exact (the moments are polynomial and the area element is
    constant along them)."""
    k3 = moment_degree + 3
    cap = max(TOL.max_order, rational_order)
    k = len(ctrl)
    tol = 1e-14 * weights.reshape(k, -1).max(axis=1)
    size = np.abs(ctrl.reshape(k, -1)).max(axis=1)
    size = np.where(size > 0, size, 1.0)
    out = np.zeros((k, 4), int)
    for d, p in enumerate(degrees):
        rational = (weights.max(axis=1 + d) - weights.min(axis=1 + d)).max(axis=1) > tol
        n = _poly_order(k3 * p - 1)
        out[:, d] = min(max(n, rational_order) if p >= 2 else n, cap)
        if p == 1:
            out[rational, d] = min(max(n, rational_order), cap)
            c = ctrl if d == 1 else ctrl.transpose(0, 2, 1, 3)
            diff = c[:, :, 1:] - c[:, :, :-1]
            trans = np.abs(diff - diff[:, :1]).reshape(k, -1).max(axis=1) <= 1e-14 * size
            out[:, 2 + d] = ~rational & trans
    return out


def _unique_rows(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distinct rows of a small non-negative int array and the inverse index (one int key per
    row: np.unique(axis=0) is slow on small arrays)."""
    if rows.shape[0] == 0:
        return rows, np.zeros(0, int)
    rows = rows.astype(np.int64)
    base = int(rows.max()) + 1
    key = rows @ (base ** np.arange(rows.shape[1], dtype=np.int64))
    _, first, inv = np.unique(key, return_index=True, return_inverse=True)
    return rows[first], inv.ravel()


def as_rule(row) -> Rule:
    """A :class:`Rule` from a row ``(a, b, exact_a, exact_b)``."""
    return Rule(int(row[0]), int(row[1]), (bool(row[2]), bool(row[3])))


def plane_rule(moment_degree: int = MOMENT_DEGREE) -> Rule:
    """A plane patch: the moments are polynomials of total degree k + 1, the area constant."""
    n = _poly_order(moment_degree + 1)
    return Rule(n, n, (True, True))


def line_rule(tensor: Rule, plane: bool, curved: bool, piece_degree: int, rational_piece: bool,
              rational_order: int = TOL.rational_order, moment_degree: int = MOMENT_DEGREE) -> Rule:
    """The rule of trimming pieces of one degree on a face whose rectangles take ``tensor``:
    ``plane`` an unmapped plane patch; ``curved`` its total degree (pu + pv) otherwise."""
    k3 = moment_degree + 3
    cap = max(TOL.max_order, rational_order)
    if plane:
        n = _poly_order(piece_degree * k3 - 1)
        if rational_piece:
            return Rule(max(n, rational_order), tensor.a, (False, tensor.exact[0]))
        return Rule(min(n, cap), tensor.a, (n <= cap, tensor.exact[0]))
    n = max(_poly_order(piece_degree * k3 * curved - 1), rational_order)
    return Rule(min(n, cap), tensor.a, (False, tensor.exact[0]))


def _signature(surface) -> tuple:
    return (surface.degree_u, surface.degree_v, surface.ctrl.shape, surface.knots_u.tobytes(), surface.knots_v.tobytes())


def _planes(ctrl: np.ndarray, weights: np.ndarray, rtol: float = 1e-14) -> np.ndarray:
    """Which of k bilinear surfaces (k, 2, 2, 3) are plane patches (parallelograms, equal
    weights): their maps are affine (see :func:`~propgeo_occ.nurbs.surface.affine_map`)."""
    if ctrl.shape[1:3] != (2, 2):
        return np.zeros(len(ctrl), bool)
    skew = np.linalg.norm(ctrl[:, 1, 1] - ctrl[:, 1, 0] - ctrl[:, 0, 1] + ctrl[:, 0, 0], axis=1)
    diag = np.linalg.norm(ctrl[:, 1, 1] - ctrl[:, 0, 0], axis=1)
    flat = np.ptp(weights.reshape(len(ctrl), -1), axis=1) <= 1e-14 * weights.reshape(len(ctrl), -1).max(axis=1)
    return (skew <= rtol * diag) & flat


@dataclass(slots=True)
class _SurfaceGroup:
    """Faces whose surfaces share degrees, net shape and knots, extracted together."""

    ids: np.ndarray  # face indices
    pw: np.ndarray  # (k, m, pu+1, pv+1, 4)
    bu: np.ndarray
    bv: np.ndarray
    rules: np.ndarray  # (k, 4) rows (a, b, exact_u, exact_v) of the rectangles' rule
    plane: np.ndarray  # (k,) unmapped plane patches


def _surface_groups(faces, mapped: np.ndarray) -> list[_SurfaceGroup]:
    groups: dict[tuple, list[int]] = {}
    for f, face in enumerate(faces):  # bookkeeping over faces
        groups.setdefault(_signature(face.surface), []).append(f)
    out = []
    plane_row = np.array([*(lambda r: (r.a, r.b, *r.exact))(plane_rule())])
    for members in groups.values():
        s0 = faces[members[0]].surface
        ctrl = np.stack([faces[f].surface.ctrl for f in members])
        w = np.stack([faces[f].surface.weights for f in members])
        net = np.concatenate([ctrl * w[..., None], w[..., None]], axis=3)
        pw, bu, bv = bezier_patches_stacked(s0.degree_u, s0.degree_v, s0.knots_u, s0.knots_v, net)
        ids = np.array(members)
        rules = tensor_rules((s0.degree_u, s0.degree_v), ctrl, w)
        rules[:, 2:] &= ~mapped[ids]  # an angle map makes a direction inexact
        plane = _planes(ctrl, w) & ~mapped[ids].any(axis=1)
        rules[plane] = plane_row
        out.append(_SurfaceGroup(ids, pw, bu, bv, rules, plane))
    return out


def _item_maps(maps: np.ndarray, box: np.ndarray, bu: np.ndarray, bv: np.ndarray):
    """Patch (iu, iv) of items whose cells are ``box`` (n, 4) in trimming space, and their maps
    to the patch's local parameters: ((iu, iv), umap (n, 5), vmap (n, 5)), see
    :class:`LineBlocks`. ``maps`` (n, 2, 3) the faces' angle maps."""
    out = []
    for d, br in enumerate((bu, bv)):
        mid = 0.5 * (box[:, 2 * d] + box[:, 2 * d + 1])
        nurbs = forward_many(mid, maps[:, d, 0], maps[:, d, 1], maps[:, d, 2])[0]
        i = np.clip(np.searchsorted(br, nurbs, side="right") - 1, 0, br.size - 2)
        m = np.empty((mid.size, 5))
        m[:, :3] = maps[:, d]
        m[:, 3], m[:, 4] = br[i], br[i + 1]
        out.append((i, m))
    (iu, umap), (iv, vmap) = out
    return iu, iv, umap, vmap


def _rect_blocks(cells, sel, tids, sg: _SurfaceGroup, where, maps, sign, parts: dict, rule_for) -> None:
    """Tensor blocks of the rectangles ``sel`` (all on faces of surface group ``sg``): each
    patch restricted to its rectangle, grouped by rule."""
    f = tids[cells.rect_face[sel]]
    iu, iv, umap, vmap = _item_maps(maps[f], cells.rect_cell_box[sel], sg.bu, sg.bv)
    pw = sg.pw[where[f, 1], iu * (sg.bv.size - 1) + iv]
    pu, pv = pw.shape[1] - 1, pw.shape[2] - 1
    r = cells.rects[sel]
    local = np.column_stack([to_local(r[:, 0], umap)[0], to_local(r[:, 1], umap)[0],
                             to_local(r[:, 2], vmap)[0], to_local(r[:, 3], vmap)[0]])
    # the rectangles in the surface's own NURBS parameters (the patch's interval, linearly)
    lo_u, du, lo_v, dv = umap[:, 3], umap[:, 4] - umap[:, 3], vmap[:, 3], vmap[:, 4] - vmap[:, 3]
    box = np.column_stack([lo_u + local[:, 0] * du, lo_u + local[:, 1] * du, lo_v + local[:, 2] * dv, lo_v + local[:, 3] * dv])
    rows, inv = _unique_rows(sg.rules[where[f, 1]])
    for ri, row in enumerate(rows):
        s = inv == ri
        tb = TensorBlocks(restrict_patches(pw[s], local[s]), f[s], sign[f[s]], cells.rect_weight[sel][s],
                          np.zeros(int(s.sum()), int), cells.rect_gap[sel][s], box[s])
        parts.setdefault(GroupKey(BlockKind.TENSOR, pu, pv, rule_for(as_rule(row))), []).append(tb)


def _line_blocks(lp, sel, tids, sg: _SurfaceGroup, where, maps, sign, parts: dict, rule_for) -> None:
    """Line blocks of the pieces ``sel`` of ``lp`` (all on faces of surface group ``sg``): each
    piece restricted to its part in the cell, grouped by (plane, rationality, rule)."""
    f = tids[lp.face[sel]]
    iu, iv, umap, vmap = _item_maps(maps[f], lp.cell_box[sel], sg.bu, sg.bv)
    pw = sg.pw[where[f, 1], iu * (sg.bv.size - 1) + iv]
    pu, pv = pw.shape[1] - 1, pw.shape[2] - 1
    t = lp.t[sel]
    piece = restrict(lp.pw[sel].transpose(2, 1, 0), t[:, 0], t[:, 1]).transpose(2, 1, 0)
    w = piece[..., 2]
    rational = np.ptp(w, axis=1) > 1e-14 * w.max(axis=1)
    plane = sg.plane[where[f, 1]]
    left = to_local(lp.cell_box[sel, 0], umap)[0]
    p_c = piece.shape[1] - 1
    rows, inv = _unique_rows(np.column_stack([sg.rules[where[f, 1]], plane, rational]))
    for ri, row in enumerate(rows):
        s = inv == ri
        on_plane, rat = bool(row[4]), bool(row[5])
        rule = line_rule(as_rule(row[:4]), on_plane, pu + pv, p_c, rat)
        mm = int(s.sum())
        lb = LineBlocks(pw[s], f[s], sign[f[s]], piece[s], left[s], umap[s], vmap[s],
                        np.zeros(mm, int), np.ones(mm, int), lp.gap[sel][s])
        parts.setdefault(GroupKey(BlockKind.LINE, pu, pv, rule_for(rule), p_c, on_plane), []).append(lb)


class GroupKey(NamedTuple):
    """What the blocks of one group share: their kind, the surface degrees, the rule, and for
    line blocks the trimming curve's degree and whether the surface is a plane."""

    kind: BlockKind
    pu: int
    pv: int
    rule: Rule
    p_curve: int = 0
    on_plane: bool = False


def build_plan(solid, *, polynomial: bool, gauss_points: int | None = None) -> SolidPlan:
    """Blocks of every face of ``solid`` with their rules, built for all faces at once.

    ``polynomial``: the integrand belongs to the moments' family (monomials of degree ≤ 2 times
    the normal or the area element), so the exactness claims hold; otherwise every direction is
    checked. ``gauss_points`` forces that rule everywhere (the paper's fixed rule)."""
    faces = solid.faces
    n = len(faces)
    maps = np.array([[map_params(m) for m in f.param_map] for f in faces]).reshape(n, 2, 3)
    sgroups = _surface_groups(faces, maps[:, :, 2] > 0)
    parts: dict[GroupKey, list] = {}

    def rule_for(r: Rule) -> Rule:
        if gauss_points:
            return Rule(gauss_points, gauss_points)
        return r if polynomial else Rule(r.a, r.b)

    sign = np.array([f.sign for f in faces])
    trimmed = np.array([f.is_trimmed for f in faces])
    where = np.empty((n, 2), int)  # (surface group, index in it) of every face
    for g, sg in enumerate(sgroups):
        where[sg.ids, 0], where[sg.ids, 1] = g, np.arange(sg.ids.size)
    for sg in sgroups:  # untrimmed faces: all their patches, by rule
        pu, pv = sg.pw.shape[2] - 1, sg.pw.shape[3] - 1
        local = np.flatnonzero(~trimmed[sg.ids])
        rows, inv = _unique_rows(sg.rules[local])
        for r, row in enumerate(rows):
            rule, sel = as_rule(row), local[inv == r]
            m = sg.pw.shape[1]
            f = np.repeat(sg.ids[sel], m)
            iu, iv = np.divmod(np.arange(m), sg.bv.size - 1)  # patch j of a face: span (iu, iv)
            box = np.tile(np.column_stack([sg.bu[iu], sg.bu[iu + 1], sg.bv[iv], sg.bv[iv + 1]]), (sel.size, 1))
            tb = TensorBlocks(sg.pw[sel].reshape(-1, *sg.pw.shape[2:]), f, sign[f], np.ones(f.size), np.zeros(f.size, int),
                              np.zeros(f.size, int), box)
            parts.setdefault(GroupKey(BlockKind.TENSOR, pu, pv, rule_for(rule)), []).append(tb)
    tids = np.flatnonzero(trimmed)
    if tids.size:
        knots = []
        for t in tids:  # over trimmed faces: their knot lines in trimming space
            sg = sgroups[where[t, 0]]
            inner = [sg.bu[1:-1], sg.bv[1:-1]]
            knots.append(tuple(k if m is None else m.inverse(k) for k, m in zip(inner, faces[t].param_map)))
        cells = solid_cells([faces[t] for t in tids], knots)
        for g, sg in enumerate(sgroups):  # items of the faces of each surface group, vectorised
            on = where[tids[cells.rect_face], 0] == g
            if np.any(on):
                _rect_blocks(cells, np.flatnonzero(on), tids, sg, where, maps, sign, parts, rule_for)
            for lp in cells.lines:
                on = where[tids[lp.face], 0] == g
                if np.any(on):
                    _line_blocks(lp, np.flatnonzero(on), tids, sg, where, maps, sign, parts, rule_for)
    groups = []
    for gkey, members in parts.items():
        grule, blocks = gkey.rule, concat_blocks(members) if len(members) > 1 else members[0]
        curved = gkey.kind is BlockKind.LINE and not gkey.on_plane  # pieces on planes take their own order
        if curved and not grule.exact[0] and grule.a > TOL.start_order and not gauss_points:
            groups.append(BlockGroup(gkey.kind, Rule(TOL.start_order, grule.b, grule.exact), blocks, escalate=grule))
        else:
            groups.append(BlockGroup(gkey.kind, grule, blocks))
    return SolidPlan(tuple(groups), n, tuple(sgroups), where, maps)


@dataclass(frozen=True, slots=True)
class PatchIndex:
    """Every face's Bezier patches stacked by degree pair (not by surface signature: evaluating
    scattered points needs only the degrees), with each face's breakpoints found by one sorted
    search: ``stacks[(pu, pv)]`` is (k, pu+1, pv+1, 4); per face ``degrees`` its pair, ``first``
    the index of its first patch in that stack, and the breakpoints ``bu``/``bv`` concatenated
    (``bu_start``/``bv_start`` offsets) with the search keys ``2 f + normalised value``."""

    stacks: dict
    degrees: np.ndarray  # (n, 2)
    first: np.ndarray  # (n,)
    bu: np.ndarray
    bv: np.ndarray
    bu_start: np.ndarray
    bv_start: np.ndarray
    bu_key: np.ndarray
    bv_key: np.ndarray
    maps: np.ndarray


def patch_index(plan: SolidPlan) -> PatchIndex:
    n = plan.n_faces
    degrees = np.zeros((n, 2), int)
    first = np.zeros(n, int)
    bus, bvs = [None] * n, [None] * n
    parts: dict[tuple, list] = {}
    count: dict[tuple, int] = {}
    for sg in plan.surfaces:  # over surface groups: bookkeeping
        k, m = sg.pw.shape[:2]
        key = (sg.pw.shape[2] - 1, sg.pw.shape[3] - 1)
        base = count.get(key, 0)
        parts.setdefault(key, []).append(sg.pw.reshape(k * m, *sg.pw.shape[2:]))
        count[key] = base + k * m
        degrees[sg.ids] = key
        first[sg.ids] = base + m * np.arange(k)
        for f in sg.ids:
            bus[f], bvs[f] = sg.bu, sg.bv
    stacks = {k: np.concatenate(v) for k, v in parts.items()}

    def concat(bs):
        start = np.concatenate([[0], np.cumsum([b.size for b in bs])])
        allb = np.concatenate(bs)
        f = np.repeat(np.arange(n), [b.size for b in bs])
        lo = np.array([b[0] for b in bs])
        w = np.array([b[-1] - b[0] for b in bs])
        w = np.where(w > 0, w, 1.0)
        return allb, start, 2.0 * f + (allb - lo[f]) / w[f]

    bu, bu_start, bu_key = concat(bus)
    bv, bv_start, bv_key = concat(bvs)
    assert plan.maps is not None  # every plan from build_plan has them
    return PatchIndex(stacks, degrees, first, bu, bv, bu_start, bv_start, bu_key, bv_key, plan.maps)


def _span(x, face, b, start, key):
    lo = b[start[face]]
    w = b[start[face + 1] - 1] - lo
    w = np.where(w > 0, w, 1.0)
    i = np.searchsorted(key, 2.0 * face + (x - lo) / w, side="right") - 1
    return np.clip(i, start[face], start[face + 1] - 2)


def face_points(index: PatchIndex, face: np.ndarray, u: np.ndarray, v: np.ndarray):
    """Points and derivatives of the faces ``face`` (m,) at trimming-space parameters (u, v)
    (m,): x, x_u, x_v (m, 3) each, with the angle maps' chain rule (derivatives with respect
    to the trimming parameters), each evaluated on its own Bezier patch (:func:`patch_index`)."""
    from ..nurbs.kernels import patch_points

    m = face.size
    x, xu, xv = np.empty((m, 3)), np.empty((m, 3)), np.empty((m, 3))
    mp = index.maps[face]
    ident = np.ones_like(u)
    su, dsu = forward_many(u, mp[:, 0, 0], mp[:, 0, 1], mp[:, 0, 2]) if np.any(mp[:, 0, 2]) else (u, ident)
    sv, dsv = forward_many(v, mp[:, 1, 0], mp[:, 1, 1], mp[:, 1, 2]) if np.any(mp[:, 1, 2]) else (v, ident)
    iu = _span(su, face, index.bu, index.bu_start, index.bu_key)
    iv = _span(sv, face, index.bv, index.bv_start, index.bv_key)
    hu, hv = index.bu[iu + 1] - index.bu[iu], index.bv[iv + 1] - index.bv[iv]
    a, b = (su - index.bu[iu]) / hu, (sv - index.bv[iv]) / hv
    nbv = index.bv_start[face + 1] - index.bv_start[face] - 1
    patch = index.first[face] + (iu - index.bu_start[face]) * nbv + (iv - index.bv_start[face])
    deg = index.degrees[face]
    for key, stack in index.stacks.items():  # over degree pairs; every point of a pair at once
        sel = np.flatnonzero((deg[:, 0] == key[0]) & (deg[:, 1] == key[1]))
        if not sel.size:
            continue
        h, ha, hb = patch_points(stack, patch[sel], a[sel], b[sel])
        w = h[:, 3:]
        p = h[:, :3] / w
        x[sel] = p
        xu[sel] = (ha[:, :3] - p * ha[:, 3:]) / w * (dsu[sel] / hu[sel])[:, None]
        xv[sel] = (hb[:, :3] - p * hb[:, 3:]) / w * (dsv[sel] / hv[sel])[:, None]
    return x, xu, xv
