"""Quadrature blocks and their evaluation, for any vectorised integrand
``terms(x, normal) -> (rows, n)`` with x, normal given component-major, (3, n).

Two kinds of block cover every face (see :mod:`.cells`):

* :class:`TensorBlocks`: rectangles of a face on one Bezier patch each (whole patches of
  untrimmed faces, inside and part cells of trimmed ones). The patch is restricted to the
  rectangle by blossoming when the plan is made, so every block is a whole Bezier patch on
  [0, 1]², and the tensor Gauss grid is two matrix products with the cached Gauss–Bernstein
  tables (sum factorisation); no basis is built per point.
* :class:`LineBlocks`: trimming pieces with the nested rule ``∫ G(q(τ)) v'(τ) dτ``,
  ``G(u, v) = ∫_{κ}^{u} g(s, v) ds``. At each boundary point the patch is reduced to a curve in
  u (its v-basis contracted once), the curve is restricted to the horizontal segment [κ, u] by
  blossoming, and its Gauss points again come from one product with the cached tables.

Both integrate in the patch's own NURBS parameters: an analytic face's angle map (trimming
space) only moves the ends of a rectangle or of a segment, since the area element transforms
with the parameters and the integral does not change. Blocks of one kind, degree pair and rule
from all faces of a solid are stacked and evaluated together, in chunks of at most
``CHUNK_POINTS`` evaluations: memory is bounded by chunking, never by lowering the rule. Every
evaluation returns per-block sums, so that refinement acts on single blocks.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

import numpy as np

from ..nurbs.bezier import bernstein_ders, split_bezier
from ..nurbs.parammap import forward_many
from .rules import gauss_bernstein, gauss_legendre

CHUNK_POINTS = 1 << 17  # surface evaluations per batch: some 60 MB of temporaries
CLOSER, PROBE = 1, 2  # gap flags: closes a gap between trimming curves / only measures one


@dataclass(frozen=True, slots=True)
class TensorBlocks:
    """k Bezier patches, each the restriction of a face's surface to one rectangle.

    pw : (k, pu+1, pv+1, 4) homogeneous control of the restricted patch
    face : (k,) int, owning face; sign : (k,) its orientation (±1, multiplies the normal)
    weight : (k,) float, winding weight (multiplies the measure)
    level : (k,) int, bisections so far
    gap : (k,) int, 0; CLOSER: from a piece that closes a gap in a loop (its |value| also enters
        the estimate); PROBE: measures such a gap only (its |value| enters the estimate, its
        value not the integral)
    box : (k, 4) the rectangle (u0, u1, v0, v1) in the face surface's own NURBS parameters that
        the patch's [0, 1]² stands for (linearly)
    """

    pw: np.ndarray
    face: np.ndarray
    sign: np.ndarray
    weight: np.ndarray
    level: np.ndarray
    gap: np.ndarray
    box: np.ndarray

    def __len__(self) -> int:
        return self.face.size

    def take(self, idx) -> "TensorBlocks":
        return TensorBlocks(*(getattr(self, f.name)[idx] for f in fields(self)))

    def sums(self, na: int, nb: int, origin: np.ndarray, terms, with_abs: bool = True):
        """:func:`tensor_sums` of these blocks."""
        return tensor_sums(self, na, nb, origin, terms, with_abs)

    def nodes(self, na: int, nb: int, origin: np.ndarray):
        """:func:`tensor_nodes` of these blocks."""
        return tensor_nodes(self, na, nb, origin)

    def points(self, na: int, nb: int) -> int:
        """Surface evaluations of an na × nb rule on these blocks."""
        return na * nb * len(self)

    def split(self, directions: tuple[bool, bool]) -> "TensorBlocks":
        """Every patch halved in the marked directions (2 or 4 children each)."""
        out = self
        for d, on in enumerate(directions):
            if on:
                pw = np.moveaxis(out.pw, 1 + d, 1)
                m, a = pw.shape[:2]
                left, right = split_bezier(pw.reshape(m, a, -1))
                halves = np.concatenate([left, right]).reshape((2 * m,) + pw.shape[1:])
                lo, hi = out.box[:, 2 * d], out.box[:, 2 * d + 1]
                mid = 0.5 * (lo + hi)
                box = np.concatenate([out.box, out.box])
                box[:m, 2 * d + 1], box[m:, 2 * d] = mid, mid
                out = replace(concat_blocks([out, out]), pw=np.ascontiguousarray(np.moveaxis(halves, 1, 1 + d)), box=box)
        return replace(out, level=out.level + 1)


@dataclass(frozen=True, slots=True)
class LineBlocks:
    """k trimming pieces (of one Bezier degree), each in one cell.

    pw : (k, pu+1, pv+1, 4) homogeneous control of the cell's whole patch
    face, sign, level, gap : as for :class:`TensorBlocks`
    piece : (k, p+1, 3) homogeneous Bezier control of the trimming piece, restricted to the part
        that lies in the cell (trimming space)
    left : (k,) the strip's left edge κ, in the patch's local u parameter
    umap, vmap : (k, 5) trimming space → local patch parameter: ``(theta0, span sweep, n_spans,
        lo, hi)``, an angle map (n_spans = 0: the identity) then the patch's NURBS interval
    parts : (k,) int, equal parts of the composite rule along the horizontal segments
    """

    pw: np.ndarray
    face: np.ndarray
    sign: np.ndarray
    piece: np.ndarray
    left: np.ndarray
    umap: np.ndarray
    vmap: np.ndarray
    level: np.ndarray
    parts: np.ndarray
    gap: np.ndarray

    def __len__(self) -> int:
        return self.face.size

    def take(self, idx) -> "LineBlocks":
        return LineBlocks(*(getattr(self, f.name)[idx] for f in fields(self)))

    def sums(self, na: int, nb: int, origin: np.ndarray, terms, with_abs: bool = True):
        """:func:`line_sums` of these pieces."""
        return line_sums(self, na, nb, origin, terms, with_abs)

    def nodes(self, na: int, nb: int, origin: np.ndarray):
        """:func:`line_nodes` of these pieces."""
        return line_nodes(self, na, nb, origin)

    def points(self, na: int, nb: int) -> int:
        """Surface evaluations of an na × nb rule on these pieces (composite parts counted)."""
        return int(na * nb * self.parts.sum())

    def split(self, directions: tuple[bool, bool]) -> "LineBlocks":
        """Every piece halved (direction 0) and its horizontal rule doubled (direction 1)."""
        out = self
        if directions[0]:
            left, right = split_bezier(self.piece)
            out = replace(concat_blocks([self, self]), piece=np.concatenate([left, right]))
        return replace(out, level=out.level + 1, parts=out.parts * 2 if directions[1] else out.parts)


def concat_blocks(items):
    """One block set from several of the same kind."""
    cls = type(items[0])
    return cls(*(np.concatenate([getattr(b, f.name) for b in items]) for f in fields(cls)))


def to_local(theta: np.ndarray, m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Trimming-space parameters θ (k, ...) → local patch parameters and d(local)/dθ, for maps
    m (k, 5) = (theta0, span sweep, n_spans, lo, hi)."""
    shape = (-1,) + (1,) * (theta.ndim - 1)
    col = lambda i: m[:, i].reshape(shape)  # noqa: E731
    ds: np.ndarray | float
    if np.any(m[:, 2]):
        s, ds = forward_many(theta, col(0), col(1), col(2))
    else:
        s, ds = theta, 1.0
    h = col(4) - col(3)
    return (s - col(3)) / h, ds / h


def restrict(c: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Bezier curves c (..., p+1, M) restricted to [a, b] ⊂ their [0, 1] parameter (a, b (M,)):
    control point j is the blossom ``c(a^(p−j), b^j)``, by de Casteljau steps with one
    argument per level (shared prefixes: p + p(p+1)/2 steps)."""
    p = c.shape[-2] - 1

    def step(d, x):
        return (1.0 - x) * d[..., :-1, :] + x * d[..., 1:, :]

    out = np.empty_like(c)
    state = c
    for r in range(p + 1):  # r leading a's, then p − r b's: control point p − r
        d = state
        for _ in range(p - r):
            d = step(d, b)
        out[..., p - r, :] = d[..., 0, :]
        if r < p:
            state = step(state, a)
    return out


def restrict_patches(pw: np.ndarray, box: np.ndarray) -> np.ndarray:
    """Patches pw (k, pu+1, pv+1, 4) restricted to the local rectangles box (k, 4)
    ``[u0, u1, v0, v1]`` (exact, by blossoming in each direction)."""
    k, a, b, _ = pw.shape
    c = np.moveaxis(pw, 0, -1)  # (pu+1, pv+1, 4, k)
    c = restrict(c.transpose(1, 2, 0, 3), box[:, 0], box[:, 1])  # along u: (pv+1, 4, pu+1, k)
    c = restrict(c.transpose(2, 1, 0, 3), box[:, 2], box[:, 3])  # along v: (pu+1, 4, pv+1, k)
    return np.ascontiguousarray(c.transpose(3, 0, 2, 1))


def _geometry(h, hu, hv, origin, sign):
    """Points relative to ``origin`` and oriented S_u × S_v, component-major (3, n), from
    homogeneous values and derivatives (4, ...); ``sign`` broadcasts against the points.
    ``S_u = (H_u − x w_u) / w``: the normal is ``(A × B) / w²`` with A, B the numerators."""
    h, hu, hv = h.reshape(4, -1), hu.reshape(4, -1), hv.reshape(4, -1)
    r = 1.0 / h[3]
    x = h[:3] * r
    a = hu[:3] - x * hu[3]
    b = hv[:3] - x * hv[3]
    n = np.empty_like(a)
    np.multiply(a[1], b[2], out=n[0])
    n[0] -= a[2] * b[1]
    np.multiply(a[2], b[0], out=n[1])
    n[1] -= a[0] * b[2]
    np.multiply(a[0], b[1], out=n[2])
    n[2] -= a[1] * b[0]
    n *= r * r * sign
    x -= origin[:, None]
    return x, n


def _tensor_geometry(part: TensorBlocks, nu: int, nv: int, origin: np.ndarray):
    """Points relative to ``origin`` and oriented area-element normals (3, nu·nv·k) of the
    nu × nv Gauss grid on every block, grid-major (point i of block b at i·k + b)."""
    pu, pv = part.pw.shape[1] - 1, part.pw.shape[2] - 1
    bu, dbu, _ = gauss_bernstein(pu, nu)
    bv, dbv, _ = gauss_bernstein(pv, nv)
    k = len(part)
    p = part.pw.transpose(3, 1, 2, 0)  # (4, pu+1, pv+1, k)
    t = np.matmul(bv, p)  # (4, pu+1, nv, k)
    tv = np.matmul(dbv, p)
    flat = t.reshape(4, pu + 1, nv * k)
    h = np.matmul(bu, flat)  # (4, nu, nv·k)
    hu = np.matmul(dbu, flat)
    hv = np.matmul(bu, tv.reshape(4, pu + 1, nv * k))
    return _geometry(h, hu, hv, origin, np.tile(part.sign, nu * nv))


def _grid_weights(tb: TensorBlocks, nu: int, nv: int) -> np.ndarray:
    _, _, wu = gauss_bernstein(tb.pw.shape[1] - 1, nu)
    _, _, wv = gauss_bernstein(tb.pw.shape[2] - 1, nv)
    return np.outer(wu, wv).ravel()


def tensor_sums(tb: TensorBlocks, nu: int, nv: int, origin: np.ndarray, terms, with_abs: bool = True):
    """Integrals (rows, k) and, with ``with_abs``, sums of |contributions| (rows, k) over every
    block (else None)."""
    w = _grid_weights(tb, nu, nv)
    step = max(1, CHUNK_POINTS // (nu * nv))
    out, out_abs = [], []
    for c in range(0, len(tb), step):  # chunks of blocks bound the memory
        part = tb if step >= len(tb) else tb.take(slice(c, c + step))
        k = len(part)
        x, normal = _tensor_geometry(part, nu, nv, origin)
        vals = terms(x, normal).reshape(-1, nu * nv, k)
        out.append(np.matmul(w, vals) * part.weight)
        if with_abs:
            out_abs.append(np.matmul(w, np.abs(vals)) * np.abs(part.weight))
    return np.concatenate(out, axis=1), (np.concatenate(out_abs, axis=1) if with_abs else None)


def tensor_nodes(tb: TensorBlocks, nu: int, nv: int, origin: np.ndarray):
    """The rule's nodes on every block, chunk by chunk: (x (3, n) relative to ``origin``,
    oriented area-element normal (3, n), weight (n,), block index (n,), uv (n, 2) in the face
    surface's NURBS parameters)."""
    w = _grid_weights(tb, nu, nv)
    su, sv = gauss_legendre(nu)[0], gauss_legendre(nv)[0]
    gu, gv = np.repeat(su, nv), np.tile(sv, nu)  # grid point i = iu·nv + iv
    step = max(1, CHUNK_POINTS // (nu * nv))
    for c in range(0, len(tb), step):
        part = tb if step >= len(tb) else tb.take(slice(c, c + step))
        x, normal = _tensor_geometry(part, nu, nv, origin)
        b = part.box
        u = (b[None, :, 0] + gu[:, None] * (b[None, :, 1] - b[None, :, 0])).ravel()
        v = (b[None, :, 2] + gv[:, None] * (b[None, :, 3] - b[None, :, 2])).ravel()
        yield (x, normal, (w[:, None] * part.weight[None, :]).ravel(), np.tile(c + np.arange(len(part)), nu * nv),
               np.column_stack([u, v]))


def line_sums(lb: LineBlocks, nb: int, nl: int, origin: np.ndarray, terms, with_abs: bool = True):
    """Integrals (rows, k) and, with ``with_abs``, sums of |contributions| (rows, k) over every
    trimming piece (else None)."""
    out, out_abs, order = [], [], []
    uniform = bool(np.all(lb.parts == lb.parts[0]))
    for parts in (lb.parts[:1] if uniform else np.unique(lb.parts)):
        sel = np.arange(len(lb)) if uniform else np.flatnonzero(lb.parts == parts)
        step = max(1, CHUNK_POINTS // (nb * nl * int(parts)))
        if uniform and step >= sel.size:  # one chunk: no gathering
            return _line_chunk(lb, nb, nl, int(parts), origin, terms, with_abs)
        for c in range(0, sel.size, step):  # chunks of pieces bound the memory
            idx = sel[c : c + step]
            s, a = _line_chunk(lb.take(idx), nb, nl, int(parts), origin, terms, with_abs)
            out.append(s)
            out_abs.append(a)
            order.append(idx)
    inv = np.argsort(np.concatenate(order))
    return np.concatenate(out, axis=1)[:, inv], (np.concatenate(out_abs, axis=1)[:, inv] if with_abs else None)


def _line_geometry(lb: LineBlocks, nb: int, nl: int, parts: int, origin):
    """Points and oriented area-element normals (3, nl·parts·k·nb) of the nested rule on every
    piece, with its weights: along the horizontal segments ``wl`` (nl,) and per boundary point
    ``wq`` (k·nb,): the piece's Gauss weight, v'(τ), the v-map and the segment's direction.
    Point (l, part, piece, node) is at l·(parts·k·nb) + part·(k·nb) + piece·nb + node."""
    k = len(lb)
    p = lb.piece.shape[1] - 1
    pu, pv = lb.pw.shape[1] - 1, lb.pw.shape[2] - 1
    # boundary points: the pieces at their Gauss nodes (trimming space)
    bc, dbc, wb = gauss_bernstein(p, nb)
    hq = np.matmul(bc, lb.piece)  # (k, nb, 3)
    dhq = np.matmul(dbc, lb.piece)
    q = hq[..., :2] / hq[..., 2:]
    dv = (dhq[..., 1] - q[..., 1] * dhq[..., 2]) / hq[..., 2]  # dv/dτ
    su, _ = to_local(q[..., 0], lb.umap)  # (k, nb): where each horizontal segment ends
    tv, dtv = to_local(q[..., 1], lb.vmap)
    # the patch reduced to a curve in u at every boundary point's v: (4, pu+1, k·nb)
    bv, dbv = bernstein_ders(pv, tv)  # (k, nb, pv+1)
    pwm = lb.pw.transpose(0, 3, 1, 2).reshape(k, 4 * (pu + 1), pv + 1)
    cu = np.matmul(pwm, bv.transpose(0, 2, 1)).reshape(k, 4, pu + 1, nb).transpose(1, 2, 0, 3).reshape(4, pu + 1, k * nb)
    cv = np.matmul(pwm, dbv.transpose(0, 2, 1)).reshape(k, 4, pu + 1, nb).transpose(1, 2, 0, 3).reshape(4, pu + 1, k * nb)
    # the horizontal segments [κ, u] (forwards, their direction in the weight), in equal parts
    a = np.repeat(lb.left, nb)
    b = su.ravel()
    direction = np.sign(b - a)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    f = np.arange(parts + 1) / parts
    ends = lo + (hi - lo) * f[:, None]  # (parts+1, k·nb)
    ra = ends[:-1].ravel()
    rb = ends[1:].ravel()
    cu = restrict(np.tile(cu, parts), ra, rb)  # (4, pu+1, parts·k·nb)
    cv = restrict(np.tile(cv, parts), ra, rb)
    tab, dtab, wl = gauss_bernstein(pu, nl)
    h = np.matmul(tab, cu)  # (4, nl, parts·k·nb)
    hu = np.matmul(dtab, cu)
    hv = np.matmul(tab, cv)
    x, normal = _geometry(h, hu, hv, origin, np.tile(np.repeat(lb.sign, nb), parts * nl))
    return x, normal, wl, (wb * dv * dtv).ravel() * direction, (ra, rb, np.tile(tv.ravel(), parts))


def _line_chunk(lb: LineBlocks, nb: int, nl: int, parts: int, origin, terms, with_abs: bool):
    k = len(lb)
    x, normal, wl, wq, _ = _line_geometry(lb, nb, nl, parts, origin)
    vals = terms(x, normal).reshape(-1, nl, parts * k * nb)
    s = (np.matmul(wl, vals) * np.tile(wq, parts)).reshape(-1, parts * k, nb).sum(axis=2)
    s = s.reshape(-1, parts, k).sum(axis=1)
    if not with_abs:
        return s, None
    a_ = (np.matmul(wl, np.abs(vals)) * np.tile(np.abs(wq), parts)).reshape(-1, parts * k, nb).sum(axis=2)
    return s, a_.reshape(-1, parts, k).sum(axis=1)


def line_nodes(lb: LineBlocks, nb: int, nl: int, origin: np.ndarray):
    """The nested rule's nodes on every piece, chunk by chunk (as :func:`tensor_nodes`). Their
    weights are signed: the rule integrates along the trimming curve, and a piece running
    backwards (or a segment [κ, u] with u < κ) contributes with its sign, so Σ w f ≈ ∫ f dA."""
    for parts in np.unique(lb.parts):
        sel = np.flatnonzero(lb.parts == parts)
        step = max(1, CHUNK_POINTS // (nb * nl * int(parts)))
        for c in range(0, sel.size, step):
            idx = sel[c:c + step]
            part = lb.take(idx)
            k = len(part)
            x, normal, wl, wq, (ra, rb, tv) = _line_geometry(part, nb, nl, int(parts), origin)
            w = (wl[:, None] * np.tile(wq, int(parts))[None, :]).ravel()
            per = np.tile(np.repeat(np.arange(k), nb), int(parts))  # the piece of each segment
            piece = np.tile(per, nl)
            # the nodes' patch-local parameters, then the face surface's NURBS ones
            xl = gauss_legendre(nl)[0]
            lu = (ra[None, :] + xl[:, None] * (rb - ra)[None, :]).ravel()
            lv = np.tile(tv, nl)
            um, vm = part.umap[piece], part.vmap[piece]
            uv = np.column_stack([um[:, 3] + lu * (um[:, 4] - um[:, 3]), vm[:, 3] + lv * (vm[:, 4] - vm[:, 3])])
            yield x, normal, w, idx[piece], uv
