"""Quadrature: Gauss rules per knot span, the 2D RIM over trimmed domains, the 3D RIM moments."""

from .faces import FaceRule, default_rule, face_sums, fixed_rule
from .moments import N_ROWS, ROW_NAMES, moment_terms
from .rules import gauss_legendre, span_grid

__all__ = ["FaceRule", "N_ROWS", "ROW_NAMES", "default_rule", "face_sums", "fixed_rule", "gauss_legendre", "moment_terms", "span_grid"]
