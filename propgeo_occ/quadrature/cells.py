"""A trimmed face cut into the cells of its surface, in the trimming loops' (u, v) space.

The surface's knot lines cut the face's region D into cells, each on one Bezier patch. Let
κ_0 < … < κ_K be the vertical grid lines (the loops' box and the interior u-knots between) and
``G_k(u, v) = ∫_{κ_k}^{u} g(s, v) ds`` the integrand's antiderivative along u from the left edge
of strip ``S_k = [κ_k, κ_{k+1}]``. Green's theorem on D ∩ S_k gives

    ∫_{D ∩ S_k} g du dv = Σ_{trim pieces in S_k} ∫ G_k(q(τ)) v'(τ) dτ
                          + ∫ w_{k+1}(v) G_k(κ_{k+1}, v) dv,

with ``w_{k+1}(v)`` the winding number of the loops just left of the line ``u = κ_{k+1}`` (the
left edge contributes nothing: G_k vanishes there). Every horizontal line from κ_k stays inside
one strip and one row, so on one patch, where the integrand is smooth.

* The second term is a sum of **rectangles** ``[κ_k, κ_{k+1}] × [a, b]`` weighted by w: whole
  cells where the line runs inside the region (the inside cells), part cells where a loop
  crosses the line. They are integrated by the tensor Gauss grid of their patch.
* A trimming piece that is a **vertical** segment u = c contributes ``∫ G_k(c, v) dv``: a
  rectangle ``[κ_k, c] × [v0, v1]`` with the sign of its direction. A **horizontal** piece
  contributes nothing (v' = 0). A piece lying **along** a vertical grid line is counted by the
  rectangle of the strip on its left (or vanishes, for the strip on its right).
* Every other piece is a **line piece**: Gauss points along the piece, each with Gauss points on
  the horizontal segment from κ_k to it.

The winding numbers along each vertical line come from the loops' own connectivity, exactly:
every piece is given a position (strip k ↦ 2k + 1, along line m ↦ 2m) and each junction between
consecutive pieces that changes position crosses the lines in between, with the sign of the
direction. No point-in-region test and no tolerance on the region's topology are needed, and a
loop that touches a knot line, runs along one, or lies in one cell is an ordinary case.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from ..nurbs.bezier import bernstein, bernstein_roots, bezier_segments_stacked, split_intervals

ON_LINE_RTOL = 1e-12  # a piece within this (times the loops' box) of a line lies along it


class CellStatus(IntEnum):
    """Where a cell lies with respect to the face's region."""

    OUTSIDE = 0
    INSIDE = 1
    CUT = 2


@dataclass(frozen=True, slots=True)
class LinePieces:
    """Trimming pieces of one Bezier degree that need the nested rule.

    pw : (m, p+1, 3) homogeneous control (w u, w v, w) of the Bezier piece
    t : (m, 2) the sub-interval of the piece's [0, 1] parameter lying in one cell
    cell : (m, 2) int, the (strip, row) of the cell
    gap : (m,) bool, the piece closes a gap between two curves (not the file's own boundary)
    """

    pw: np.ndarray
    t: np.ndarray
    cell: np.ndarray
    gap: np.ndarray


@dataclass(frozen=True, slots=True)
class FaceCells:
    """A trimmed face's region as rectangles and line pieces on its cells.

    grid_u, grid_v : the grid lines in the trimming space (the loops' box and the knot lines in it)
    rects : (n, 4) ``[u0, u1, v0, v1]``; rect_weight (n,) their winding weights; rect_cell (n, 2);
        rect_gap (n,) from a piece that closes a gap
    lines : line pieces, one entry per Bezier degree
    widest_gap : the widest gap between consecutive curves of a loop (closed by a straight piece)
    """

    grid_u: np.ndarray
    grid_v: np.ndarray
    rects: np.ndarray
    rect_weight: np.ndarray
    rect_cell: np.ndarray
    rect_gap: np.ndarray
    lines: tuple[LinePieces, ...]
    widest_gap: float = 0.0

    def cell_status(self) -> np.ndarray:
        """(strips, rows) :class:`CellStatus` of every cell: INSIDE when a whole-cell rectangle of
        weight 1 and nothing else lies on it, CUT when pieces or part rectangles do."""
        shape = (self.grid_u.size - 1, self.grid_v.size - 1)
        status = np.full(shape, CellStatus.OUTSIDE, dtype=int)
        if self.rects.size:
            k, j = self.rect_cell.T
            whole = ((self.rects[:, 0] == self.grid_u[k]) & (self.rects[:, 1] == self.grid_u[k + 1])
                     & (self.rects[:, 2] == self.grid_v[j]) & (self.rects[:, 3] == self.grid_v[j + 1]))
            inside = whole & (self.rect_weight == 1)
            status[k[inside], j[inside]] = CellStatus.INSIDE
            status[k[~inside], j[~inside]] = CellStatus.CUT
            # two rectangles on one cell (a whole one and another) make it cut
            cells, counts = np.unique(k * shape[1] + j, return_counts=True)
            multi = cells[counts > 1]
            status[multi // shape[1], multi % shape[1]] = CellStatus.CUT
        for lp in self.lines:
            status[lp.cell[:, 0], lp.cell[:, 1]] = CellStatus.CUT
        return status


def piece_crossings(pw: np.ndarray, knots_u: np.ndarray, knots_v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Where rational Bezier pieces pw (m, p+1, 3) of 2D curves cross the lines u = κ and v = κ:
    (piece index, local parameter) of every crossing, exact (roots of ``u·w − κ w`` in
    Bernstein form), for all pieces and lines at once. Tangential touches need no split."""
    rows_out, t_out = [np.zeros(0, int)], [np.zeros(0)]
    for axis, levels in ((0, knots_u), (1, knots_v)):
        if levels.size == 0:
            continue
        coord = pw[..., axis] / pw[..., 2]
        lo, hi = coord.min(axis=1), coord.max(axis=1)
        i, k = np.nonzero((lo[:, None] < levels[None, :]) & (levels[None, :] < hi[:, None]))
        if i.size == 0:
            continue
        rows, t = bernstein_roots(pw[i, :, axis] - levels[k, None] * pw[i, :, 2])
        rows_out.append(i[rows])
        t_out.append(t)
    return np.concatenate(rows_out), np.concatenate(t_out)


def trim_pieces(loops) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """The loops' rational Bezier pieces, by degree: {p: (pw (m, p+1, 3), order (m, 3) int)}
    where ``order`` is (loop, 2 × curve position in the loop, piece position in the curve).
    Curves sharing degree and knot vector are extracted together (one knot-insertion pass)."""
    same: dict[tuple, list] = {}
    for li, loop in enumerate(loops):
        for ci, c in enumerate(loop):  # bookkeeping over trimming curves; extraction below, by group
            same.setdefault((c.degree, c.ctrl.shape[0], c.knots.tobytes()), []).append((li, ci, c))
    by_degree: dict[int, list] = {}
    for (p, _, _), items in same.items():
        curves = [c for _, _, c in items]
        w = np.stack([c.weights for c in curves])[..., None]
        hom = np.concatenate([np.stack([c.ctrl for c in curves]) * w, w], axis=2)
        pw, _ = bezier_segments_stacked(p, curves[0].knots, hom)  # (k, m, p+1, 3)
        k, m = pw.shape[:2]
        order = np.empty((k, m, 3), int)
        order[:, :, 0] = np.array([li for li, _, _ in items])[:, None]
        order[:, :, 1] = 2 * np.array([ci for _, ci, _ in items])[:, None]
        order[:, :, 2] = np.arange(m)[None, :]
        by_degree.setdefault(p, []).append((pw.reshape(k * m, p + 1, 3), order.reshape(k * m, 3)))
    return {p: (np.concatenate([a for a, _ in v]), np.concatenate([b for _, b in v])) for p, v in by_degree.items()}


def close_gaps(groups: dict, tol: float) -> tuple[dict, float]:
    """Where a curve of a loop ends more than ``tol`` from where the next one starts (files
    whose p-curves meet only within their tolerance), a straight piece closes the gap, so that
    every loop is closed and the result does not depend on where the integration starts.
    Returns the groups and the largest gap."""
    pw = np.concatenate([g[0][:, [0, -1]] for g in groups.values()])  # first and last control
    order = np.concatenate([g[1] for g in groups.values()])
    seq = np.lexsort((order[:, 2], order[:, 1], order[:, 0]))
    ends = pw[seq, :, :2] / pw[seq, :, 2:]
    loop = order[seq, 0]
    nxt = _next_in_loop(loop)
    gap = np.linalg.norm(ends[nxt, 0] - ends[:, 1], axis=1)
    widest = float(gap.max()) if gap.size else 0.0
    open_ = np.flatnonzero(gap > tol)
    if open_.size == 0:
        return groups, widest
    seg = np.ones((open_.size, 2, 3))
    seg[:, 0, :2], seg[:, 1, :2] = ends[open_, 1], ends[nxt[open_], 0]
    key = order[seq][open_].copy()
    key[:, 1] += 1  # between curve c and the next
    key[:, 2] = 0
    out = dict(groups)
    if 1 in out:
        out[1] = (np.concatenate([out[1][0], seg]), np.concatenate([out[1][1], key]))
    else:
        out[1] = (seg, key)
    return out, widest


def _next_in_loop(loop: np.ndarray) -> np.ndarray:
    """Index of the next piece in its (cyclic) loop, for pieces sorted in loop order."""
    n = loop.size
    change = np.concatenate([[True], loop[1:] != loop[:-1]])
    start = np.flatnonzero(change)[np.cumsum(change) - 1]
    last = np.append(change[1:], True)
    return np.where(last, start, np.arange(n) + 1)


def _grid(lo: float, hi: float, knots: np.ndarray, tol: float) -> np.ndarray:
    inner = knots[(knots > lo + tol) & (knots < hi - tol)]
    return np.concatenate([[lo], np.unique(inner), [hi]])


def _crossed_lines(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Junctions from position a to position b (strip k ↦ 2k+1, line m ↦ 2m): the index of each
    junction repeated once per vertical line m whose left side it crosses (the marker 2m − ½
    lies between a and b), the line, and the sign (+1 moving towards +u)."""
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    first = np.floor((lo + 0.5) / 2).astype(int) + 1  # smallest m with 2m − ½ > lo
    last = np.floor((hi + 0.5) / 2).astype(int)  # largest m with 2m − ½ < hi
    count = np.maximum(last - first + 1, 0)
    idx = np.repeat(np.arange(a.size), count)
    offset = np.arange(idx.size) - np.repeat(np.cumsum(count) - count, count)
    return idx, first[idx] + offset, np.where(b > a, 1, -1)[idx]


def face_cells(face, rtol: float = ON_LINE_RTOL) -> FaceCells:
    """The cell decomposition of a trimmed face (see the module docstring).

    All pieces of all loops are handled at once: their positions, the winding numbers along
    every vertical grid line and the rectangles come from a few sorts and cumulative sums.
    """
    groups = trim_pieces(face.loops)
    ctrl = np.concatenate([(pw[..., :2] / pw[..., 2:]).reshape(-1, 2) for pw, _ in groups.values()])
    (u0, v0), (u1, v1) = ctrl.min(axis=0), ctrl.max(axis=0)
    tol = rtol * max(u1 - u0, v1 - v0, np.abs(ctrl).max())
    groups, widest_gap = close_gaps(groups, tol)
    groups = [groups[p] for p in sorted(groups)]
    ku, kv = face.trim_knots()
    gu, gv = _grid(u0, u1, np.asarray(ku, float), tol), _grid(v0, v1, np.asarray(kv, float), tol)
    n_strips, n_rows = gu.size - 1, gv.size - 1

    # Pieces split where they cross interior grid lines; each sub-piece sampled at enough points
    # to decide exactly whether it is straight (a rational function of degree p that takes one
    # value at p + 2 points is constant).
    subs = []
    for g, (pw, order) in enumerate(groups):
        p = pw.shape[1] - 1
        rows, t = piece_crossings(pw, gu[1:-1], gv[1:-1])
        owner, t0, t1 = split_intervals(pw.shape[0], rows, t)
        ns = max(5, p + 2) | 1  # odd: the middle sample is the sub-piece's midpoint
        ts = t0[:, None] + (t1 - t0)[:, None] * np.linspace(0.0, 1.0, ns)
        h = np.einsum("mnp,mpd->mnd", bernstein(p, ts), pw[owner])
        subs.append((g, owner, t0, t1, h[..., :2] / h[..., 2:], order[owner]))
    gid = np.concatenate([np.full(s[1].size, s[0]) for s in subs])
    owner = np.concatenate([s[1] for s in subs])
    t0 = np.concatenate([s[2] for s in subs])
    t1 = np.concatenate([s[3] for s in subs])
    order = np.concatenate([s[5] for s in subs])
    ns_max = max(s[4].shape[1] for s in subs)
    # samples padded to one width by repeating the last one (only the min/max/ends are used)
    pts = np.concatenate([np.concatenate([s[4], np.repeat(s[4][:, -1:], ns_max - s[4].shape[1], axis=1)], axis=1)
                          for s in subs])
    mid = np.concatenate([s[4][:, s[4].shape[1] // 2] for s in subs])
    seq = np.lexsort((t0, order[:, 2], order[:, 1], order[:, 0]))  # loop order
    gid, owner, t0, t1, order, pts, mid = gid[seq], owner[seq], t0[seq], t1[seq], order[seq], pts[seq], mid[seq]
    loop = order[:, 0]
    closer = order[:, 1] % 2 == 1  # the straight pieces that close gaps

    strip = np.clip(np.searchsorted(gu, mid[:, 0], side="right") - 1, 0, n_strips - 1)
    row = np.clip(np.searchsorted(gv, mid[:, 1], side="right") - 1, 0, n_rows - 1)
    umin, umax = pts[..., 0].min(axis=1), pts[..., 0].max(axis=1)
    vmin, vmax = pts[..., 1].min(axis=1), pts[..., 1].max(axis=1)
    line = np.where(np.abs(mid[:, 0] - gu[strip]) <= np.abs(mid[:, 0] - gu[strip + 1]), strip, strip + 1)
    along = (np.abs(umin - gu[line]) <= tol) & (np.abs(umax - gu[line]) <= tol)
    pos = np.where(along, 2 * line, 2 * strip + 1)

    # Junctions between consecutive pieces of each loop (cyclic) that change position cross
    # vertical lines; the winding number along each line is the running sum of their signs.
    nxt = _next_in_loop(loop)
    jv = 0.5 * (pts[:, -1, 1] + pts[nxt, 0, 1])
    idx, m, sign = _crossed_lines(pos, pos[nxt])
    rect_parts = []
    if idx.size:
        v = jv[idx]
        o = np.lexsort((v, m))
        m, v, sign = m[o], v[o], sign[o]
        w = np.cumsum(sign)
        new_line = np.concatenate([[True], m[1:] != m[:-1]])
        base = np.maximum.accumulate(np.where(new_line, np.arange(m.size), 0))
        w = w - np.concatenate([[0], w])[base]  # running sum restarted on every line
        keep = (m[:-1] == m[1:]) & (w[:-1] != 0) & (v[1:] > v[:-1])
        a, b, ww, mm = v[:-1][keep], v[1:][keep], w[:-1][keep], m[:-1][keep]
        # cut every interval at the rows' lines
        r0 = np.clip(np.searchsorted(gv, a, side="right") - 1, 0, n_rows - 1)
        r1 = np.clip(np.searchsorted(gv, b, side="left") - 1, 0, n_rows - 1)
        cnt = np.maximum(r1 - r0 + 1, 1)
        ii = np.repeat(np.arange(a.size), cnt)
        rr = r0[ii] + np.arange(ii.size) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        lo_v, hi_v = np.maximum(a[ii], gv[rr]), np.minimum(b[ii], gv[rr + 1])
        ok = hi_v > lo_v
        k = mm[ii] - 1
        rect_parts.append((np.column_stack([gu[k], gu[k + 1], lo_v, hi_v])[ok], ww[ii][ok].astype(float),
                           np.column_stack([k, rr])[ok], np.zeros(int(ok.sum()), bool)))

    # Vertical segments are rectangles from the strip's left edge; horizontal ones vanish.
    rest = ~along
    vertical = rest & (umax - umin <= tol)
    horizontal = rest & ~vertical & (vmax - vmin <= tol)
    if np.any(vertical):
        s = vertical
        va, vb = pts[s, 0, 1], pts[s, -1, 1]
        k = strip[s]
        rect_parts.append((np.column_stack([gu[k], 0.5 * (umin[s] + umax[s]), np.minimum(va, vb), np.maximum(va, vb)]),
                           np.sign(vb - va), np.column_stack([k, row[s]]), closer[s]))
    if rect_parts:
        rects, weight, cells, gap = (np.concatenate([r[i] for r in rect_parts]) for i in range(4))
        nonzero = (weight != 0) & (rects[:, 1] > rects[:, 0]) & (rects[:, 3] > rects[:, 2])
        rects, weight, cells, gap = rects[nonzero], weight[nonzero], cells[nonzero], gap[nonzero]
    else:
        rects, weight, cells, gap = np.zeros((0, 4)), np.zeros(0), np.zeros((0, 2), int), np.zeros(0, bool)

    general = rest & ~vertical & ~horizontal
    lines = []
    for g, (pw, _) in enumerate(groups):
        s = general & (gid == g)
        if np.any(s):
            lines.append(LinePieces(pw[owner[s]], np.column_stack([t0[s], t1[s]]), np.column_stack([strip[s], row[s]]),
                                    closer[s]))
    return FaceCells(gu, gv, rects, weight, cells, gap, tuple(lines), widest_gap)
