"""Quadrature blocks and their evaluation, for any vectorised integrand
``terms(x, normal) -> (rows, n)``.

Two kinds of block cover every face (see :mod:`.cells`):

* :class:`TensorBlocks`: rectangles of trimming space on one Bezier patch each (whole patches of
  untrimmed faces, inside and part cells of trimmed ones), integrated by a tensor Gauss grid.
  The basis is contracted direction by direction (sum factorisation): one batched product with
  the v-tables, one with the u-tables; no basis is built per point.
* :class:`LineBlocks`: trimming pieces with the nested rule ``∫ G(q(τ)) v'(τ) dτ``,
  ``G(u, v) = ∫_{κ}^{u} g(s, v) ds``. Each boundary point fixes v, so the patch is first reduced
  to a curve in u (its v-basis contracted once per boundary point), then evaluated along the
  horizontal segment from κ: again one basis per direction, not per point.

Blocks of one kind, degree pair and rule from all faces of a solid are stacked and evaluated
together, in chunks of at most ``CHUNK_POINTS`` evaluations (memory is bounded by chunking,
never by lowering the rule). Every evaluation returns per-block sums, so that refinement can
act on single blocks.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..nurbs.bezier import bernstein_ders
from ..nurbs.parammap import forward_many
from .rules import gauss_bernstein, gauss_legendre

CHUNK_POINTS = 1 << 17  # surface evaluations per batch: ~60 MB of temporaries


@dataclass(frozen=True, slots=True)
class TensorBlocks:
    """k rectangles, each on one patch.

    pw : (k, pu+1, pv+1, 4) homogeneous patch control
    face : (k,) int, owning face; sign : (k,) its orientation (±1, multiplies the normal)
    weight : (k,) float, winding weight (multiplies the measure)
    box : (k, 4) ``[u0, u1, v0, v1]`` in trimming space
    maps : (k, 2, 3) per direction ``(theta0, span sweep, n_spans)``, n_spans = 0 the identity
    brk : (k, 4) the patch's NURBS intervals ``[u_lo, u_hi, v_lo, v_hi]``
    level : (k,) int, bisections so far
    gap : (k,) bool, the block comes from a piece that closes a gap in a loop
    """

    pw: np.ndarray
    face: np.ndarray
    sign: np.ndarray
    weight: np.ndarray
    box: np.ndarray
    maps: np.ndarray
    brk: np.ndarray
    level: np.ndarray
    gap: np.ndarray

    def __len__(self) -> int:
        return self.face.size

    def take(self, idx) -> "TensorBlocks":
        return TensorBlocks(*(getattr(self, f)[idx] for f in _TENSOR_FIELDS))

    def split(self, directions: tuple[bool, bool]) -> "TensorBlocks":
        """Every block halved in the marked directions (2 or 4 children each)."""
        out = self
        for d, on in enumerate(directions):
            if not on:
                continue
            lo, hi = out.box[:, 2 * d], out.box[:, 2 * d + 1]
            mid = 0.5 * (lo + hi)
            left, right = out.box.copy(), out.box.copy()
            left[:, 2 * d + 1] = mid
            right[:, 2 * d] = mid
            both = _concat([out, out], TensorBlocks)
            out = replace(both, box=np.concatenate([left, right]))
        return replace(out, level=out.level + 1)


@dataclass(frozen=True, slots=True)
class LineBlocks:
    """k trimming pieces (of one Bezier degree), each in one cell.

    pw, face, sign, maps, brk, level : as for :class:`TensorBlocks`
    piece : (k, p+1, 3) homogeneous Bezier control of the trimming piece
    t : (k, 2) the piece's sub-interval
    left : (k,) the strip's left edge κ (trimming space), where the horizontal segments start
    parts : (k,) int, equal parts of the composite rule along the horizontal segments
    gap : (k,) bool, the piece closes a gap in a loop
    """

    pw: np.ndarray
    face: np.ndarray
    sign: np.ndarray
    piece: np.ndarray
    t: np.ndarray
    left: np.ndarray
    maps: np.ndarray
    brk: np.ndarray
    level: np.ndarray
    parts: np.ndarray
    gap: np.ndarray

    def __len__(self) -> int:
        return self.face.size

    def take(self, idx) -> "LineBlocks":
        return LineBlocks(*(getattr(self, f)[idx] for f in _LINE_FIELDS))

    def split(self, directions: tuple[bool, bool]) -> "LineBlocks":
        """Every piece halved (direction 0) and its horizontal rule doubled (direction 1)."""
        out = self
        if directions[0]:
            mid = 0.5 * (self.t[:, 0] + self.t[:, 1])
            both = _concat([self, self], LineBlocks)
            t = np.concatenate([np.column_stack([self.t[:, 0], mid]), np.column_stack([mid, self.t[:, 1]])])
            out = replace(both, t=t)
        parts = out.parts * 2 if directions[1] else out.parts
        return replace(out, level=out.level + 1, parts=parts)


_TENSOR_FIELDS = TensorBlocks.__dataclass_fields__
_LINE_FIELDS = LineBlocks.__dataclass_fields__


def _concat(items, cls):
    fields = cls.__dataclass_fields__
    return cls(*(np.concatenate([getattr(b, f) for b in items]) for f in fields))


def concat_blocks(items):
    """One block set from several of the same kind."""
    return _concat(items, type(items[0]))


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def _to_local(theta: np.ndarray, maps: np.ndarray, lo: np.ndarray, hi: np.ndarray):
    """Trimming-space parameters (k, ...) → the patch's local [0, 1] parameter and d(local)/dθ.
    maps (k, 3), lo/hi (k,) the patch's NURBS interval."""
    shape = (-1,) + (1,) * (theta.ndim - 1)
    h = (hi - lo).reshape(shape)
    if np.any(maps[:, 2]):
        s, ds = forward_many(theta, *(maps[:, i].reshape(shape) for i in range(3)))
    else:
        s, ds = theta, 1.0
    return (s - lo.reshape(shape)) / h, ds / h


def _direction(tb: TensorBlocks, d: int, p: int, n: int):
    """Basis (k, n, p+1), its derivative times d(local)/dθ, and the weights (k, n) of an n-point
    rule in direction d of every block."""
    a, b = tb.box[:, 2 * d], tb.box[:, 2 * d + 1]
    lo, hi = tb.brk[:, 2 * d], tb.brk[:, 2 * d + 1]
    x, w = gauss_legendre(n)
    wq = (b - a)[:, None] * w
    if not np.any(tb.maps[:, d, 2]) and np.array_equal(a, lo) and np.array_equal(b, hi):
        bt, dbt, _ = gauss_bernstein(p, n)  # whole patches: the cached tables
        k = a.size
        return np.broadcast_to(bt, (k, n, p + 1)), np.broadcast_to(dbt, (k, n, p + 1)) / (hi - lo)[:, None, None], wq
    local, scale = _to_local(a[:, None] + (b - a)[:, None] * x, tb.maps[:, d], lo, hi)
    bt, dbt = bernstein_ders(p, local)
    return bt, dbt * scale[..., None], wq


def _geometry(h, hu, hv):
    """Points and S_u × S_v from homogeneous values and derivatives (..., 4)."""
    w = h[..., 3:]
    x = h[..., :3] / w
    xu = (hu[..., :3] - x * hu[..., 3:]) / w
    xv = (hv[..., :3] - x * hv[..., 3:]) / w
    return x, _cross(xu, xv)


def _sums(vals: np.ndarray, wq: np.ndarray, k: int):
    contrib = vals.reshape(vals.shape[0], k, -1) * wq.reshape(1, k, -1)
    return contrib.sum(axis=2), np.abs(contrib).sum(axis=2)


def tensor_sums(tb: TensorBlocks, nu: int, nv: int, origin: np.ndarray, terms):
    """Integrals (rows, k) and sums of |contributions| (rows, k) over every block."""
    pu, pv = tb.pw.shape[1] - 1, tb.pw.shape[2] - 1
    step = max(1, CHUNK_POINTS // (nu * nv))
    out, out_abs = [], []
    for c in range(0, len(tb), step):  # chunks of blocks bound the memory
        part = tb.take(slice(c, c + step))
        k = len(part)
        bu, dbu, wu = _direction(part, 0, pu, nu)
        bv, dbv, wv = _direction(part, 1, pv, nv)
        t = np.matmul(bv[:, None], part.pw)  # (k, pu+1, nv, 4)
        tv = np.matmul(dbv[:, None], part.pw)
        flat = t.reshape(k, pu + 1, nv * 4)
        h = np.matmul(bu, flat).reshape(k, nu, nv, 4)
        hu = np.matmul(dbu, flat).reshape(k, nu, nv, 4)
        hv = np.matmul(bu, tv.reshape(k, pu + 1, nv * 4)).reshape(k, nu, nv, 4)
        x, normal = _geometry(h, hu, hv)
        normal *= part.sign[:, None, None, None]
        vals = terms(x.reshape(-1, 3) - origin, normal.reshape(-1, 3))
        wq = (wu[:, :, None] * wv[:, None, :]) * part.weight[:, None, None]
        s, a = _sums(vals, wq, k)
        out.append(s)
        out_abs.append(a)
    return np.concatenate(out, axis=1), np.concatenate(out_abs, axis=1)


def _composite(n: int, parts: int) -> tuple[np.ndarray, np.ndarray]:
    x, w = gauss_legendre(n)
    i = np.arange(parts)[:, None]
    return ((i + x) / parts).ravel(), np.tile(w / parts, parts)


def line_sums(lb: LineBlocks, nb: int, nl: int, origin: np.ndarray, terms):
    """Integrals (rows, k) and sums of |contributions| (rows, k) over every trimming piece."""
    out, out_abs, order = [], [], []
    for parts in np.unique(lb.parts):
        sel = np.flatnonzero(lb.parts == parts)
        y, wy = _composite(nl, int(parts))
        step = max(1, CHUNK_POINTS // (nb * y.size))
        for c in range(0, sel.size, step):  # chunks of pieces bound the memory
            idx = sel[c : c + step]
            s, a = _line_chunk(lb.take(idx), nb, y, wy, origin, terms)
            out.append(s)
            out_abs.append(a)
            order.append(idx)
    idx = np.concatenate(order)
    inv = np.empty_like(idx)
    inv[idx] = np.arange(idx.size)
    return np.concatenate(out, axis=1)[:, inv], np.concatenate(out_abs, axis=1)[:, inv]


def _line_chunk(lb: LineBlocks, nb: int, y: np.ndarray, wy: np.ndarray, origin, terms):
    k = len(lb)
    p = lb.piece.shape[1] - 1
    pu, pv = lb.pw.shape[1] - 1, lb.pw.shape[2] - 1
    xb, wb = gauss_legendre(nb)
    t0, t1 = lb.t[:, 0], lb.t[:, 1]
    tau = t0[:, None] + (t1 - t0)[:, None] * xb  # (k, nb)
    bc, dbc = bernstein_ders(p, tau)
    hq = np.matmul(bc, lb.piece)  # (k, nb, 3)
    dhq = np.matmul(dbc, lb.piece)
    q = hq[..., :2] / hq[..., 2:]
    dv = (dhq[..., 1] - q[..., 1] * dhq[..., 2]) / hq[..., 2]  # dv/dτ
    # the patch reduced to a curve in u at every boundary point's v
    tv, sv = _to_local(q[..., 1], lb.maps[:, 1], lb.brk[:, 2], lb.brk[:, 3])
    bv, dbv = bernstein_ders(pv, tv)  # (k, nb, pv+1)
    pw2 = lb.pw.transpose(0, 1, 3, 2).reshape(k, 1, (pu + 1) * 4, pv + 1)
    cu = np.matmul(pw2, bv[..., None]).reshape(k, nb, pu + 1, 4)
    cv = np.matmul(pw2, (dbv * sv[..., None])[..., None]).reshape(k, nb, pu + 1, 4)
    # Gauss points on the horizontal segments from the strip's left edge
    length = q[..., 0] - lb.left[:, None]  # (k, nb)
    theta = lb.left[:, None, None] + length[..., None] * y  # (k, nb, ny)
    tu, su = _to_local(theta, lb.maps[:, 0], lb.brk[:, 0], lb.brk[:, 1])
    bu, dbu = bernstein_ders(pu, tu)
    dbu = dbu * su[..., None]
    h = np.matmul(bu, cu)  # (k, nb, ny, 4)
    hu = np.matmul(dbu, cu)
    hv = np.matmul(bu, cv)
    x, normal = _geometry(h, hu, hv)
    normal *= lb.sign[:, None, None, None]
    vals = terms(x.reshape(-1, 3) - origin, normal.reshape(-1, 3))
    wq = (((t1 - t0)[:, None] * wb) * dv * length)[..., None] * wy
    return _sums(vals, wq, k)
