"""The integrands of the 3D RIM for the polynomial moments: volume, first and second moments
of the solid and the surface area, as rows of one array (paper eq. 42-47).

With the radial integral of eq. (43) done in closed form for a monomial of degree k,
``∫₀¹ t^(k+2) dt = 1/(k+3)``, the RIM turns every volume moment into a surface integral:

    ∫_Ω x^a dV = 1/(k+3) ∫_S x^a (x · n) dS,       k = |a|,

with x measured from the RIM origin. Rows: 0 area, 1 volume, 2-4 ∫x, ∫y, ∫z,
5-10 ∫xx, ∫yy, ∫zz, ∫xy, ∫yz, ∫xz, and 11-13 the vector area ∫n dS, which vanishes on a
closed surface (the closure check).
"""

from __future__ import annotations

import numpy as np

N_ROWS = 14
ROW_NAMES = ("area", "volume", "x", "y", "z", "xx", "yy", "zz", "xy", "yz", "xz", "nx", "ny", "nz")
_PAIRS = ((0, 0), (1, 1), (2, 2), (0, 1), (1, 2), (0, 2))


def second_moment_pairs() -> tuple[tuple[int, int], ...]:
    """The (i, j) of the second-moment rows 5-10, in row order."""
    return _PAIRS


def moment_terms(x: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Moment integrands at surface points.

    Parameters
    ----------
    x : (3, n) float, points relative to the RIM origin (component-major)
    normal : (3, n) float, outward ``S_u × S_v`` (not normalised: it carries the area element)
    Returns
    -------
    (14, n) float; multiply by the parametric quadrature weights and sum.
    """
    xn = x[0] * normal[0] + x[1] * normal[1] + x[2] * normal[2]
    out = np.empty((N_ROWS, x.shape[1]))
    out[0] = np.sqrt(normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2])
    out[1] = xn / 3.0
    x4 = xn / 4.0
    out[2] = x[0] * x4
    out[3] = x[1] * x4
    out[4] = x[2] * x4
    xn5 = xn / 5.0
    for r, (i, j) in enumerate(_PAIRS, start=5):
        out[r] = x[i] * x[j] * xn5
    out[11:14] = normal
    return out


# what each of moment_terms' rows is judged against: area, volume, volume·L, volume·L², area
moment_terms.row_scales = ((0, 0), (1, 0)) + ((1, 1),) * 3 + ((1, 2),) * 6 + ((0, 0),) * 3  # type: ignore[attr-defined]
