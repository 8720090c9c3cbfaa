"""The tight axis-aligned box of trimmed NURBS faces: the extremes of each coordinate over the
faces themselves, not over their control nets (which only bound them) nor over a tessellation.

On a face, a coordinate is extreme either on its boundary (the images of its trimming curves)
or at an interior critical point of the surface. Both are found the same way: the coordinate
sampled densely on each Bezier piece of the boundary and on a grid over each face's parameter
box (kept only inside the trim), the best samples refined: on the boundary by zooming in on the
best sample (a bracket resampled until it is 5e-11 of its start), inside by Newton's method on
the coordinate itself (with a finite-difference Hessian in 2D), the refined point kept only if
it stays where it may (on its piece; inside the trim). Every refinement step evaluates the face
once for all its starts. The box is then exact to the refinement's convergence
(round-off for smooth extremes) and never larger than the faces; a sample grid alone would be
short by the square of its spacing.
"""

from __future__ import annotations

import numpy as np

from ..brep import Solid, TrimmedFace

SAMPLES = 24  # per Bezier piece of a trimming curve, and per direction over a face's parameter box
NEWTON = 12
ZOOM, ZOOM_STAGES = 32, 9  # a bracket of two sample spacings shrinks by 2/31 a stage: to 5e-11 of it


def _loop_polygons(face: TrimmedFace):
    out = []
    for loop in face.loops:
        pts = []
        for c in loop:
            a, b = c.domain
            t = np.linspace(a, b, 4 * SAMPLES + 1)
            pts.append(c.points(t))
        if pts:
            out.append(np.concatenate(pts))
    return out


def _inside(face: TrimmedFace, uv: np.ndarray) -> np.ndarray:
    """Points (n, 2) inside the face's region (even-odd over its loops, polygonised finely; a
    point within the polygons' chord error of the boundary may be misjudged, which the boundary
    extremes cover)."""
    if not face.loops:
        return np.ones(len(uv), bool)
    inside = np.zeros(len(uv), bool)
    for poly in _loop_polygons(face):  # over loops: a crossing count against all their segments at once
        a, b = poly, np.roll(poly, -1, axis=0)
        y = uv[:, 1:2]
        straddles = (a[None, :, 1] > y) != (b[None, :, 1] > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            xc = a[None, :, 0] + (y - a[None, :, 1]) * (b[None, :, 0] - a[None, :, 0]) / (b[None, :, 1] - a[None, :, 1])
        inside ^= (np.count_nonzero(straddles & (uv[:, :1] < xc), axis=1) % 2).astype(bool)
    return inside


def _eval(face: TrimmedFace, uv: np.ndarray):
    return face.points(uv[:, 0], uv[:, 1])


AXES = np.repeat(np.arange(3), 2)  # the six extremes of a box: each coordinate's maximum and minimum
SIGNS = np.tile([1.0, -1.0], 3)


def _coordinate(face: TrimmedFace, uv: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """x_axis[k] at uv[k]: one coordinate per point (n, 2), all points in one evaluation."""
    return _eval(face, uv)[np.arange(len(uv)), axis]


STENCIL = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])  # ±h along u, then ±h along v
CENTRES = np.concatenate([np.zeros((1, 2)), STENCIL])  # a point and its four neighbours


def _refine_interior(face: TrimmedFace, uv: np.ndarray, axis: np.ndarray, sign: np.ndarray, lo, hi) -> np.ndarray:
    """Newton steps towards the extreme of sign·x_axis from each start (n, 2; one axis and sign
    each), kept in the box. The gradient is the central difference of the coordinate, the
    Hessian that of the gradient: the 20 points of both stencils for all starts are one
    evaluation of the face a step."""
    h = 1e-5 * np.maximum(hi - lo, 1e-300)
    n = len(uv)
    for _ in range(NEWTON):  # a few iterations, all starts at once
        pts = uv[:, None, None, :] + (CENTRES * h)[None, :, None, :] + (STENCIL * h)[None, None, :, :]  # (n, 5, 4, 2)
        c = _coordinate(face, pts.reshape(-1, 2), np.repeat(axis, 20)).reshape(n, 5, 4)
        grads = np.stack([(c[..., 0] - c[..., 1]) / (2 * h[0]), (c[..., 2] - c[..., 3]) / (2 * h[1])], -1)  # (n, 5, 2)
        g = grads[:, 0]
        hess = np.stack([(grads[:, 1] - grads[:, 2]) / (2 * h[0]), (grads[:, 3] - grads[:, 4]) / (2 * h[1])], -1)
        hess = 0.5 * (hess + hess.transpose(0, 2, 1))
        det = hess[:, 0, 0] * hess[:, 1, 1] - hess[:, 0, 1] ** 2
        ok = (sign * hess[:, 0, 0] < 0) & (det > 0)  # a maximum of sign·x: Newton's step
        step = np.zeros_like(uv)
        inv = np.stack([np.stack([hess[:, 1, 1], -hess[:, 0, 1]], -1), np.stack([-hess[:, 1, 0], hess[:, 0, 0]], -1)], -2)
        step[ok] = -np.einsum("nij,nj->ni", inv[ok], g[ok]) / det[ok, None]
        uv = np.clip(uv + step, lo, hi)
        h = np.maximum(h * 0.3, 1e-9 * np.maximum(hi - lo, 1e-300))
    return uv


def _refine_curves(face: TrimmedFace, curves: list, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The six extremes (AXES, SIGNS) on every trimming curve at once, from ``a``, ``b``
    (n_curves, 6) brackets: each stage samples every bracket at ZOOM points and keeps the two
    spacings around its best sample (unimodal in the bracket, as a golden-section search
    assumes), so a stage shrinks the brackets by 2 / (ZOOM - 1) for one evaluation of the
    curves and one of the face. Returns the best parameters of the last stage."""
    n = len(curves)
    axis = np.repeat(AXES, ZOOM)  # per curve: each extreme's ZOOM samples
    sign = np.repeat(SIGNS, ZOOM).reshape(6, ZOOM)
    s = np.linspace(0.0, 1.0, ZOOM)
    lo, hi = a.astype(np.float64), b.astype(np.float64)
    rows = np.arange(n)[:, None], np.arange(6)[None, :]
    for _ in range(ZOOM_STAGES):
        t = lo[..., None] + (hi - lo)[..., None] * s  # (n, 6, ZOOM)
        uv = np.concatenate([c.points(t[k].ravel()) for k, c in enumerate(curves)])
        f = sign * _coordinate(face, uv, np.tile(axis, n)).reshape(n, 6, ZOOM)
        j = np.argmax(f, axis=-1)
        best = t[rows + (j,)]
        lo, hi = t[rows + (np.maximum(j - 1, 0),)], t[rows + (np.minimum(j + 1, ZOOM - 1),)]
    return best


def face_box(face: TrimmedFace) -> np.ndarray:
    """(2, 3) the tight box of one trimmed face (see the module docstring)."""
    (u0, u1), (v0, v1) = face.trim_domain()
    pts = []
    # the boundary: trimming curves (or the domain's edges for an untrimmed face)
    curves = [c for loop in face.loops for c in loop]
    if not curves:
        from ..nurbs import make_line

        corners = [(u0, v0), (u1, v0), (u1, v1), (u0, v1)]
        curves = [make_line(np.array(corners[k]), np.array(corners[(k + 1) % 4])) for k in range(4)]
    brackets = []
    for c in curves:
        breaks = c.breakpoints()
        t = np.concatenate([np.linspace(breaks[k], breaks[k + 1], SAMPLES, endpoint=False) for k in range(breaks.size - 1)]
                           + [breaks[-1:]])
        x = _eval(face, c.points(t))
        pts.append(x)
        dt = np.diff(t).max() if t.size > 1 else 0.0
        j = np.argmax(SIGNS * x[:, AXES], axis=0)  # the best sample of each of the six extremes
        brackets.append((np.maximum(t[0], t[j] - dt), np.minimum(t[-1], t[j] + dt)))
    tr = _refine_curves(face, curves, np.array([b[0] for b in brackets]), np.array([b[1] for b in brackets]))
    pts.append(_eval(face, np.concatenate([c.points(tr[k]) for k, c in enumerate(curves)])))
    # the interior: a grid over the parameter box, inside the trim, refined by Newton
    uv_lo, uv_hi = np.array([u0, v0]), np.array([u1, v1])
    if face.loops:
        allp = np.concatenate([c.ctrl for c in curves])
        uv_lo, uv_hi = np.maximum(uv_lo, allp.min(0)), np.minimum(uv_hi, allp.max(0))
    n = SAMPLES
    gu, gv = np.meshgrid(np.linspace(uv_lo[0], uv_hi[0], n), np.linspace(uv_lo[1], uv_hi[1], n), indexing="ij")
    uv = np.column_stack([gu.ravel(), gv.ravel()])
    uv = uv[_inside(face, uv)]
    if len(uv):
        x = _eval(face, uv)
        pts.append(x)
        j = np.argmax(SIGNS * x[:, AXES], axis=0)
        r = _refine_interior(face, uv[j], AXES, SIGNS, uv_lo, uv_hi)
        r = r[_inside(face, r)]
        if len(r):
            pts.append(_eval(face, r))
    allx = np.concatenate(pts)
    return np.array([allx.min(0), allx.max(0)])


def tight_box(solid: Solid | tuple[TrimmedFace, ...]) -> np.ndarray:
    """(2, 3) the tight axis-aligned box of a solid's (or some faces') trimmed faces."""
    faces = solid.faces if isinstance(solid, Solid) else solid
    boxes = np.array([face_box(f) for f in faces])  # over faces: each is a handful of vectorised steps
    return np.array([boxes[:, 0].min(0), boxes[:, 1].max(0)])
