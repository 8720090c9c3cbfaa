"""Trimmed-NURBS solids: the B-rep data model and the extrude / revolve builders."""

from .brep import Solid, TrimmedFace
from .extrude import extrude
from .revolve import revolve

__all__ = ["Solid", "TrimmedFace", "extrude", "revolve"]
