"""Compiled kernels for evaluating many rational Bezier patches and curves at scattered
parameters (one patch or piece per point): where numpy's gathers and temporaries cost more than
the arithmetic. numba (which comes with cadquery) compiles them once, cached on disk; without
numba the same functions run as vectorised numpy, with the same results to round-off.

``patch_points(pw, idx, a, b)``: pw (P, pu+1, pv+1, 4) homogeneous patches, idx (m,) the patch of
each point, (a, b) (m,) its local parameters → homogeneous value and its a- and b-derivatives,
(m, 4) each. ``piece_points(pw, idx, t)``: pw (M, p+1, d) homogeneous curve pieces → value and
derivative (m, d) each.
"""

from __future__ import annotations

import importlib.util
import os

import numpy as np

from .bezier import bernstein_ders

from typing import Any

# optional: the core imports with numpy and scipy alone, and numba itself (0.2 s) is imported
# only when an evaluation large enough for the compiled form comes (see load_compiled)
COMPILED = not os.environ.get("PROPGEO_NO_NUMBA") and importlib.util.find_spec("numba") is not None
_patch_compiled: Any = None
_piece_compiled: Any = None


def _patch_points_numpy(pw, idx, a, b):
    patches = pw[idx]
    ba, dba = bernstein_ders(pw.shape[1] - 1, a)
    bb, dbb = bernstein_ders(pw.shape[2] - 1, b)
    t = np.einsum("sj,sijd->sid", bb, patches)
    tb = np.einsum("sj,sijd->sid", dbb, patches)
    return np.einsum("si,sid->sd", ba, t), np.einsum("si,sid->sd", dba, t), np.einsum("si,sid->sd", ba, tb)


def _piece_points_numpy(pw, idx, t):
    b, db = bernstein_ders(pw.shape[1] - 1, t)
    pieces = pw[idx]
    return np.einsum("mi,mid->md", b, pieces), np.einsum("mi,mid->md", db, pieces)


def _raise_degree(out, j, x):  # pragma: no cover - compiled
    """out[0..j-1], the Bernstein basis of degree j-1 at x, becomes that of degree j in out[0..j]."""
    saved = 0.0
    for r in range(j):
        tmp = out[r]
        out[r] = saved + (1.0 - x) * tmp
        saved = x * tmp
    out[j] = saved


def _bernstein_into(p, x, out, dout):  # pragma: no cover - compiled
    """Bernstein basis of degree p at x and its derivative, into out[0..p], dout[0..p]."""
    out[0] = 1.0
    for j in range(1, p):  # degree p-1 basis first (for the derivative)
        _raise_degree(out, j, x)
    if p == 0:
        dout[0] = 0.0
        return
    for r in range(p + 1):
        dout[r] = 0.0
    for r in range(p):
        dout[r] -= p * out[r]
        dout[r + 1] += p * out[r]
    _raise_degree(out, p, x)


def _patch_points_loop(pw, idx, a, b):  # pragma: no cover - compiled
    m = idx.size
    pu, pv = pw.shape[1] - 1, pw.shape[2] - 1
    h = np.empty((m, 4))
    ha = np.empty((m, 4))
    hb = np.empty((m, 4))
    ba = np.empty(pu + 1)
    dba = np.empty(pu + 1)
    bb = np.empty(pv + 1)
    dbb = np.empty(pv + 1)
    for s in range(m):
        _bernstein_into(pu, a[s], ba, dba)
        _bernstein_into(pv, b[s], bb, dbb)
        k = idx[s]
        for d in range(4):
            v = 0.0
            va = 0.0
            vb = 0.0
            for i in range(pu + 1):
                row = 0.0
                rowb = 0.0
                for j in range(pv + 1):
                    c = pw[k, i, j, d]
                    row += bb[j] * c
                    rowb += dbb[j] * c
                v += ba[i] * row
                va += dba[i] * row
                vb += ba[i] * rowb
            h[s, d] = v
            ha[s, d] = va
            hb[s, d] = vb
    return h, ha, hb


def _piece_points_loop(pw, idx, t):  # pragma: no cover - compiled
    m = idx.size
    p, dim = pw.shape[1] - 1, pw.shape[2]
    c = np.empty((m, dim))
    dc = np.empty((m, dim))
    bt = np.empty(p + 1)
    dbt = np.empty(p + 1)
    for s in range(m):
        _bernstein_into(p, t[s], bt, dbt)
        k = idx[s]
        for d in range(dim):
            v = 0.0
            dv = 0.0
            for i in range(p + 1):
                v += bt[i] * pw[k, i, d]
                dv += dbt[i] * pw[k, i, d]
            c[s, d] = v
            dc[s, d] = dv
    return c, dc


def load_compiled() -> None:
    """Compile (or load from numba's on-disk cache) the kernels, once per process."""
    global _raise_degree, _bernstein_into, _patch_compiled, _piece_compiled
    if _patch_compiled is not None and _piece_compiled is not None:
        return
    import numba

    jit = numba.njit(cache=True, nogil=True)
    _raise_degree = jit(_raise_degree)
    _bernstein_into = jit(_bernstein_into)
    _patch_compiled = jit(_patch_points_loop)
    _piece_compiled = jit(_piece_points_loop)


# below this many points the numpy form runs: the compiled kernels' first call in a process
# costs about 0.2 s (numba loads its target and the cached machine code), which only a large
# evaluation repays; the choice depends on the size alone, so a result never depends on what
# ran before it in the process
COMPILED_FROM = 100_000


def patch_points(pw: np.ndarray, idx: np.ndarray, a: np.ndarray, b: np.ndarray):
    """See the module docstring."""
    if not COMPILED or len(idx) < COMPILED_FROM:
        return _patch_points_numpy(pw, idx, a, b)
    load_compiled()
    return _patch_compiled(np.ascontiguousarray(pw, dtype=np.float64), np.ascontiguousarray(idx, dtype=np.int64),
                           np.ascontiguousarray(a, dtype=np.float64), np.ascontiguousarray(b, dtype=np.float64))


def piece_points(pw: np.ndarray, idx: np.ndarray, t: np.ndarray):
    """See the module docstring."""
    if not COMPILED or len(idx) < COMPILED_FROM:
        return _piece_points_numpy(pw, idx, t)
    load_compiled()
    return _piece_compiled(np.ascontiguousarray(pw, dtype=np.float64), np.ascontiguousarray(idx, dtype=np.int64),
                           np.ascontiguousarray(t, dtype=np.float64))
