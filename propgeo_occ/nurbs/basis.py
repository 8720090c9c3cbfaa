"""B-spline basis functions and derivatives, batched over parameter values (The NURBS Book
A2.2 and A2.3). Only O(p^2) Python iterations; every array operation runs over all points."""

from __future__ import annotations

import numpy as np


def basis_funs(knots: np.ndarray, degree: int, spans: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Non-zero basis functions ``N[span-p .. span, p](u)`` (A2.2).

    Parameters
    ----------
    spans : (n,) int, from :func:`~propgeo_occ.nurbs.knots.find_spans`
    u : (n,) float
    Returns
    -------
    (n, p+1) float
    """
    return ders_basis_funs(knots, degree, spans, u, 0)[0]


def ders_basis_funs(
    knots: np.ndarray, degree: int, spans: np.ndarray, u: np.ndarray, n_ders: int
) -> np.ndarray:
    """Basis functions and their derivatives up to ``n_ders`` (A2.3, batched).

    Derivatives above the degree are zero (returned as zeros, as in geomdl).

    Returns
    -------
    (n_ders+1, n, p+1) float
        ``ders[k, i, j]`` is the k-th derivative of ``N[spans[i]-p+j, p]`` at ``u[i]``.
    """
    p = degree
    u = np.asarray(u, dtype=np.float64).ravel()
    spans = np.asarray(spans).ravel()
    n = u.size
    left = np.empty((p + 1, n))
    right = np.empty((p + 1, n))
    ndu = np.empty((p + 1, p + 1, n))  # ndu[j, r]: basis (upper triangle) / knot differences (lower)
    ndu[0, 0] = 1.0
    for j in range(1, p + 1):
        left[j] = u - knots[spans + 1 - j]
        right[j] = knots[spans + j] - u
        saved = np.zeros(n)
        for r in range(j):
            ndu[j, r] = right[r + 1] + left[j - r]
            temp = ndu[r, j - 1] / ndu[j, r]
            ndu[r, j] = saved + right[r + 1] * temp
            saved = left[j - r] * temp
        ndu[j, j] = saved
    ders = np.zeros((n_ders + 1, n, p + 1))
    for j in range(p + 1):
        ders[0, :, j] = ndu[j, p]
    top = min(n_ders, p)
    a = np.empty((2, p + 1, n))
    for r in range(p + 1):
        s1, s2 = 0, 1
        a[0, 0] = 1.0
        for k in range(1, top + 1):
            d = np.zeros(n)
            rk, pk = r - k, p - k
            if r >= k:
                a[s2, 0] = a[s1, 0] / ndu[pk + 1, rk]
                d = a[s2, 0] * ndu[rk, pk]
            j1 = 1 if rk >= -1 else -rk
            j2 = k - 1 if r - 1 <= pk else p - r
            for j in range(j1, j2 + 1):
                a[s2, j] = (a[s1, j] - a[s1, j - 1]) / ndu[pk + 1, rk + j]
                d = d + a[s2, j] * ndu[rk + j, pk]
            if r <= pk:
                a[s2, k] = -a[s1, k - 1] / ndu[pk + 1, r]
                d = d + a[s2, k] * ndu[r, pk]
            ders[k, :, r] = d
            s1, s2 = s2, s1
    fac = float(p)
    for k in range(1, top + 1):
        ders[k] *= fac
        fac *= p - k
    return ders


def design_matrix(
    knots: np.ndarray, degree: int, u: np.ndarray, n_ders: int = 1
) -> np.ndarray:
    """Dense basis (and derivative) matrices at ``u``: (n_ders+1, n, n_ctrl) float.

    Row ``i`` of ``out[k]`` holds the k-th derivatives of all basis functions at ``u[i]``; used
    for tensor-product grids, where ``S = B_u @ P @ B_v.T`` (the splipy design-matrix form).
    """
    from .knots import find_spans

    u = np.asarray(u, dtype=np.float64).ravel()
    n_ctrl = knots.size - degree - 1
    spans = find_spans(knots, degree, u)
    ders = ders_basis_funs(knots, degree, spans, u, n_ders)
    out = np.zeros((n_ders + 1, u.size, n_ctrl))
    cols = spans[:, None] - degree + np.arange(degree + 1)[None, :]
    rows = np.broadcast_to(np.arange(u.size)[:, None], cols.shape)
    for k in range(n_ders + 1):
        out[k, rows, cols] = ders[k]
    return out


def sparse_design_matrices(knots: np.ndarray, degree: int, u: np.ndarray, n_ders: int = 1) -> list:
    """The matrices of :func:`design_matrix` as scipy CSR matrices (each row holds only its
    p + 1 non-zeros), for products with a control net at O(n·p) cost."""
    from scipy.sparse import csr_matrix

    from .knots import find_spans

    u = np.asarray(u, dtype=np.float64).ravel()
    n_ctrl = knots.size - degree - 1
    spans = find_spans(knots, degree, u)
    ders = ders_basis_funs(knots, degree, spans, u, n_ders)
    cols = (spans[:, None] - degree + np.arange(degree + 1)[None, :]).ravel()
    rows = np.repeat(np.arange(u.size), degree + 1)
    return [csr_matrix((ders[k].ravel(), (rows, cols)), shape=(u.size, n_ctrl)) for k in range(n_ders + 1)]
