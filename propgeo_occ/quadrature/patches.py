"""Untrimmed faces, all at once: every face is cut into rational Bezier patches, patches of
the same degrees and rule are stacked, and one tensor contraction with the Bernstein tables of
the Gauss nodes evaluates points and both derivatives of all of them. The integrand is called
once per stack; sums go back to their faces by patch owner."""

from __future__ import annotations

from dataclasses import dataclass
import numpy as np

from ..nurbs.bezier import bezier_patches_stacked, split_patches
from .rules import gauss_bernstein

CHUNK_POINTS = 1 << 18  # evaluations per batch (memory bound)


@dataclass(slots=True)
class PatchStack:
    """Patches of one degree pair: homogeneous control (m, pu+1, pv+1, 4), the face each
    belongs to (m,), its orientation sign (m,), and its refinement level (m,)."""

    pw: np.ndarray
    owner: np.ndarray
    sign: np.ndarray
    level: np.ndarray


def _signature(surface) -> tuple:
    return (surface.degree_u, surface.degree_v, surface.ctrl.shape, surface.knots_u.tobytes(), surface.knots_v.tobytes())


def untrimmed_stacks(faces, face_ids, rule_of):
    """Stacks of Bezier patches for the untrimmed faces ``face_ids``: faces whose surfaces share
    degrees, net shape and knots (the sides of an extrusion, most of a CAD part's B-splines) are
    extracted together in one knot-insertion pass; ``rule_of(degrees, ctrl, weights)`` gives the
    rules of a group of faces at once. Returns {(degree_u, degree_v, rule): PatchStack}."""
    groups: dict[tuple, list[int]] = {}
    for f in face_ids:  # bookkeeping over faces
        groups.setdefault(_signature(faces[f].surface), []).append(f)
    parts: dict = {}
    for ids in groups.values():
        s0 = faces[ids[0]].surface
        ctrl = np.stack([faces[f].surface.ctrl for f in ids])
        w = np.stack([faces[f].surface.weights for f in ids])
        net = np.concatenate([ctrl * w[..., None], w[..., None]], axis=3)
        pw, _, _ = bezier_patches_stacked(s0.degree_u, s0.degree_v, s0.knots_u, s0.knots_v, net)  # (k, m, ...)
        rules = rule_of((s0.degree_u, s0.degree_v), ctrl, w)
        sign = np.array([faces[f].sign for f in ids])
        m = pw.shape[1]
        for rule in set(rules):
            sel = np.array([r == rule for r in rules])
            parts.setdefault((s0.degree_u, s0.degree_v, rule), []).append((pw[sel].reshape(-1, *pw.shape[2:]), np.repeat(np.array(ids)[sel], m),
                                               np.repeat(sign[sel], m)))
    out = {}
    for key, items in parts.items():
        owner = np.concatenate([i[1] for i in items])
        out[key] = PatchStack(np.concatenate([i[0] for i in items]), owner, np.concatenate([i[2] for i in items]),
                               np.zeros(owner.size, int))
    return out


def _evaluate(pw: np.ndarray, na: int, nb: int):
    """Points (m, na, nb, 3) and unoriented normals S_u × S_v on the (na × nb) Gauss grid of
    every patch, in the patch's own [0, 1]² parameters."""
    bu, dbu, _ = gauss_bernstein(pw.shape[1] - 1, na)
    bv, dbv, _ = gauss_bernstein(pw.shape[2] - 1, nb)
    t = np.einsum("bj,mijd->mibd", bv, pw)
    tv = np.einsum("bj,mijd->mibd", dbv, pw)
    h = np.einsum("ai,mibd->mabd", bu, t)
    hu = np.einsum("ai,mibd->mabd", dbu, t)
    hv = np.einsum("ai,mibd->mabd", bu, tv)
    w = h[..., 3:]
    x = h[..., :3] / w
    xu = (hu[..., :3] - x * hu[..., 3:]) / w
    xv = (hv[..., :3] - x * hv[..., 3:]) / w
    return x, np.cross(xu, xv)


def patch_sums(stack: PatchStack, na: int, nb: int, origin, terms):
    """Integrals (rows, m) and sums of |contributions| (rows, m) of ``terms`` over each patch."""
    pw, sign = stack.pw, stack.sign
    _, _, wa = gauss_bernstein(pw.shape[1] - 1, na)
    _, _, wb = gauss_bernstein(pw.shape[2] - 1, nb)
    w = np.outer(wa, wb).ravel()
    per = na * nb
    step = max(1, CHUNK_POINTS // per)
    out, out_abs = [], []
    for k in range(0, pw.shape[0], step):  # chunks of patches bound the memory
        x, normal = _evaluate(pw[k : k + step], na, nb)
        m = x.shape[0]
        normal = normal * sign[k : k + step, None, None, None]
        vals = terms(x.reshape(-1, 3) - origin, normal.reshape(-1, 3))  # (rows, m·per)
        contrib = (vals.reshape(vals.shape[0], m, per) * w).astype(float, copy=False)
        out.append(contrib.sum(axis=2))
        out_abs.append(np.abs(contrib).sum(axis=2))
    return np.concatenate(out, axis=1), np.concatenate(out_abs, axis=1)


def refine(stack: PatchStack, which: np.ndarray) -> PatchStack:
    """The stack with patches ``which`` (bool, (m,)) split in four."""
    keep = ~which
    rep = lambda a: np.concatenate([a[keep], np.tile(a[which], 4)])  # noqa: E731
    pw = np.concatenate([stack.pw[keep], split_patches(stack.pw[which])])
    level = np.concatenate([stack.level[keep], np.tile(stack.level[which] + 1, 4)])
    return PatchStack(pw, rep(stack.owner), rep(stack.sign), level)
