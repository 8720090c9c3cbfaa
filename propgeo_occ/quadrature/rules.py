"""Gauss-Legendre rules and per-span quadrature grids (paper eq. 32-37)."""

from __future__ import annotations

from functools import lru_cache

import numpy as np


@lru_cache(maxsize=256)
def gauss_legendre(n: int) -> tuple[np.ndarray, np.ndarray]:
    """``n``-point Gauss-Legendre rule on [0, 1]: nodes (n,), weights (n,). Exact for
    polynomials of degree ``2n - 1``; for rational integrands the error falls geometrically."""
    x, w = np.polynomial.legendre.leggauss(int(n))
    x = 0.5 * (x + 1.0)
    w = 0.5 * w
    x.flags.writeable = False
    w.flags.writeable = False
    return x, w


@lru_cache(maxsize=256)
def gauss_bernstein(p: int, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The n-point rule on [0, 1] tabulated for Bernstein degree p: basis (n, p+1), its
    derivative (n, p+1) and the weights (n,); read-only, cached, shared by every quadrature
    over Bezier pieces and patches."""
    from ..nurbs.bezier import bernstein_ders

    x, w = gauss_legendre(n)
    b, db = bernstein_ders(p, x)
    for a in (b, db):
        a.flags.writeable = False
    return b, db, w


def span_grid(breaks: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss points and weights of an ``n``-point rule on every interval between ``breaks``.

    breaks : (k + 1,) increasing → nodes (k·n,), weights (k·n,)
    """
    x, w = gauss_legendre(n)
    a, h = breaks[:-1, None], np.diff(breaks)[:, None]
    return (a + h * x).ravel(), (h * w).ravel()


def subdivide(breaks: np.ndarray, pieces: int) -> np.ndarray:
    """Split every interval of ``breaks`` into ``pieces`` equal parts."""
    if pieces <= 1:
        return breaks
    t = np.arange(pieces) / pieces
    a, h = breaks[:-1, None], np.diff(breaks)[:, None]
    return np.append((a + h * t).ravel(), breaks[-1])
