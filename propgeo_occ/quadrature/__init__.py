"""Quadrature: Gauss rules, the cell decomposition of trimmed faces, tensor and line blocks,
the 3D RIM moments."""

from .moments import N_ROWS, ROW_NAMES, moment_terms
from .plan import Rule
from .rules import gauss_legendre, span_grid
from .solid import SolidSums, integrate_faces

__all__ = ["N_ROWS", "ROW_NAMES", "Rule", "SolidSums", "gauss_legendre", "integrate_faces", "moment_terms", "span_grid"]
